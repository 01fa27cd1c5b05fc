"""``ctrkit plot-fit``: the paper's Fig. 6 for a model, and its error histograms."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .common import UsageError

PAPER_TARGETS = (0.1, 0.06)  # the paper's maximum errors: mm, deg
MAX_SAMPLES = 100_000  # exact FK of each: about a second per 10 000 on one core


def add_parser(sub) -> None:
    """Adds ``ctrkit plot-fit`` to the command parsers ``sub``."""
    p = sub.add_parser("plot-fit", help="plot a model: the paper's Fig. 6 and error histograms")
    p.add_argument("model", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument("--translation", type=float, metavar="M",
                   help="value of the first free translation for the surface (default mid-range)")
    p.add_argument("--samples", type=int, default=1000, help="random configurations for the histograms")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit plot-fit``; returns its exit status (docs/cli.md)."""
    if not 10 <= args.samples <= MAX_SAMPLES:
        raise UsageError(f"--samples must be in [10, {MAX_SAMPLES}], got {args.samples}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.atomic import atomic_savefig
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
    u = d
    if model.translation_map is not None:  # the model's inputs are u = A (d - d0): map the offsets
        qd = robot.home()
        for v, j in zip(d, robot.core.free_translations):
            qd[n + j] = v
        u = model.inputs(qd)[0]
    surf = model.evaluate_reduced(alpha, np.tile(u, (A2.size, 1))).position[:, 0].reshape(A2.shape) * 1e3

    q = robot.random_joints(args.samples, np.random.default_rng(0))
    exact = robot.fk_batch(q)
    approx = model.evaluate(q)
    ep = np.linalg.norm(approx.position - exact.position, axis=1) * 1e3
    ea = np.degrees(np.arctan2(np.linalg.norm(np.cross(approx.tangent, exact.tangent), axis=1),
                               np.sum(approx.tangent * exact.tangent, axis=1)))

    fig = plt.figure(figsize=(15, 4.8))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    surface = ax.plot_surface(A2, A3, surf, cmap="viridis", linewidth=0)
    ax.set_xlabel("alpha_2 [rad]")
    ax.set_ylabel("alpha_3 [rad]")
    ax.set_zlabel("x_1 [mm]")
    fig.colorbar(surface, ax=ax, shrink=0.6, pad=0.12, label="model tip x_1 [mm]")
    names = ", ".join(f"{robot.joint_names[n + j]} = {v * 1e3:.1f} mm" for j, v in zip(robot.core.free_translations, d))
    ax.set_title(f"model tip x_1 over alpha_2, alpha_3 ({names})", fontsize=9)
    for k, (err, unit, color, what) in enumerate(((ep, "mm", "tab:blue", "tip position error"),
                                                   (ea, "deg", "tab:orange", "tip tangent error"))):
        axh = fig.add_subplot(1, 3, 2 + k)
        # Log-spaced bins on a log axis: the errors sit far below the paper's
        # maximum, and on a linear axis up to it the histogram was one sliver at 0.
        target = PAPER_TARGETS[k]
        positive = err[err > 0]
        lo = max(float(positive.min()) if positive.size else 1e-9, 1e-9)
        hi = max(float(err.max()), target) * 1.2
        axh.hist(np.maximum(err, lo), bins=np.geomspace(lo, hi, 50), color=color,
                 label=f"{args.samples} random joint vectors")
        axh.set_xscale("log")
        axh.set_yscale("log")
        axh.axvline(err.mean(), color="k", ls="--", lw=1, label=f"mean {err.mean():.4f} {unit}")
        axh.axvline(err.max(), color="k", ls=":", lw=1, label=f"max {err.max():.4f} {unit}")
        axh.axvline(target, color="tab:red", lw=1, label=f"paper's max {target} {unit}")
        axh.set_xlabel(f"{what}, model vs exact [{unit}] (log scale)")
        axh.set_ylabel("configurations (log scale)")
        axh.legend(fontsize=8)
    fig.suptitle(f"{robot.name}: model with angle orders {model.angle_orders}, "
                 f"{model.num_coefficients} coefficients per output, vs the exact model")
    fig.tight_layout()
    out = Path(args.output)
    atomic_savefig(fig, out, dpi=110)
    plt.close(fig)
    print(f"wrote {out}")
    return 0
