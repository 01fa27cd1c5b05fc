"""``ctrkit workspace``: the tip point cloud of a robot, coloured by stability."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io import json_text
from .common import UsageError, random_generator

MAX_SAMPLES = 200_000


def add_parser(sub) -> None:
    """Adds ``ctrkit workspace`` to the command parsers ``sub``."""
    p = sub.add_parser("workspace", help="the tips of random joint vectors, coloured by elastic stability (PNG)")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("-o", "--output", metavar="FILE", help="write the plot (3D, top and side views): .png, .pdf or .svg")
    p.add_argument("--samples", type=int, default=5000, metavar="N",
                   help=f"random joint vectors (default 5000, at most {MAX_SAMPLES})")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--json", action="store_true",
                   help="print {robot, samples, converged, colour, unstable, bistable, stable_fraction, min_mm, max_mm, reach_mm}")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit workspace``; returns its exit status (docs/cli.md)."""
    from ..apps.workspace import plot_workspace, sample_workspace
    from ..robot import load_robot

    if not 10 <= args.samples <= MAX_SAMPLES:
        raise UsageError(f"--samples must be in [10, {MAX_SAMPLES}], got {args.samples}")
    if args.output is None and not args.json:
        raise UsageError("give -o FILE (.png, .pdf or .svg), --json, or both")
    from ..apps.shape_figure import FIGURE_SUFFIXES

    if args.output is not None and Path(args.output).suffix.lower() not in FIGURE_SUFFIXES:
        raise UsageError(f"-o {args.output}: the file name must end in .png, .pdf or .svg")
    robot = load_robot(args.robot)
    ws = sample_workspace(robot, args.samples, random_generator(args.seed))
    summary = ws.summary(robot)
    if args.output:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        plot_workspace(out, robot, ws)
        summary["file"] = str(out)
    if args.json:
        print(json_text.dumps(summary))
    else:
        print(f"{robot.name}: {summary['converged']} of {summary['samples']} solutions converged, "
              f"{summary['unstable']} unstable ({summary['colour']} <= 0), {summary['bistable']} bistable "
              f"(stable, but another stable solution exists: a rotation can snap); stable fraction "
              f"{summary['stable_fraction']:.4f}; wrote {summary['file']}")
    return 0
