"""``ctrkit stability``: where a robot can snap, and the translations where it cannot."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io import json_text
from .common import UsageError, random_generator

MAX_SAMPLES = 200_000


def add_parser(sub) -> None:
    """Adds ``ctrkit stability`` to the command parsers ``sub``."""
    p = sub.add_parser("stability", help="elastic stability map: stable fraction, snapping examples, "
                                         "the largest snap-free translation box (docs/stability.md)")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write the map: relative angles and translations, coloured by the share of the "
                        "random joint vectors that can snap (.png, .pdf or .svg)")
    p.add_argument("--samples", type=int, default=2000, metavar="N",
                   help=f"random joint vectors (default 2000, at most {MAX_SAMPLES}); the translation "
                        "and distal-angle grids scale with it")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--json", action="store_true",
                   help="print {robot, samples, stable_fraction, status_counts, unstable_examples, "
                        "stable_translation_box, stable_translation_bounds, translation_grid, ...}")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit stability``; returns its exit status (docs/cli.md)."""
    from rich.console import Console

    from ..apps.progress import ProgressReport
    from ..robot import load_robot
    from ..stability import plot_stability_map, stability_map

    if not 10 <= args.samples <= MAX_SAMPLES:
        raise UsageError(f"--samples must be in [10, {MAX_SAMPLES}], got {args.samples}")
    from ..apps.shape_figure import FIGURE_SUFFIXES

    if args.output is not None and Path(args.output).suffix.lower() not in FIGURE_SUFFIXES:
        raise UsageError(f"-o {args.output}: the file name must end in .png, .pdf or .svg")
    robot = load_robot(args.robot)
    with ProgressReport(f"stability {robot.name}", bar=False if args.json else None) as report:
        smap = stability_map(robot, args.samples, random_generator(args.seed),
                             lambda done, total: report("stability map", done / max(total, 1)))
    summary = smap.to_json()
    if args.output:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        plot_stability_map(out, robot, smap)
        summary["file"] = str(out)
    if args.json:
        print(json_text.dumps(summary))
        return 0
    con = Console()
    con.print(f"[bold]{robot.name}[/bold]: {summary['samples']} random joint vectors, "
              f"stable fraction {smap.stable_fraction:.4f} (unique stable equilibrium)")
    con.print("  " + ", ".join(f"{k} {v}" for k, v in summary["status_counts"].items()))
    box = smap.stable_translation_box
    nodes = f"{summary['snap_free_nodes']} of {summary['grid_nodes']} translation nodes snap-free"
    if summary["reachable_nodes"] < summary["grid_nodes"]:
        nodes += f", {summary['reachable_nodes']} inside the coupled limits"
    if box is None:
        con.print(f"[red]no translation is snap-free[/red] ({nodes})")
    else:
        text = ", ".join(f"{k} [{1e3 * lo:.1f}, {1e3 * hi:.1f}] mm" for k, (lo, hi) in box.items())
        con.print(f"stable translation box (every rotation stable, inside the coupled limits): {text} ({nodes})")
        bounds = smap.stable_translation_bounds
        if bounds is not None and bounds != box:
            text = ", ".join(f"{k} [{1e3 * lo:.1f}, {1e3 * hi:.1f}] mm" for k, (lo, hi) in bounds.items())
            con.print(f"  with the coupled limits, every reachable node of {text} is snap-free "
                      "(stable_translation_bounds: the domain of ctrkit fit --translations stable)")
    for ex in smap.unstable_examples[:5]:
        joints = ", ".join(f"{k}={v:.4g}" for k, v in ex["joints"].items())
        what = "no equilibrium found at" if ex["status"] == "not_converged" else "snaps near"
        con.print(f"  {what}: {joints}  ({ex['status']}, {ex['stable_branches']} stable solutions)")
    if args.output:
        con.print(f"wrote {summary['file']}")
    return 0
