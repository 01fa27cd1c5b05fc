"""CLI commands for the real-time model: ``fit``, ``eval``, ``plot-fit``."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from .cli_common import UsageError, parse_numbers

ERROR_KEYS = ("position_mean_mm", "position_max_mm", "angle_mean_deg", "angle_max_deg")
PAPER = {"position_mean_mm": 0.025, "position_max_mm": 0.1, "angle_mean_deg": 0.02, "angle_max_deg": 0.06}


def add_commands(sub) -> None:
    p = sub.add_parser("fit", help="fit, validate and save the real-time model of a robot")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("-o", "--output", metavar="FILE", help="model file (default: ROBOT_NAME.ctrkmodel)")
    p.add_argument("--grid", type=int, default=40, metavar="N", help="points per dimension (default 40)")
    p.add_argument("--order", metavar="A,B,...",
                   help="orders: the angles alpha_2..n (spline basis), then the translations "
                        "(fourier basis); default: searched")
    p.add_argument("--basis", choices=("spline", "fourier"), default="spline",
                   help="translation basis (default spline, with knots where the tip is not smooth)")
    p.add_argument("--wavelength", metavar="M,...", help="fourier basis: wavelength per translation, m "
                                                           "(default twice its range)")
    p.add_argument("--paper", action="store_true",
                   help="the paper's model: fourier basis, second order in every input, 40^3 grid")
    p.add_argument("--no-enforce", action="store_true",
                   help="save the model even if it misses the accuracy targets (they are reported)")
    p.add_argument("--threads", type=int, default=0, metavar="N", help="threads for the data (0: all cores)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_fit)

    p = sub.add_parser("eval", help="evaluate a saved model at one joint vector")
    p.add_argument("model", metavar="FILE")
    p.add_argument("--joints", required=True, metavar="V1,V2,...")
    p.add_argument("--json", action="store_true", help="print {position, tangent}")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("plot-fit", help="plot a model: the paper's Fig. 6 and error histograms")
    p.add_argument("model", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="PNG")
    p.add_argument("--translation", type=float, metavar="M",
                   help="value of the first free translation for the surface (default mid-range)")
    p.add_argument("--samples", type=int, default=1000, help="random configurations for the histograms")
    p.set_defaults(func=cmd_plot_fit)


def _orders(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        try:
            v = int(part.strip())
        except ValueError:
            raise UsageError(f"--order: {part.strip()!r} is not a whole number") from None
        if v < 0 or v > 40:
            raise UsageError(f"--order: orders must be in [0, 40], got {v}")
        out.append(v)
    return out


def _options_from_args(args, robot):
    from .fitting import FitOptions

    if args.grid < 4 or args.grid > 400:
        raise UsageError(f"--grid must be in [4, 400], got {args.grid}")
    basis = "fourier" if args.paper else args.basis
    opts = FitOptions(grid=args.grid, translation_basis=basis, threads=args.threads,
                      enforce_targets=not (args.no_enforce or args.paper))
    na, nt = robot.num_tubes - 1, robot.core.num_free_translations
    orders = _orders(args.order) if args.order else ([2] * (na + nt) if args.paper else None)
    if orders is not None:
        if basis == "spline":
            if len(orders) != na:
                raise UsageError(f"--order: the spline basis takes {na} angle orders (alpha_2..alpha_{na + 1}), "
                                 f"got {len(orders)}")
            opts.angle_orders = orders
        else:
            if len(orders) != na + nt:
                raise UsageError(f"--order: the fourier basis takes {na} angle orders then {nt} translation "
                                 f"orders, got {len(orders)}")
            opts.angle_orders, opts.translation_orders = orders[:na], orders[na:]
    elif basis == "fourier":
        raise UsageError("--basis fourier needs --order (angles, then translations)")
    if args.wavelength:
        if basis != "fourier":
            raise UsageError("--wavelength applies to the fourier basis only")
        lams = parse_numbers(args.wavelength, "--wavelength")
        if len(lams) != nt or any(v <= 0 for v in lams):
            raise UsageError(f"--wavelength: give {nt} positive values (m)")
        opts.wavelengths = lams
    return opts


def cmd_fit(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .fitting import FitError, fit_model
    from .robot import load_robot

    robot = load_robot(args.robot)
    opts = _options_from_args(args, robot)
    output = Path(args.output) if args.output else Path(f"{robot.name}.ctrkmodel")
    err_console = Console(stderr=True)
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), console=err_console, transient=True,
                  disable=args.json or not err_console.is_terminal) as progress:
        tasks = {}

        def report(what, frac):
            if what not in tasks:
                tasks[what] = progress.add_task(what, total=1.0)
            progress.update(tasks[what], completed=frac)

        try:
            result = fit_model(robot, opts, report)
        except FitError as exc:
            raise UsageError(f"{robot.name}: {exc}") from None
    result.model.save(output)
    model = result.model
    summary = {"file": str(output), "robot": robot.name, "angle_orders": model.angle_orders,
               "translation_basis": opts.translation_basis,
               "coefficients": model.num_coefficients, "seconds": result.seconds,
               "midpoint": {k: result.midpoint[k] for k in ERROR_KEYS},
               "random": {k: result.random[k] for k in ERROR_KEYS}}
    if args.json:
        print(json.dumps(summary))
        return 0
    _print_table(Console(), robot.name, model, result, opts, output)
    return 0


def _print_table(console, name, model, result, opts, output) -> None:
    from rich.table import Table

    bases = ", ".join(f"{t['joint']}: {t['basis']}" + (f" order {t['order']}" if t["basis"] == "fourier" else
                      f" ({sum(len(p) for p in t['pieces']) - len(t['pieces']) + 1} nodes, "
                      f"{len(t['pieces'])} pieces)") for t in model.translations)
    table = Table(title=f"{name}: real-time model, angle orders {model.angle_orders}; {bases}")
    table.add_column("validation set")
    table.add_column("position mean mm", justify="right")
    table.add_column("position max mm", justify="right")
    table.add_column("tangent mean deg", justify="right")
    table.add_column("tangent max deg", justify="right")
    for label, e in (("grid midpoints (%d)" % result.midpoint["samples"], result.midpoint),
                     ("random joints vs exact FK (%d)" % result.random["samples"], result.random),
                     ("paper (Dupont et al. 2010)", PAPER)):
        table.add_row(label, *[f"{e[k]:.4f}" for k in ERROR_KEYS])
    console.print(table)
    console.print(f"{model.num_coefficients} coefficients per output; fitted in {result.seconds:.1f} s "
                  f"({opts.grid} points per dimension); saved {output}")


def _model_and_joints(args):
    from .model import load_model

    model = load_model(args.model)
    q = parse_numbers(args.joints, "--joints")
    robot = model.robot
    if len(q) != robot.num_joints:
        raise UsageError(f"--joints: {robot.name} has {robot.num_joints} joints "
                         f"({', '.join(robot.joint_names)}), got {len(q)} values")
    err = robot.core.check_joints(np.array(q), True)
    if err:
        raise UsageError(f"--joints: {err}")
    return model, np.array(q)


def cmd_eval(args: argparse.Namespace) -> int:
    model, q = _model_and_joints(args)
    out = model.evaluate(q)
    p, t = out.position[0], out.tangent[0]
    if args.json:
        print(json.dumps({"position": [float(v) for v in p], "tangent": [float(v) for v in t]}))
        return 0
    exact = model.robot.fk(q)
    ep = np.linalg.norm(p - exact.position) * 1e3
    ea = math.degrees(math.atan2(np.linalg.norm(np.cross(t, exact.tangent)), float(np.dot(t, exact.tangent))))
    print(f"model tip position (mm): {p[0] * 1e3:10.4f} {p[1] * 1e3:10.4f} {p[2] * 1e3:10.4f}")
    print(f"model tip tangent      : {t[0]:10.6f} {t[1]:10.6f} {t[2]:10.6f}")
    print(f"exact model differs by : {ep:.4f} mm, {ea:.4f} deg")
    return 0


def cmd_plot_fit(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .model import load_model

    model = load_model(args.model)
    robot = model.robot
    if robot.num_tubes < 3:
        raise UsageError("plot-fit draws x over (alpha_2, alpha_3): the robot needs at least 3 tubes")
    if args.samples < 10:
        raise UsageError("--samples must be at least 10")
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
