"""Compliance and load-case joint Jacobians against central differences (docs/loads.md).

    nice python benchmarks/bench_load_derivatives.py [--configurations 30]

For niti4 and twotube (absolute stiffness), random joints within the limits and
random tip wrenches (force components in [-0.2, 0.2] N, moment components in
[-2, 2] mN m): the 6 x 6 compliance d(tip)/d(F, M) and the 6 x n joint Jacobian
d(tip)/d(q) from the solver's variational equations, against central
differences of loaded solves (tip change = displacement and rotation vector,
base frame). Printed per robot and matrix: the relative error of each column,
|exact - fd| / |exact|, its median and worst over all configurations; compliance
columns whose difference step crosses a power of two of |F| or |M| (where the
step count, and so the discrete map, jumps) are counted apart.
Steps: 1e-4 N, 1e-6 N m, 1e-6 rad, 1e-7 m.
"""

from __future__ import annotations

import argparse

import numpy as np

import ctrkit


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """log of a rotation close to the identity, as a vector."""
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    a = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    return w if a < 1e-12 else w * a / np.sin(a)


def change(plus, minus, h):
    dp = (plus.position - minus.position) / (2 * h)
    dphi = rotation_vector(plus.rotation @ minus.rotation.T) / (2 * h)
    return np.concatenate([dp, dphi])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configurations", type=int, default=30)
    ap.add_argument("--seed", type=int, default=10)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    for name in ("niti4", "twotube"):
        robot = ctrkit.load_robot(name)
        nt = robot.num_tubes
        comp_err, jac_err, crossing = [], [], []
        for q in robot.random_joints(args.configurations, rng):
            F = rng.uniform(-0.2, 0.2, 3)
            M = rng.uniform(-2e-3, 2e-3, 3)
            tip = robot.fk(q, force=F, moment=M, compliance=True, joint_jacobian=True)
            if not tip.converged:
                continue
            for c in range(6):
                h = 1e-4 if c < 3 else 1e-6
                e = np.zeros(3)
                e[c % 3] = h
                Fp, Fm = (F + e, F - e) if c < 3 else (F, F)
                Mp, Mm = (M, M) if c < 3 else (M + e, M - e)
                fd = change(robot.fk(q, force=Fp, moment=Mp, start=tip), robot.fk(q, force=Fm, moment=Mm, start=tip), h)
                ex = tip.compliance[:, c]
                err = np.linalg.norm(ex - fd) / np.linalg.norm(ex)
                # The step count changes where |F| or |M| crosses a power of two (docs/loads.md,
                # "Integration"): there the discrete map has a jump, and differences across it are no test.
                a, b = (np.linalg.norm(Fp), np.linalg.norm(Fm)) if c < 3 else (np.linalg.norm(Mp), np.linalg.norm(Mm))
                (crossing if np.floor(np.log2(a)) != np.floor(np.log2(b)) else comp_err).append(err)
            for j in range(robot.num_joints):
                h = 1e-6 if j < nt else 1e-7
                qp, qm = q.copy(), q.copy()
                qp[j] += h
                qm[j] -= h
                fd = change(robot.fk(qp, force=F, moment=M, start=tip, check_limits=False),
                            robot.fk(qm, force=F, moment=M, start=tip, check_limits=False), h)
                ex = tip.joint_jacobian[:, j]
                jac_err.append(np.linalg.norm(ex - fd) / np.linalg.norm(ex))
        for label, err in (("compliance (6 x 6)", comp_err), (f"joint Jacobian (6 x {robot.num_joints})", jac_err)):
            err = np.array(err)
            print(f"{name}: {label:24s} {len(err):4d} columns: relative error median {np.median(err):.1e}, "
                  f"worst {err.max():.1e}, above 1e-6: {int(np.sum(err > 1e-6))}")
        if crossing:
            print(f"{name}: {len(crossing)} compliance columns whose difference step crosses a power of two of the "
                  f"load magnitude (step count changes): relative error up to {max(crossing):.1e}")


if __name__ == "__main__":
    main()
