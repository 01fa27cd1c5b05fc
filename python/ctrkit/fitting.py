"""Fitting the real-time model (paper III.A): data sets, least squares, validation.

Protocol (the paper's): a uniform grid over the distal-end angles psi_2..psi_n
(N points per angle over a full turn) and the free translations (N nodes per
translation), solved by the tip initial-value solve in C++ on all cores; a
second set at the grid midpoints validates the fit, and so does a set of random
joint vectors against the exact forward kinematics.

Two bases for the translations:

* ``spline`` (default): a cubic spline through the translation nodes, in pieces
  between *knots*, the translations where a section boundary or distal end of a
  moving tube crosses one of a tube that does not move with it (the tip is only
  piecewise smooth there). Knots are grid nodes, and the nodes are uniform in
  each piece. Because the spline interpolates its nodes, the least-squares
  problem splits exactly into one problem per translation node (slice): each is
  solved by QR of the angle design matrix. Only one slice's data is needed at a
  time, so large grids stream.
* ``fourier``: the paper's truncated Fourier series in 2 pi (d - origin) /
  wavelength; the full problem is solved by QR, accumulated slice by slice
  (a tall-skinny QR), again one slice in memory.

The angle orders are chosen by a search (``choose_orders``): all angle orders
rise together in steps of 2 from 4 until the midpoint validation errors are
within ``search_margin`` (0.8) of the targets or the coefficient budget is
reached; then each order is lowered while that still holds. The margin leaves
headroom for points the midpoint set does not sample.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np

from . import _core
from .model import Model, make_model
from .robot import Robot

__all__ = ["FitError", "FitOptions", "FitResult", "Targets", "fit_model", "translation_knots"]


class FitError(ValueError):
    """The model cannot be fitted as asked (fold, tolerance, bad options), and why."""


@dataclass
class Targets:
    """Accuracy targets: the paper's figures by default (mm and degrees)."""

    position_mean_mm: float = 0.025
    position_max_mm: float = 0.1
    angle_mean_deg: float = 0.02
    angle_max_deg: float = 0.06

    def met(self, e: dict, margin: float = 1.0) -> bool:
        """All four figures within the targets (scaled by ``margin``)."""
        return (e["position_mean_mm"] <= margin * self.position_mean_mm
                and e["position_max_mm"] <= margin * self.position_max_mm
                and e["angle_mean_deg"] <= margin * self.angle_mean_deg
                and e["angle_max_deg"] <= margin * self.angle_max_deg)


@dataclass
class FitOptions:
    grid: int = 40  #: points per angle and nodes per translation
    translation_basis: str = "spline"  #: "spline" or "fourier"
    angle_orders: Optional[Sequence[int]] = None  #: None: searched
    translation_orders: Optional[Sequence[int]] = None  #: fourier basis only (default 2)
    wavelengths: Optional[Sequence[float]] = None  #: fourier basis only, m (default 2 x range)
    targets: Targets = field(default_factory=Targets)
    enforce_targets: bool = True  #: refuse a model that misses them
    coefficient_budget: int = 60000  #: per output, for the order search
    search_margin: float = 0.8  #: the search aims at this fraction of the targets (headroom for unseen points)
    random_samples: int = 1000
    seed: int = 2010
    threads: int = 0  #: 0: all cores
    integration: Optional[object] = None  #: ctrkit.IntegrationSettings


@dataclass
class FitResult:
    model: Model
    midpoint: dict
    random: dict
    seconds: float
    search: list  #: (angle orders, coefficients, midpoint errors) of every trial


# --- the grid -------------------------------------------------------------------


