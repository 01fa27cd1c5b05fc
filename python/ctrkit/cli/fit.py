"""``ctrkit fit``: fit, validate and save the real-time model of a robot."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io import json_text
from .common import UsageError, parse_numbers

ERROR_KEYS = ("position_mean_mm", "position_max_mm", "angle_mean_deg", "angle_max_deg")
PAPER = {"position_mean_mm": 0.025, "position_max_mm": 0.1, "angle_mean_deg": 0.02, "angle_max_deg": 0.06}


def add_parser(sub) -> None:
    """Adds ``ctrkit fit`` to the command parsers ``sub``."""
    p = sub.add_parser("fit", help="fit, validate and save the real-time model of a robot")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="model file (default: ROBOT_NAME.ctrkmodel; with --paper ROBOT_NAME-paper.ctrkmodel)")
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
    p.set_defaults(func=run)


def default_output(robot_name: str, paper: bool) -> Path:
    """The file name when -o is not given: the paper's model never takes the default model's name."""
    return Path(f"{robot_name}-paper.ctrkmodel" if paper else f"{robot_name}.ctrkmodel")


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
    from ..fitting import FitOptions

    if args.grid < 4 or args.grid > 400:
        raise UsageError(f"--grid must be in [4, 400], got {args.grid}")
    if not 0 <= args.threads <= 1024:
        raise UsageError(f"--threads must be in [0, 1024] (0: all cores), got {args.threads}")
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


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit fit``; returns its exit status (docs/cli.md)."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..fitting import FitError, fit_model
    from ..robot import load_robot

    robot = load_robot(args.robot)
    opts = _options_from_args(args, robot)
    output = Path(args.output) if args.output else default_output(robot.name, args.paper)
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
        print(json_text.dumps(summary))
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
