"""``ctrkit plot-fit``: the paper's Fig. 6 for a model, and its error histograms."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .common import UsageError

MAX_SAMPLES = 100_000  # exact FK of each: about a second per 10 000 on one core


def add_parser(sub) -> None:
    p = sub.add_parser("plot-fit", help="plot a model: the paper's Fig. 6 and error histograms")
    p.add_argument("model", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument("--translation", type=float, metavar="M",
                   help="value of the first free translation for the surface (default mid-range)")
    p.add_argument("--samples", type=int, default=1000, help="random configurations for the histograms")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 10 <= args.samples <= MAX_SAMPLES:
        raise UsageError(f"--samples must be in [10, {MAX_SAMPLES}], got {args.samples}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..model import load_model

    model = load_model(args.model)
    robot = model.robot
    if robot.num_tubes < 3:
        raise UsageError("plot-fit draws x over (alpha_2, alpha_3): the robot needs at least 3 tubes")
    n = robot.num_tubes
    nt = robot.core.num_free_translations
    lim = robot.joint_limits
    d = np.zeros(nt)
    for k, j in enumerate(robot.core.free_translations):
        lo, hi = lim[n + j]
        d[k] = 0.5 * (lo + hi)
    if args.translation is not None:
        if nt == 0:
            raise UsageError("--translation: this robot has no free translation")
        lo, hi = lim[n + robot.core.free_translations[0]]
        if not lo <= args.translation <= hi:
            raise UsageError(f"--translation must be in [{lo}, {hi}] m")
        d[0] = args.translation
    a = np.linspace(-math.pi, math.pi, 61)
    A2, A3 = np.meshgrid(a, a, indexing="ij")
    alpha = np.zeros((A2.size, n - 1))
    alpha[:, 0], alpha[:, 1] = A2.ravel(), A3.ravel()
    surf = model.evaluate_reduced(alpha, np.tile(d, (A2.size, 1))).position[:, 0].reshape(A2.shape) * 1e3

    q = robot.random_joints(args.samples, np.random.default_rng(0))
    exact = robot.fk_batch(q)
    approx = model.evaluate(q)
    ep = np.linalg.norm(approx.position - exact.position, axis=1) * 1e3
    ea = np.degrees(np.arctan2(np.linalg.norm(np.cross(approx.tangent, exact.tangent), axis=1),
                               np.sum(approx.tangent * exact.tangent, axis=1)))

    fig = plt.figure(figsize=(13, 4.4))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot_surface(A2, A3, surf, cmap="viridis", linewidth=0)
    ax.set_xlabel("alpha_2 [rad]")
    ax.set_ylabel("alpha_3 [rad]")
    ax.set_zlabel("x_1 [mm]")
    names = ", ".join(f"{robot.joint_names[n + j]} = {v * 1e3:.1f} mm" for j, v in zip(robot.core.free_translations, d))
    ax.set_title(f"tip x_1 over alpha_2, alpha_3 ({names})", fontsize=9)
    ax2 = fig.add_subplot(1, 3, 2)
    ax2.hist(ep, bins=40, color="tab:blue")
    ax2.set_xlabel("tip position error [mm]")
    ax2.set_ylabel("configurations")
    ax2.set_title(f"{args.samples} random joints: mean {ep.mean():.4f}, max {ep.max():.4f} mm", fontsize=9)
    ax3 = fig.add_subplot(1, 3, 3)
    ax3.hist(ea, bins=40, color="tab:orange")
    ax3.set_xlabel("tip tangent error [deg]")
    ax3.set_title(f"mean {ea.mean():.4f}, max {ea.max():.4f} deg", fontsize=9)
    fig.suptitle(f"{robot.name}: model with angle orders {model.angle_orders}, "
                 f"{model.num_coefficients} coefficients per output, vs the exact model")
    fig.tight_layout()
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")
    return 0