def translation_knots(robot: Robot, k: int) -> list[float]:
    """Interior kinks of free translation k: where a break of a tube it moves meets
    a break of a tube it does not move (the other free translations at zero offset
    from the group that holds tube 1: their crossings run diagonally and get no knot)."""
    c = robot.spec.canonical
    n = robot.num_tubes
    joint = robot.core.free_translations[k]
    moved = {t - 1 for t in c["joints"]["translations"][joint]["tubes"]}
    others_free = set()
    for j in robot.core.free_translations:
        if j != joint:
            others_free |= {t - 1 for t in c["joints"]["translations"][j]["tubes"]}
    lo, hi = robot.joint_limits[n + joint]

    def breaks(i):
        s, out = 0.0, [0.0]
        for sec in c["tubes"][i]["sections"]:
            s += sec["length"]
            out.append(s)
        return out

    fixed = [0.0]  # s = 0: where bending starts
    for i in range(n):
        if i not in moved and i not in others_free:
            fixed += breaks(i)  # these tubes sit at d = 0 in the reduced model
    knots = set()
    for i in moved:
        for b in breaks(i):
            for f in fixed:
                d = f - b
                if lo + 1e-9 < d < hi - 1e-9:
                    knots.add(round(d, 12))
    return sorted(knots)


def translation_nodes(lo: float, hi: float, knots: Sequence[float], count: int) -> list[list[float]]:
    """``count`` nodes over [lo, hi], uniform within each piece between knots, with the
    knots as nodes; returned as pieces (lists sharing their boundary node)."""
    edges = [lo, *knots, hi]
    intervals = max(count - 1, len(edges) - 1)
    span = hi - lo
    counts = [max(1, round(intervals * (b - a) / span)) for a, b in zip(edges[:-1], edges[1:])]
    while sum(counts) > intervals:
        counts[int(np.argmax(counts))] -= 1
    while sum(counts) < intervals:
        counts[int(np.argmin(counts))] += 1
    return [list(np.linspace(a, b, c + 1)) for (a, b), c in zip(zip(edges[:-1], edges[1:]), counts)]


def _unique_nodes(pieces: list[list[float]]) -> np.ndarray:
    nodes = [pieces[0][0]]
    for p in pieces:
        nodes += p[1:]
    return np.array(nodes)


