"""An independent, slow reference solver for the tests.

It shares no code with ctrkit's C++ core: it reads the resolved robot (the
canonical dictionary), places the tubes itself, and solves the model of
MODEL.md as a forward shooting problem (unknown proximal moments, zero distal
moments) with scipy's DOP853 at rtol 1e-11 on each smooth segment, and the
backbone integrated as a 12-dimensional ODE (R and p) alongside.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

RTOL = 1e-11
ATOL = 1e-13


def placement(canonical: dict, q: np.ndarray):
    """(theta, d, l1) from joints, following MODEL.md's conventions."""
    tubes = canonical["tubes"]
    n = len(tubes)
    translations = canonical["joints"]["translations"]
    l1 = 0.0
    for j, t in enumerate(translations):
        if 1 in t["tubes"]:
            l1 = q[n + j]
    d = [-l1] * n
    for j, t in enumerate(translations):
        for tube in t["tubes"]:
            d[tube - 1] = q[n + j] if t["relative_to_tube1"] else q[n + j] - l1
    d[0] = 0.0
    return np.array(q[:n], dtype=float), np.array(d), l1


def _sections(tube: dict, d: float):
    """[(s_start, s_end, EI, GJ, kappa)] of a tube placed at d."""
    out, s = [], d
    for sec in tube["sections"]:
        out.append((s, s + sec["length"], sec["EI"], sec["GJ"], sec["curvature"]))
        s += sec["length"]
    return out


class Reference:
    def __init__(self, canonical: dict):
        self.canonical = canonical
        self.tubes = canonical["tubes"]
        self.n = len(self.tubes)

    def _segments(self, d):
        secs = [_sections(t, di) for t, di in zip(self.tubes, d)]
        breaks = sorted({0.0, *[b for s in secs for a in s for b in a[:2]]})
        s_min, s_max = min(d), max(s[-1][1] for s in secs)
        segs = []
        for a, b in zip(breaks[:-1], breaks[1:]):
            if b - a < 1e-12 or b > s_max + 1e-12 or a < s_min - 1e-12:
                continue
            mid = 0.5 * (a + b)
            present = []
            for i, s in enumerate(secs):
                for (s0, s1, ei, gj, kappa) in s:
                    if s0 <= mid < s1:
                        present.append((i, ei, gj, kappa))
            segs.append((a, b, present))
        return segs, s_max

    @staticmethod
    def _rhs(present, bending, with_shape):
        idx = [p[0] for p in present]
        ei = np.array([p[1] for p in present])
        gj = np.array([p[2] for p in present])
        kk = np.array([p[1] * p[3] for p in present]) if bending else np.zeros(len(present))
        K = ei.sum()
        m = len(idx)

        def f(s, y):
            th, mo = y[:m], y[m:2 * m]
            ubx = -np.sum(kk * np.sin(th)) / K
            uby = np.sum(kk * np.cos(th)) / K
            dth = mo / gj
            dmo = kk * (np.cos(th) * ubx + np.sin(th) * uby)
            if not with_shape:
                return np.concatenate([dth, dmo])
            R = y[2 * m:2 * m + 9].reshape(3, 3)
            u = np.array([[0.0, 0.0, uby], [0.0, 0.0, -ubx], [-uby, ubx, 0.0]])
            dR = R @ u
            dp = R[:, 2]
            return np.concatenate([dth, dmo, dR.ravel(), dp])

        return idx, f

    def _integrate(self, theta0, moments0, d, with_shape):
        """Forward pass; returns distal moments, tip frame (R, p) and distal angles."""
        segs, s_max = self._segments(d)
        theta = {i: theta0[i] for i in range(self.n)}
        moment = {i: moments0[i] for i in range(self.n)}
        R, p = np.eye(3), np.zeros(3)
        distal_moment = np.zeros(self.n)
        for a, b, present in segs:
            bending = a >= -1e-12
            idx, f = self._rhs(present, bending, with_shape and bending)
            y0 = [theta[i] for i in idx] + [moment[i] for i in idx]
            if with_shape and bending:
                y0 += list(R.ravel()) + list(p)
            sol = solve_ivp(f, (a, b), np.array(y0), method="DOP853", rtol=RTOL, atol=ATOL)
            y = sol.y[:, -1]
            m = len(idx)
            for k, i in enumerate(idx):
                theta[i], moment[i] = y[k], y[m + k]
            if with_shape and bending:
                R, p = y[2 * m:2 * m + 9].reshape(3, 3), y[2 * m + 9:]
        ends = [d[i] + sum(s["length"] for s in self.tubes[i]["sections"]) for i in range(self.n)]
        for i in range(self.n):
            distal_moment[i] = moment[i]
        tip = max(range(self.n), key=lambda i: (ends[i], i))
        return distal_moment, R, p, theta[tip]

    def forward_kinematics(self, q):
        """Tip (position, rotation of the tip tube's material frame) in the base frame."""
        theta, d, l1 = placement(self.canonical, np.asarray(q, dtype=float))
        scale = np.array([t["sections"][0]["GJ"] for t in self.tubes])

        def residual(mu):
            return self._integrate(theta, mu * scale, d, False)[0] / scale

        sol = root(residual, np.zeros(self.n), method="hybr", tol=1e-14)
        if not sol.success or np.max(np.abs(sol.fun)) > 1e-10:
            sol = root(residual, sol.x, method="lm", tol=1e-15)
        if np.max(np.abs(sol.fun)) > 1e-10:
            raise RuntimeError(f"reference shooting failed: {sol.message}")
        _, R, p, theta_tip = self._integrate(theta, sol.x * scale, d, True)
        c, s = math.cos(theta_tip), math.sin(theta_tip)
        material = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return p + np.array([0.0, 0.0, l1]), material


