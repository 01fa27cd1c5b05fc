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
    p.add_argument("--grid", type=int, default=None, metavar="N",
                   help="points per angle and nodes per translation (default 40; 12 per angle with three angles or "
                        "more)")
    p.add_argument("--order", metavar="A,B,...",
                   help="orders: the angles alpha_2..n (spline basis), then the translations "
                        "(fourier basis); default: searched")
    p.add_argument("--basis", choices=("auto", "spline", "linear", "fourier"), default="auto",
                   help="translation basis (default auto: spline, with knots where the tip is not smooth, for one "
                        "free translation; linear, which scales to several, otherwise)")
    p.add_argument("--translation-step", type=float, metavar="MM",
                   help="spline/linear bases: node spacing in mm (default: --grid nodes per translation)")
    p.add_argument("--translations", metavar="limits|stable|J=LO:HI,...", default="limits",
                   help="the translation box to fit, the model's domain: the joint limits (default), 'stable' "
                        "(the largest box over which every rotation is stable, from ctrkit stability), or ranges "
                        "in mm per joint, e.g. l2=-40:-20,l3=-70:-50 (others: their limits)")
    p.add_argument("--coordinates", choices=("auto", "joints"), default="auto",
                   help="translation inputs (default auto: on a robot with coupled carriages and --translations "
                        "limits, the outermost carriage and the differences of neighbouring ones, whose box is the "
                        "coupled limits and where the tip's kinks are coordinate planes; joints: the translations "
                        "themselves)")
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


