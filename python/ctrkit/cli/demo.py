"""``ctrkit demo``: the paper's bead task on the simulated robot (apps/demo.py)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    """Adds ``ctrkit demo`` to the command parsers ``sub``."""
    p = sub.add_parser("demo", help="the paper's bead task on the simulated robot, in real time "
                                    "(writes demo-report/)")
    p.add_argument("--robot", default="dupont2010", metavar="ROBOT")
    p.add_argument("--model", metavar="FILE", help="model file (default: the robot's cached default model)")
    p.add_argument("--scene", metavar="FILE", help="bead scene (default: the built-in one for the robot)")
    p.add_argument("--plant", metavar="FILE", help="simulated actuators (default: the built-in plant file)")
    p.add_argument("--output", default="demo-report", metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit demo``; returns its exit status (docs/cli.md)."""
    from ..apps.demo import run_demo

    return run_demo(args)