def tangent_angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


class LoadedReference(Reference):
    """The model under a tip wrench, solved independently of ctrkit's solver: shooting
    *forward* from the base with unknown proximal torsional moments and base moment
    m(0) (ctrkit shoots backward from the tip with the tip orientation unknown).

    With only a tip load the internal force is F everywhere, so the total internal
    moment m (base frame) obeys m' = -p' x F; the common curvature is
    u_b = ((R^T m)_xy + sum k_xy kappa (-sin theta, cos theta)) / K; the torsion
    equations are the unloaded ones with that u_b. Tip conditions: m(tip) = M, each
    tube's torsional moment zero at its distal end except the tip tube's, which is
    (R_tip^T M)_z. DOP853 at rtol 1e-11 on each smooth segment; scipy root.
    """

    @staticmethod
    def _loaded_rhs(present, bending, force):
        ei = np.array([p[1] for p in present])
        gj = np.array([p[2] for p in present])
        kk = np.array([p[1] * p[3] for p in present]) if bending else np.zeros(len(present))
        K = ei.sum()
        m = len(present)

        def f(s, y):
            th, mo = y[:m], y[m:2 * m]
            dth = mo / gj
            if not bending:
                return np.concatenate([dth, np.zeros(m), np.zeros(15)])
            R = y[2 * m:2 * m + 9].reshape(3, 3)
            mvec = y[2 * m + 12:2 * m + 15]
            w = R.T @ mvec
            ubx = (w[0] - np.sum(kk * np.sin(th))) / K
            uby = (w[1] + np.sum(kk * np.cos(th))) / K
            dmo = kk * (np.cos(th) * ubx + np.sin(th) * uby)
            u = np.array([[0.0, 0.0, uby], [0.0, 0.0, -ubx], [-uby, ubx, 0.0]])
            dR = R @ u
            dp = R[:, 2]
            dm = -np.cross(dp, force)
            return np.concatenate([dth, dmo, dR.ravel(), dp, dm])

        return f

    def _loaded_integrate(self, theta0, moments0, base_moment, d, force):
        segs, s_max = self._segments(d)
        theta = {i: theta0[i] for i in range(self.n)}
        moment = {i: moments0[i] for i in range(self.n)}
        R, p, mvec = np.eye(3), np.zeros(3), np.array(base_moment, dtype=float)
        distal_moment = np.zeros(self.n)
        ends = [d[i] + sum(s["length"] for s in self.tubes[i]["sections"]) for i in range(self.n)]
        for a, b, present in segs:
            bending = a >= -1e-12
            idx = [pr[0] for pr in present]
            f = self._loaded_rhs(present, bending, force)
            m = len(idx)
            y0 = np.concatenate([[theta[i] for i in idx], [moment[i] for i in idx],
                                 R.ravel(), p, mvec])
            sol = solve_ivp(f, (a, b), y0, method="DOP853", rtol=RTOL, atol=ATOL)
            y = sol.y[:, -1]
            for k, i in enumerate(idx):
                theta[i], moment[i] = y[k], y[m + k]
            if bending:
                R, p, mvec = y[2 * m:2 * m + 9].reshape(3, 3), y[2 * m + 9:2 * m + 12], y[2 * m + 12:]
        for i in range(self.n):
            distal_moment[i] = moment[i]
        tip = max(range(self.n), key=lambda i: (ends[i], i))
        return distal_moment, R, p, mvec, theta[tip], tip

    def loaded_forward_kinematics(self, q, force, moment, levels=(1.0,)):
        """Tip (position, material frame) under a tip force and moment (base frame).
        ``levels``: load fractions solved in turn (continuation), each from the last."""
        theta, d, l1 = placement(self.canonical, np.asarray(q, dtype=float))
        force = np.asarray(force, dtype=float)
        moment = np.asarray(moment, dtype=float)
        gj = np.array([t["sections"][0]["GJ"] for t in self.tubes])
        ei_total = sum(t["sections"][0]["EI"] for t in self.tubes)
        mscale = ei_total / 0.1  # N m: a moment that bends the robot by ~1 rad over 0.1 m

        # Start: the unloaded solution (its proximal moments; no internal moment).
        def unloaded(mu):
            return self._integrate(theta, mu * gj, d, False)[0] / gj

        sol0 = root(unloaded, np.zeros(self.n), method="hybr", tol=1e-14)
        x = np.concatenate([sol0.x, np.zeros(3)])
        for level in levels:
            F, M = level * force, level * moment

            def residual(x):
                dm, R, p, mvec, _, tip = self._loaded_integrate(theta, x[:self.n] * gj,
                                                                x[self.n:] * mscale, d, F)
                target = np.zeros(self.n)
                target[tip] = (R.T @ M)[2]
                return np.concatenate([(dm - target) / gj, (mvec - M) / mscale])

            sol = root(residual, x, method="hybr", tol=1e-14)
            if not sol.success or np.max(np.abs(sol.fun)) > 1e-10:
                sol = root(residual, sol.x, method="lm", tol=1e-15)
            if np.max(np.abs(sol.fun)) > 1e-10:
                raise RuntimeError(f"loaded reference shooting failed: {sol.message}")
            x = sol.x
        _, R, p, _, theta_tip, _ = self._loaded_integrate(theta, x[:self.n] * gj, x[self.n:] * mscale,
                                                          d, force)
        c, s = math.cos(theta_tip), math.sin(theta_tip)
        material = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return p + np.array([0.0, 0.0, l1]), material
