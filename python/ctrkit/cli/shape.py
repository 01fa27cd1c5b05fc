"""``ctrkit shape``: the backbone of one configuration, per arc length and tube."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..io import json_text
from .common import UsageError, parse_numbers

MAX_POINTS = 100_000


def add_parser(sub) -> None:
    """Adds ``ctrkit shape`` to the command parsers ``sub``."""
    p = sub.add_parser("shape", help="backbone frames along the robot for one configuration (CSV or JSON)")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("--joints", required=True, metavar="V1,V2,...", help="joint values, comma separated, SI units")
    p.add_argument("--num", type=int, default=200, metavar="N",
                   help=f"arc lengths from the base (s = 0) to the tip, evenly spaced (default 200, at most {MAX_POINTS})")
    p.add_argument("-o", "--output", metavar="FILE", help="write FILE.csv or FILE.json (by its suffix)")
    p.add_argument("--json", action="store_true", help="print the JSON to stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit shape``; returns its exit status (docs/cli.md)."""
    from ..io.shape_file import shape_to_json, write_shape_csv, write_shape_json
    from ..robot import load_robot

    if not 2 <= args.num <= MAX_POINTS:
        raise UsageError(f"--num must be in [2, {MAX_POINTS}], got {args.num}")
    out = Path(args.output) if args.output else None
    if out is not None and out.suffix.lower() not in (".csv", ".json"):
        raise UsageError(f"-o {out}: the file name must end in .csv or .json")
    robot = load_robot(args.robot)
    q = parse_numbers(args.joints, "--joints")
    if len(q) != robot.num_joints:
        raise UsageError(f"--joints: {robot.name} has {robot.num_joints} joints "
                         f"({', '.join(robot.joint_names)}), got {len(q)} values")
    try:
        shape = robot.shape(q, num=args.num)
    except InputError as exc:
        raise UsageError(f"--joints: {exc}") from None
    data = shape_to_json(robot, q, shape)
    if out is not None:
        if out.suffix.lower() == ".csv":
            write_shape_csv(out, robot, shape)
        else:
            write_shape_json(out, data)
    if args.json:
        print(json_text.dumps(data))
    else:
        _summary(robot, shape, out)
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
