"""The ``ctrkit`` command line. Run ``ctrkit --help``.

Every command exits 0 on success and 2 on bad input (robot files, joint
vectors, options), with one line ``ctrkit: error: ...`` on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Callable, Optional, Sequence

from ._version import __version__
from .cli_common import UsageError, parse_numbers

# Options whose values may start with '-' (negative numbers): argparse would take
# "-0.5,0,0" for an option, so such values are glued to their option first.
_VALUE_OPTIONS = ("--joints", "--position", "--tangent", "--seed", "--wavelength")


def _glue_negative_values(argv: Sequence[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in _VALUE_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def _load(robot_arg: str):
    from .robot import load_robot

    return load_robot(robot_arg)


# --- commands -----------------------------------------------------------------


def cmd_robots(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from .robot import builtin_robots, load_robot

    robots = [load_robot(name) for name in builtin_robots()]
    if args.json:
        print(json.dumps([
            {"name": r.name, "description": r.description, "tubes": r.num_tubes,
             "joints": r.joint_names} for r in robots
        ]))
        return 0
    table = Table(title="Built-in robots (load by name, e.g. ctrkit fk dupont2010 ...)")
    table.add_column("name", style="bold")
    table.add_column("tubes", justify="right")
    table.add_column("joints (SI: rad, m)")
    table.add_column("description")
    for r in robots:
        table.add_row(r.name, str(r.num_tubes), ", ".join(r.joint_names), r.description)
    Console().print(table)
    return 0


def cmd_fk(args: argparse.Namespace) -> int:
    robot = _load(args.robot)
    q = parse_numbers(args.joints, "--joints")
    if len(q) != robot.num_joints:
        raise UsageError(
            f"--joints: {robot.name} has {robot.num_joints} joints "
            f"({', '.join(robot.joint_names)}), got {len(q)} values"
        )
    try:
        res = robot.fk(q)
    except ValueError as exc:
        raise UsageError(f"--joints: {exc}") from None
    if args.json:
        print(json.dumps(res.to_json()))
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


def cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    return run_demo(args)


# --- entry point --------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ctrkit",
        description="Kinematics and real-time control of concentric tube robots. "
        "ROBOT is a built-in name (see 'ctrkit robots') or a robot YAML file; "
        "joint values are SI (rad, m) in the robot's joint order.",
    )
    parser.add_argument("--version", action="version", version=f"ctrkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("robots", help="list the built-in robots")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_robots)

    p = sub.add_parser("fk", help="forward kinematics of one configuration")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("--joints", required=True, metavar="V1,V2,...",
                   help="joint values, comma separated, SI units")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: position, tangent, rotation, converged, iterations")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("demo", help="the paper's bead task on the simulated robot, in real time "
                                    "(writes demo-report/)")
    p.add_argument("--robot", default="dupont2010", metavar="ROBOT")
    p.add_argument("--model", metavar="FILE", help="model file (default: the robot's cached default model)")
    p.add_argument("--scene", metavar="FILE", help="bead scene (default: the built-in one for the robot)")
    p.add_argument("--plant", metavar="FILE", help="simulated actuators (default: the built-in plant file)")
    p.add_argument("--output", default="demo-report", metavar="DIR")
    p.set_defaults(func=cmd_demo)

    from . import cli_fit, cli_ik

    cli_fit.add_commands(sub)
    cli_ik.add_commands(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(_glue_negative_values(argv))
    func: Callable[[argparse.Namespace], int] = args.func
    from .robot_file import RobotFileError

    try:
        return func(args)
    except (UsageError, RobotFileError, ValueError, OSError) as exc:
        print(f"ctrkit: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ctrkit: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