def _options_from_args(args, robot, progress=None):
    from ..fitting.options import default_options

    if args.grid is not None and not 4 <= args.grid <= 400:
        raise UsageError(f"--grid must be in [4, 400], got {args.grid}")
    if not 0 <= args.threads <= 1024:
        raise UsageError(f"--threads must be in [0, 1024] (0: all cores), got {args.threads}")
    basis = "fourier" if args.paper else args.basis
    opts = default_options(robot)
    if args.paper:
        opts.translation_step = None
    if args.grid is not None:
        opts.grid = args.grid
    opts.translation_basis = basis
    opts.threads = args.threads
    opts.enforce_targets = not (args.no_enforce or args.paper)
    if args.translation_step is not None:
        if not 0.01 <= args.translation_step <= 1000:
            raise UsageError(f"--translation-step must be in [0.01, 1000] mm, got {args.translation_step}")
        if basis == "fourier":
            raise UsageError("--translation-step applies to the spline and linear bases only")
        opts.translation_step = args.translation_step * 1e-3
    opts.translation_box = translation_box_from_args(args.translations, robot, progress)
    opts.translation_coordinates = args.coordinates
    na, nt = robot.num_tubes - 1, robot.core.num_free_translations
    orders = _orders(args.order) if args.order else ([2] * (na + nt) if args.paper else None)
    if orders is not None:
        if basis != "fourier":
            shown = basis if basis != "auto" else ("spline" if nt <= 1 else "linear")
            if len(orders) != na:
                raise UsageError(f"--order: the {shown} basis takes {na} angle orders (alpha_2..alpha_{na + 1}), "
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


def _stable_box(robot, progress=None):
    """The stable sub-box of the translations (name -> [lo, hi] m), from the stability
    map (ctrkit stability: every rotation snap-free at the grid's nodes), or None: its
    bounds with the coupled limits, which the fit's domain keeps as well."""
    import numpy as np

    from ..stability import stability_map

    report = progress or (lambda what, frac: None)
    smap = stability_map(robot, rng=np.random.default_rng(2010),
                         progress=lambda done, total: report("stability map", done / max(total, 1)))
    return smap.stable_translation_bounds if smap.stable_translation_bounds is not None else []


def translation_box_from_args(text: str, robot, progress=None):
    """--translations: None (the limits), the stable sub-box, or ranges in mm per joint."""
    n = robot.num_tubes
    names = [robot.joint_names[n + j] for j in robot.core.free_translations]
    limits = [tuple(map(float, robot.joint_limits[n + j])) for j in robot.core.free_translations]
    text = text.strip()
    if text == "limits":
        return None
    if text == "stable":
        box = _stable_box(robot, progress)
        if not box:
            raise UsageError(f"{robot.name} has no stable translation box (at every translation some rotation "
                             "snaps, see ctrkit stability): give a box in mm (--translations "
                             + ",".join(f"{nm}={lo * 1e3:g}:{hi * 1e3:g}" for nm, (lo, hi) in zip(names, limits))
                             + ", narrowed) or control it with the exact IK (--ik exact)")
        if isinstance(box, dict):
            missing = [nm for nm in names if nm not in box]
            if missing:
                raise UsageError(f"the stable translation box names no range for {', '.join(missing)}")
            box = [box[nm] for nm in names]
        box = [tuple(map(float, b)) for b in box]
        if len(box) != len(names):
            raise UsageError(f"the stable translation box has {len(box)} ranges, the robot has {len(names)} free "
                             "translations")
        if any(not hi > lo for lo, hi in box):
            raise UsageError(f"{robot.name} has no stable translation box (every translation range snaps "
                             f"somewhere): control it with the exact IK (--ik exact)")
        return box
    box = list(limits)
    for part in text.split(","):
        name, sep, rng = part.partition("=")
        name = name.strip()
        lo_text, sep2, hi_text = rng.partition(":")
        if not sep or not sep2:
            raise UsageError(f"--translations: {part.strip()!r} is not JOINT=LO:HI (mm), 'limits' or 'stable'")
        if name not in names:
            raise UsageError(f"--translations: {name!r} is not a free translation of {robot.name} "
                             f"({', '.join(names) or 'none'})")
        lo, hi = parse_numbers(f"{lo_text},{hi_text}", "--translations")
        k = names.index(name)
        if not lo < hi:
            raise UsageError(f"--translations: {name}={lo:g}:{hi:g} mm is empty")
        llo, lhi = limits[k]
        if lo * 1e-3 < llo - 1e-12 or hi * 1e-3 > lhi + 1e-12:
            raise UsageError(f"--translations: {name}={lo:g}:{hi:g} mm leaves its limits "
                             f"[{llo * 1e3:g}, {lhi * 1e3:g}] mm")
        box[k] = (lo * 1e-3, hi * 1e-3)
    return box


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit fit``; returns its exit status (docs/cli.md)."""
    from rich.console import Console

    from ..apps.progress import ProgressReport
    from ..fitting import FitError, fit_model
    from ..robot import load_robot

    robot = load_robot(args.robot)
    # A terminal gets the bars; a log, CI or a pipe a line every few seconds (--json too: stderr).
    with ProgressReport(f"fit {robot.name}", bar=False if args.json else None) as report:
        opts = _options_from_args(args, robot, report)
        output = Path(args.output) if args.output else default_output(robot.name, args.paper)
        try:
            result = fit_model(robot, opts, report)
        except FitError as exc:
            raise UsageError(f"{robot.name}: {exc}") from None
    result.model.save(output)
    model = result.model
    summary = {"file": str(output), "robot": robot.name, "angle_orders": model.angle_orders,
               "translation_basis": model.header["fit"]["translation_basis"],
               "translation_bases": [t["basis"] for t in model.translations],
               "domain": model.domain, "domain_fraction": result.domain_fraction,
               "peak_memory_mb": result.peak_memory_mb,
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

    rigid = (model.translation_map or {}).get("rigid", [False] * len(model.translations))
    bases = ", ".join(f"{t['joint']}: " + ("rigid shift" if r else t["basis"] + (f" order {t['order']}"
                      if t["basis"] == "fourier" else
                      f" ({sum(len(p) for p in t['pieces']) - len(t['pieces']) + 1} nodes, "
                      f"{len(t['pieces'])} pieces)")) for t, r in zip(model.translations, rigid))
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
    dom = ", ".join(f"{d['joint']} in [{d['lower'] * 1e3:.2f}, {d['upper'] * 1e3:.2f}] mm" for d in model.domain)
    if model.header["fit"].get("stable_domain"):
        dom += (f" (the snap-free part: it holds {100 * result.domain_fraction:.1f} % of the random feasible joint "
                "vectors with a unique stable equilibrium; outside it --ik auto uses the exact IK)")
    console.print(f"{model.num_coefficients} coefficients per output; fitted in {result.seconds:.1f} s "
                  f"({opts.grid} points per angle, peak memory {result.peak_memory_mb:.0f} MB); "
                  f"domain: {dom or 'all joints'}; saved {output}")