def _angle_grid(n_angles: int, points: int, midpoints: bool) -> np.ndarray:
    step = 2 * math.pi / points
    axis = -math.pi + step * np.arange(points) + (0.5 * step if midpoints else 0.0)
    if n_angles == 0:
        return np.zeros((1, 0))
    mesh = np.meshgrid(*([axis] * n_angles), indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


class _Slices:
    """Tip IVP data, one slice (a combination of translation values) at a time."""

    def __init__(self, robot: Robot, grid: int, translation_values: list[np.ndarray], midpoints: bool,
                 options: FitOptions, keep: bool):
        self.robot = robot
        self.psi = _angle_grid(robot.num_tubes - 1, grid, midpoints)
        self.values = translation_values
        self.options = options
        self.combos = list(itertools.product(*[range(len(v)) for v in translation_values]))
        self.keep = keep
        self._cache: dict = {}
        self.min_det = math.inf
        self.min_det_at = None
        self.solve_seconds = 0.0

    def __len__(self):
        return len(self.combos)

    def get(self, index: int):
        if index in self._cache:
            return self._cache[index]
        combo = self.combos[index]
        d = np.array([self.values[t][i] for t, i in enumerate(combo)], dtype=float)
        tr = np.tile(d, (len(self.psi), 1))
        t0 = time.perf_counter()
        out = _core.tip_ivp_grid(self.robot.core, self.options.integration or _core.IntegrationSettings(),
                                 self.psi, tr.reshape(len(self.psi), -1), self.options.threads, True)
        self.solve_seconds += time.perf_counter() - t0
        k = int(np.argmin(out["det"]))
        if out["det"][k] < self.min_det:
            self.min_det = float(out["det"][k])
            self.min_det_at = (self.psi[k].tolist(), d.tolist())
        item = (d, out["alpha"], out["tip"])
        if self.keep:
            self._cache[index] = item
        return item


# --- bases ------------------------------------------------------------------------


def _fourier_1d(x: np.ndarray, q: int) -> np.ndarray:
    cols = [np.ones_like(x)]
    for k in range(1, q + 1):
        cols += [np.cos(k * x), np.sin(k * x)]
    return np.column_stack(cols)


def angle_design(alpha: np.ndarray, orders: Sequence[int]) -> np.ndarray:
    """Rows: prod_i f_i(alpha_i), first angle slowest (the C++ layout)."""
    rows = alpha.shape[0]
    design = np.ones((rows, 1))
    for i, q in enumerate(orders):
        f = _fourier_1d(alpha[:, i], q)
        design = (design[:, :, None] * f[:, None, :]).reshape(rows, -1)
    return design


def _spline_operator(nodes: np.ndarray) -> np.ndarray:
    """Second derivatives at the nodes of the not-a-knot cubic spline through values
    at `nodes`, as a matrix S (m x m): M = S y."""
    m = len(nodes)
    if m == 2:
        return np.zeros((2, 2))
    h = np.diff(nodes)
    if m == 3:  # not-a-knot on three nodes: the interpolating parabola
        row = 2.0 * np.array([1 / (h[0] * (h[0] + h[1])), -1 / (h[0] * h[1]), 1 / (h[1] * (h[0] + h[1]))])
        return np.tile(row, (3, 1))
    a = np.zeros((m, m))
    b = np.zeros((m, m))
    for i in range(1, m - 1):  # continuity of the first derivative
        a[i, i - 1] = h[i - 1] / 6
        a[i, i] = (h[i - 1] + h[i]) / 3
        a[i, i + 1] = h[i] / 6
        b[i, i - 1] = 1 / h[i - 1]
        b[i, i] = -1 / h[i - 1] - 1 / h[i]
        b[i, i + 1] = 1 / h[i]
    # not-a-knot: the third derivative is continuous at the second and last-but-one node
    a[0, 0], a[0, 1], a[0, 2] = 1 / h[0], -1 / h[0] - 1 / h[1], 1 / h[1]
    a[-1, -3], a[-1, -2], a[-1, -1] = 1 / h[-2], -1 / h[-2] - 1 / h[-1], 1 / h[-1]
    return np.linalg.solve(a, b)


def _spline_blocks(pieces: list[list[float]]) -> np.ndarray:
    """E (blocks x unique nodes): values and second derivatives of each piece."""
    unique = _unique_nodes(pieces)
    rows = []
    start = 0
    for p in pieces:
        m = len(p)
        sel = np.zeros((m, len(unique)))
        sel[np.arange(m), start + np.arange(m)] = 1.0
        rows.append(sel)
        rows.append(_spline_operator(np.array(p)) @ sel)
        start += m - 1
    return np.vstack(rows)


# --- errors -------------------------------------------------------------------------


def _errors(p, t, p_ref, t_ref) -> dict:
    ep = np.linalg.norm(p - p_ref, axis=1) * 1e3
    cross = np.linalg.norm(np.cross(t, t_ref), axis=1)
    ea = np.degrees(np.arctan2(cross, np.sum(t * t_ref, axis=1)))
    return {"position_mean_mm": float(ep.mean()), "position_max_mm": float(ep.max()),
            "angle_mean_deg": float(ea.mean()), "angle_max_deg": float(ea.max()), "samples": int(len(ep))}


# --- the fit ------------------------------------------------------------------------


class _Fitter:
    def __init__(self, robot: Robot, options: FitOptions, progress: Optional[Callable[[str, float], None]]):
        self.robot = robot
        self.options = options
        self.progress = progress or (lambda what, frac: None)
        n = robot.num_tubes
        self.na = n - 1
        self.nt = robot.core.num_free_translations
        if options.grid < 4:
            raise FitError(f"grid must have at least 4 points per dimension, got {options.grid}")
        lim = robot.joint_limits
        self.ranges = [tuple(lim[n + j]) for j in robot.core.free_translations]
        for (lo, hi), j in zip(self.ranges, robot.core.free_translations):
            if not hi > lo:
                raise FitError(f"translation {robot.joint_names[n + j]} has an empty range [{lo}, {hi}]")
        basis = options.translation_basis
        if basis not in ("spline", "fourier"):
            raise FitError(f"translation basis must be 'spline' or 'fourier', got {basis!r}")
        self.bases = []
        node_values = []
        mid_values = []
        for k, (lo, hi) in enumerate(self.ranges):
            name = robot.joint_names[n + robot.core.free_translations[k]]
            if basis == "spline":
                pieces = translation_nodes(lo, hi, translation_knots(robot, k), options.grid)
                self.bases.append({"joint": name, "basis": "spline", "pieces": [list(map(float, p)) for p in pieces]})
                nodes = _unique_nodes(pieces)
            else:
                orders = options.translation_orders or [2] * self.nt
                lams = options.wavelengths or [2.0 * (hi - lo)] * self.nt
                if len(orders) != self.nt or len(lams) != self.nt:
                    raise FitError(f"give {self.nt} translation orders and wavelengths")
                if not lams[k] > 0:
                    raise FitError(f"wavelength must be > 0, got {lams[k]}")
                self.bases.append({"joint": name, "basis": "fourier", "order": int(orders[k]),
                                   "wavelength": float(lams[k]), "origin": float(lo)})
                nodes = np.linspace(lo, hi, options.grid)
            node_values.append(nodes)
            mid_values.append(0.5 * (nodes[1:] + nodes[:-1]))
        per_slice = options.grid ** self.na
        slices = int(np.prod([len(v) for v in node_values])) if node_values else 1
        keep = per_slice * slices * 9 * 8 < 2e9  # keep the data for the order search if < 2 GB
        self.data = _Slices(robot, options.grid, node_values, False, options, keep)
        self.mid = _Slices(robot, options.grid, mid_values, True, options, keep)
        # Angle midpoints at the translation nodes: the order search checks each
        # slice's angle fit on them, without the translation interpolation.
        self.same_nodes = _Slices(robot, options.grid, node_values, True, options, keep)
        self.total_points = per_slice * slices

    # Spline basis: one QR per slice, then second derivatives along each translation.
    def _fit_spline(self, orders):
        size = int(np.prod([2 * q + 1 for q in orders]))
        shape = [len(v) for v in self.data.values]
        values = np.zeros((*shape, size, 6))
        for s in range(len(self.data)):
            _, alpha, tip = self.data.get(s)
            values[self.data.combos[s]] = _solve_qr(angle_design(alpha, orders), tip, orders)
            self.progress("fit", (s + 1) / len(self.data))
        coef = values
        for t, b in enumerate(self.bases):
            e = _spline_blocks(b["pieces"])
            coef = np.moveaxis(np.tensordot(e, coef, axes=([1], [t])), 0, t)
        return coef.reshape(-1, size, 6)

    # Fourier translation basis: tall-skinny QR over the slices.
    def _fit_fourier(self, orders):
        r = None
        z = None
        for s in range(len(self.data)):
            d, alpha, tip = self.data.get(s)
            a = angle_design(alpha, orders)
            f = np.ones(1)
            for t, b in enumerate(self.bases):
                x = 2 * math.pi * (d[t] - b["origin"]) / b["wavelength"]
                f = np.kron(f, _fourier_1d(np.array([x]), b["order"])[0])
            rows = np.kron(f[None, :], a)  # block-major, then angle index (the C++ layout)
            stack = rows if r is None else np.vstack([r, rows])
            rhs = tip if z is None else np.vstack([z, tip])
            q_, r = np.linalg.qr(stack)
            z = q_.T @ rhs
            self.progress("fit", (s + 1) / len(self.data))
        _check_rank(r, orders)
        coef = np.linalg.solve(r, z) if r.shape[0] == r.shape[1] else np.linalg.lstsq(r, z, rcond=None)[0]
        size = int(np.prod([2 * q + 1 for q in orders]))
        return coef.reshape(-1, size, 6)

    def degrees_of_freedom(self, orders) -> int:
        """Fitted coefficients per output: angle basis size times the translation basis
        size (nodes for a spline: its second derivatives follow from the values)."""
        size = int(np.prod([2 * q + 1 for q in orders]))
        for b, v in zip(self.bases, self.data.values):
            size *= len(v) if b["basis"] == "spline" else 2 * b["order"] + 1
        return size

    def fit(self, orders) -> Model:
        coef = self._fit_spline(orders) if self.options.translation_basis == "spline" else self._fit_fourier(orders)
        return make_model(self.robot, orders, self.bases, coef,
                          {"fitted_coefficients_per_output": self.degrees_of_freedom(orders)})

    def validate_midpoints(self, model: Model) -> dict:
        ps, ts, pr, tr = [], [], [], []
        for s in range(len(self.mid)):
            d, alpha, tip = self.mid.get(s)
            out = model.evaluate_reduced(alpha, np.tile(d, (len(alpha), 1)))
            ps.append(out.position)
            ts.append(out.tangent)
            pr.append(tip[:, :3])
            tr.append(tip[:, 3:])
            self.progress("validate", (s + 1) / len(self.mid))
        return _errors(np.vstack(ps), np.vstack(ts), np.vstack(pr), np.vstack(tr))

    def validate_random(self, model: Model) -> dict:
        q = self.robot.random_joints(self.options.random_samples, np.random.default_rng(self.options.seed))
        exact = self.robot.fk_batch(q)
        if not exact.converged.all():
            raise FitError(f"exact forward kinematics did not converge on {int((~exact.converged).sum())} "
                           "random configurations")
        out = model.evaluate(q)
        return _errors(out.position, out.tangent, exact.position, exact.tangent)


def _check_rank(r: np.ndarray, orders) -> None:
    diag = np.abs(np.diag(r))
    if diag.size and (not np.all(np.isfinite(diag)) or diag.min() <= 1e-11 * diag.max()):
        raise FitError(f"the least-squares problem is rank deficient at angle orders {list(orders)}: "
                       "lower the orders or refine the grid")


def _solve_qr(design: np.ndarray, rhs: np.ndarray, orders) -> np.ndarray:
    if design.shape[0] < design.shape[1]:
        raise FitError(f"{design.shape[1]} basis functions but only {design.shape[0]} samples per slice: "
                       f"lower the angle orders {list(orders)} or refine the grid")
    q, r = np.linalg.qr(design)
    _check_rank(r, orders)
    return np.linalg.solve(r, q.T @ rhs)


def _check_fold(fitter: _Fitter) -> None:
    for s in range(len(fitter.data)):
        fitter.data.get(s)
    if fitter.data.min_det <= 0.0:
        psi, d = fitter.data.min_det_at
        raise FitError(
            f"the robot can snap: the map from tip angles to input angles folds "
            f"(det(d alpha/d psi) = {fitter.data.min_det:.3g} <= 0 at psi = "
            f"{[round(v, 4) for v in psi]} rad, translations {[round(v, 5) for v in d]} m); "
            "its forward kinematics is not a function of the joints there, so no model is fitted")


def fit_model(robot: Robot, options: Optional[FitOptions] = None,
              progress: Optional[Callable[[str, float], None]] = None) -> FitResult:
    """Generates the data, checks for folds, fits (searching the orders unless given),
    validates on the midpoint set and on random joints against the exact model."""
    options = options or FitOptions()
    t0 = time.perf_counter()
    fitter = _Fitter(robot, options, progress)
    _check_fold(fitter)
    search = []
    if options.angle_orders is not None:
        orders = [int(q) for q in options.angle_orders]
        if len(orders) != fitter.na:
            raise FitError(f"give {fitter.na} angle orders (alpha_2..alpha_{robot.num_tubes}), got {len(orders)}")
        if any(q < 0 for q in orders):
            raise FitError(f"angle orders must be >= 0, got {orders}")
        model = fitter.fit(orders)
        midpoint = fitter.validate_midpoints(model)
    else:
        model, midpoint, orders = _search(fitter, search)
    random = fitter.validate_random(model)
    seconds = time.perf_counter() - t0
    if options.enforce_targets and not (options.targets.met(midpoint) and options.targets.met(random)):
        raise FitError(
            "the model misses the accuracy targets: midpoint "
            f"{_fmt(midpoint)}, random {_fmt(random)}; targets {_fmt(vars(options.targets))}. "
            "Raise the orders or the grid, or allow it (--no-enforce) to keep the model anyway")
    model.header.update({
        "fit": {"grid": options.grid, "translation_basis": options.translation_basis,
                "data_points": fitter.total_points, "seconds": seconds,
                "tip_ivp_seconds": fitter.data.solve_seconds + fitter.mid.solve_seconds,
                "min_det_dalpha_dpsi": fitter.data.min_det,
                "search": [{"angle_orders": o, "coefficients": c, "midpoint": e} for o, c, e in search]},
        "validation": {"midpoint": midpoint, "random": random,
                       "targets": vars(options.targets)},
    })
    return FitResult(model, midpoint, random, seconds, search)


def _fmt(e: dict) -> str:
    return (f"{e['position_mean_mm']:.4f}/{e['position_max_mm']:.4f} mm, "
            f"{e['angle_mean_deg']:.4f}/{e['angle_max_deg']:.4f} deg (mean/max)")


def _search(fitter: _Fitter, search: list):
    """Chooses the angle orders on a subset of slices (each slice's own angle fit,
    checked at the angle midpoints of the same slice), then fits all slices."""
    targets = fitter.options.targets
    margin = fitter.options.search_margin
    budget = fitter.options.coefficient_budget
    grid = fitter.options.grid
    stride = max(1, len(fitter.data) // 16)
    subset = range(0, len(fitter.data), stride)

    def trial(orders):
        ps, ts, pr, tr = [], [], [], []
        for s in subset:
            _, alpha, tip = fitter.data.get(s)
            coef = _solve_qr(angle_design(alpha, orders), tip, orders)
            _, alpha_m, tip_m = fitter.same_nodes.get(s)
            out = angle_design(alpha_m, orders) @ coef
            ps.append(out[:, :3])
            ts.append(out[:, 3:] / np.linalg.norm(out[:, 3:], axis=1, keepdims=True))
            pr.append(tip_m[:, :3])
            tr.append(tip_m[:, 3:])
        err = _errors(np.vstack(ps), np.vstack(ts), np.vstack(pr), np.vstack(tr))
        search.append((list(orders), fitter.degrees_of_freedom(orders), err))
        fitter.progress("search", min(1.0, len(search) / 10))
        return err

    passing = None
    q = 4
    while (2 * q + 1) <= grid and fitter.degrees_of_freedom([q] * fitter.na) <= budget:
        if targets.met(trial([q] * fitter.na), margin):
            passing = [q] * fitter.na
            break
        q += 2
    if passing is None:
        if not search:
            raise FitError(f"even angle order 4 needs {fitter.degrees_of_freedom([4] * fitter.na)} coefficients "
                           f"per output, over the budget of {budget} (or 9 points exceed the grid of {grid}): "
                           "give the orders (--order) or a coarser translation grid")
        best = min(search, key=lambda r: r[2]["angle_max_deg"])
        if fitter.options.enforce_targets:
            raise FitError("no angle order up to the grid and the coefficient budget "
                           f"({budget} per output) meets the targets; best: orders {best[0]}, {_fmt(best[2])}")
        passing = best[0]
    # Lower each order (by at most 2) while the targets still hold.
    for i in range(fitter.na):
        for _ in range(2):
            lower = list(passing)
            lower[i] -= 1
            if lower[i] < 0 or not targets.met(trial(lower), margin):
                break
            passing = lower
    model = fitter.fit(passing)
    return model, fitter.validate_midpoints(model), passing
