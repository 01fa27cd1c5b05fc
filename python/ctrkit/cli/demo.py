"""``ctrkit demo``: the paper's bead task on the simulated robot (apps/demo.py)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    """Adds ``ctrkit demo`` to the command parsers ``sub``."""
    p = sub.add_parser("demo", help="the paper's bead task on the simulated robot, in real time "
                                    "(writes demo-report/)")
    p.add_argument("robot_name", nargs="?", metavar="ROBOT",
                   help="a built-in robot's name or a robot file (default dupont2010)")
    p.add_argument("--robot", default=None, metavar="ROBOT", help="the same, as an option")
    p.add_argument("--model", metavar="FILE", help="model file (default: the robot's cached default model)")
    from .common import add_ik_argument

    add_ik_argument(p)
    p.add_argument("--scene", metavar="FILE", help="bead scene (default: the built-in one for the robot)")
    p.add_argument("--plant", metavar="FILE|external",
                   help="simulated actuators (default: the built-in plant file), or 'external': drive an actuator "
                        "driver process over UDP (docs/actuator-protocol.md)")
    p.add_argument("--actuator-port", type=int, default=0, metavar="N",
                   help="with --plant external: the loop's UDP port on 127.0.0.1 (default 0: any free port, printed)")
    p.add_argument("--output", default="demo-report", metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit demo``; returns its exit status (docs/cli.md)."""
    from ..apps.demo import run_demo
    from ..errors import UsageError

    if not 0 <= args.actuator_port <= 65535:
        raise UsageError("--actuator-port must be in [0, 65535]")
    if args.robot_name and args.robot and args.robot_name != args.robot:
        raise UsageError(f"two robots given: {args.robot_name} and --robot {args.robot}")
    args.robot = args.robot_name or args.robot or "dupont2010"

    return run_demo(args)
