#!/usr/bin/env python3
"""A quasi-static rotation through a snap (docs/stability.md): the snapping test
robot snap2 (two 0.2 m NiTi tubes, curved tips of radius 50 mm, fully overlapped:
lambda = 2.28), tube 2 turned from 0 to two turns and back in small warm-started steps.
Plots the tip and the stability measure against the relative rotation, with the
whole equilibrium curve (parametrised by the distal angle, no root finding) for
reference: stable where the measure is > 0, unstable (dashed) where it is < 0.

    python benchmarks/stability_sweep.py [-o docs/img/stability_sweep.png]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import ctrkit
from ctrkit import _core

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "img" / "stability_sweep.png"))
    ap.add_argument("--step", type=float, default=2e-3, help="rotation step, rad")
    ap.add_argument("--turns", type=float, default=2.0, help="sweep range, turns (default 2)")
    args = ap.parse_args()
    robot = ctrkit.load_robot(ROOT / "tests" / "robots" / "snap2.yaml")
    base = np.array([0.0, 0.0, 0.0, 0.0])  # theta1, theta2, l1, l2 (full overlap)

    def sweep(angles):
        prev, rows = None, []
        for a in angles:
            q = base.copy()
            q[1] = a
            res = robot.fk(q, twist_guess=None if prev is None else prev.twist)
            rows.append((a, res.stability, *res.position, res.stable))
            prev = res
        return np.array(rows, dtype=float)

    up = np.arange(0.0, 2 * math.pi * args.turns + 1e-12, args.step)
    fwd, back = sweep(up), sweep(up[::-1])

    # The equilibrium curve by the distal angle.
    psi = np.linspace(-2 * math.pi, 2 * math.pi * (args.turns + 1), 16001).reshape(-1, 1)
    qrows = np.broadcast_to(base, (len(psi), 4)).copy()
    branch = _core.tip_stability_batch(robot.core, _core.IntegrationSettings(), qrows, psi)
    alpha, meas = branch["alpha"][:, 0], branch["stability"]
    tips = robot.tip_ivp(psi, np.zeros((len(psi), robot.core.num_free_translations))).position

    def jump(rows):
        d = np.linalg.norm(np.diff(rows[:, 2:5], axis=0), axis=1)
        k = int(np.argmax(d))
        return k, d[k]

    kf, df = jump(fwd)
    kb, db = jump(back)
    # Folds: sign changes of the measure along the curve, with their input angle.
    sign = np.flatnonzero(np.diff(np.sign(meas)) != 0)
    folds = [(float(alpha[i] + (alpha[i + 1] - alpha[i]) * meas[i] / (meas[i] - meas[i + 1]))) for i in sign]
    folds = [f for f in folds if 0.0 <= f <= 2 * math.pi * args.turns]
    print(f"forward sweep: jump of {1e3 * df:.1f} mm between {fwd[kf, 0]:.4f} and {fwd[kf + 1, 0]:.4f} rad "
          f"(measure before {fwd[kf, 1]:.4f}, after {fwd[kf + 1, 1]:.4f})")
    print(f"backward sweep: jump of {1e3 * db:.1f} mm between {back[kb, 0]:.4f} and {back[kb + 1, 0]:.4f} rad "
          f"(measure before {back[kb, 1]:.4f}, after {back[kb + 1, 1]:.4f})")
    print("measure changes sign along the equilibrium curve at input angles (rad): "
          + ", ".join(f"{f:.4f}" for f in folds))
    print(f"sweep solutions reported unstable: forward {int(np.sum(fwd[:, 5] == 0))}, "
          f"backward {int(np.sum(back[:, 5] == 0))} of {len(up)} each")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 8), sharex=True)
    deg = np.degrees
    stable = meas > 0
    for mask, style, label in ((stable, "-", "equilibria, stable"), (~stable, "--", "equilibria, unstable")):
        y = np.where(mask, tips[:, 0], np.nan) * 1e3
        ax1.plot(deg(np.where(mask, alpha, np.nan)), y, style, color="0.6", lw=1.2, label=label)
        ax2.plot(deg(np.where(mask, alpha, np.nan)), np.where(mask, meas, np.nan), style, color="0.6", lw=1.2,
                 label=label)
    ax1.plot(deg(fwd[:, 0]), 1e3 * fwd[:, 2], color="C0", lw=2, label="sweep up (warm starts)")
    ax1.plot(deg(back[:, 0]), 1e3 * back[:, 2], color="C3", lw=2, label="sweep down")
    ax2.plot(deg(fwd[:, 0]), fwd[:, 1], color="C0", lw=2, label="sweep up")
    ax2.plot(deg(back[:, 0]), back[:, 1], color="C3", lw=2, label="sweep down")
    for ax in (ax1, ax2):
        ax.axvline(deg(fwd[kf + 1, 0]), color="C0", ls=":", lw=1)
        ax.axvline(deg(back[kb + 1, 0]), color="C3", ls=":", lw=1)
    ax2.axhline(0.0, color="k", lw=0.8)
    ax1.set_ylabel("tip x (mm)")
    ax2.set_ylabel("stability measure (min over s of det X)")
    ax2.set_xlabel("relative rotation theta2 - theta1 (deg)")
    ax2.set_xlim(0, 360 * args.turns)
    ax2.set_ylim(-1.1, 1.1)
    ax1.legend(fontsize=8, loc="lower left")
    ax2.legend(fontsize=8, loc="lower left")
    fig.suptitle("snap2 (lambda = 2.28): a quasi-static rotation snaps where the measure crosses 0 (dotted)")
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
