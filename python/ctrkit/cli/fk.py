"""``ctrkit fk``: forward kinematics of one configuration."""

from __future__ import annotations

import argparse
import math

from ..errors import InputError
from ..io import json_text
from .common import UsageError, parse_numbers


def add_parser(sub) -> None:
    p = sub.add_parser("fk", help="forward kinematics of one configuration")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("--joints", required=True, metavar="V1,V2,...",
                   help="joint values, comma separated, SI units")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: position, tangent, rotation, converged, iterations")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..robot import load_robot

    robot = load_robot(args.robot)
    q = parse_numbers(args.joints, "--joints")
    if len(q) != robot.num_joints:
        raise UsageError(
            f"--joints: {robot.name} has {robot.num_joints} joints "
            f"({', '.join(robot.joint_names)}), got {len(q)} values"
        )
    try:
        res = robot.fk(q)
    except InputError as exc:
        raise UsageError(f"--joints: {exc}") from None
    if args.json:
        print(json_text.dumps(res.to_json()))
        return 0 if res.converged else 1
    from rich.console import Console

    con = Console()
    p, t = res.position * 1e3, res.tangent
    con.print(f"[bold]{robot.name}[/bold]  joints ({', '.join(robot.joint_names)}) = {q}")
    con.print(f"tip position (mm): {p[0]:10.4f} {p[1]:10.4f} {p[2]:10.4f}")
    con.print(f"tip tangent       : {t[0]:10.6f} {t[1]:10.6f} {t[2]:10.6f}")
    bend = math.degrees(math.acos(max(-1.0, min(1.0, t[2]))))
    con.print(f"angle from base z : {bend:.3f} deg")
    status = "converged" if res.converged else "[red]NOT converged[/red]"
    con.print(f"Newton            : {status} in {res.iterations} iterations "
              f"(residual {res.residual:.1e} rad)")
    return 0 if res.converged else 1
