"""``ctrkit shape``: the backbone of one configuration, per arc length and tube, as data
(CSV, JSON) or as a figure (PNG, PDF, SVG), with a scene's anatomy."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..io import json_text
from .common import UsageError, parse_numbers, scene_path

MAX_POINTS = 100_000


def add_parser(sub) -> None:
    """Adds ``ctrkit shape`` to the command parsers ``sub``."""
    p = sub.add_parser("shape", help="backbone frames along the robot for one configuration (CSV, JSON, or a figure)")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("--joints", required=True, metavar="V1,V2,...", help="joint values, comma separated, SI units")
    p.add_argument("--num", type=int, default=200, metavar="N",
                   help=f"arc lengths from the base (s = 0) to the tip, evenly spaced (default 200, at most {MAX_POINTS})")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write FILE.csv or FILE.json, or a figure FILE.png, FILE.pdf or FILE.svg (by its suffix)")
    p.add_argument("--scene", metavar="SCENE",
                   help="a scene with anatomy: drawn in the figure with the closest approach; the summary "
                        "and JSON add the clearance")
    p.add_argument("--json", action="store_true", help="print the JSON to stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit shape``; returns its exit status (docs/cli.md)."""
    from ..apps.shape_figure import FIGURE_SUFFIXES
    from ..io.shape_file import shape_to_json, write_shape_csv, write_shape_json
    from ..robot import load_robot

    if not 2 <= args.num <= MAX_POINTS:
        raise UsageError(f"--num must be in [2, {MAX_POINTS}], got {args.num}")
    out = Path(args.output) if args.output else None
    if out is not None and out.suffix.lower() not in (".csv", ".json") + FIGURE_SUFFIXES:
        raise UsageError(f"-o {out}: the file name must end in .csv, .json, .png, .pdf or .svg")
    robot = load_robot(args.robot)
    q = parse_numbers(args.joints, "--joints")
    if len(q) != robot.num_joints:
        raise UsageError(f"--joints: {robot.name} has {robot.num_joints} joints "
                         f"({', '.join(robot.joint_names)}), got {len(q)} values")
    try:
        shape = robot.shape(q, num=args.num)
    except InputError as exc:
        raise UsageError(f"--joints: {exc}") from None
    anatomy = report = None
    if args.scene is not None:
        from ..clearance import Clearance
        from ..errors import SceneError
        from ..io.anatomy import load_anatomy
        from ..io.scene_file import load_scene

        scene = load_scene(scene_path(args.scene))
        if not scene.anatomy:
            raise SceneError(f"{args.scene}: the scene has no anatomy (an 'anatomy:' list of meshes)")
        anatomy = load_anatomy(scene)
        report = Clearance(robot, scene, anatomy=anatomy)(q) if shape.fk.converged else None
    data = shape_to_json(robot, q, shape)
    if report is not None:
        data["clearance"] = report.to_json()
    if out is not None:
        suffix = out.suffix.lower()
        if suffix == ".csv":
            write_shape_csv(out, robot, shape)
        elif suffix == ".json":
            write_shape_json(out, data)
        else:
            from ..apps.shape_figure import plot_shape

            plot_shape(out, robot, q, shape, anatomy=anatomy, clearance=report)
    if args.json:
        print(json_text.dumps(data))
    else:
        _summary(robot, shape, out)
        if report is not None:
            print(f"clearance {report.clearance * 1e3:.4f} mm at s = {report.arc_length * 1e3:.2f} mm on "
                  f"{report.tube} ({'meets' if report.meets else 'does NOT meet'} the scene's "
                  f"{report.margin * 1e3:.3f} mm)")
    return 0 if shape.fk.converged else 1


def _summary(robot, shape, out) -> None:
    tip = shape.position[-1] * 1e3
    print(f"{robot.name}: {len(shape.s)} points, s = 0 .. {shape.s[-1] * 1e3:.1f} mm; "
          f"tip at ({tip[0]:.3f}, {tip[1]:.3f}, {tip[2]:.3f}) mm; "
          f"{'converged' if shape.fk.converged else 'NOT converged'}")
    for i, name in enumerate(robot.tube_names):
        s = shape.s[shape.present[:, i]]
        span = f"s = {s[0] * 1e3:.1f} .. {s[-1] * 1e3:.1f} mm" if len(s) else "not present"
        print(f"  {name:10s} {span}")
    if out is not None:
        print(f"wrote {out}")
