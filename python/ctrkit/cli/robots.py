"""``ctrkit robots``: the built-in robots."""

from __future__ import annotations

import argparse

from ..io import json_text


def add_parser(sub) -> None:
    """Adds ``ctrkit robots`` to the command parsers ``sub``."""
    p = sub.add_parser("robots", help="list the built-in robots")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit robots``; returns its exit status (docs/cli.md)."""
    from rich.console import Console
    from rich.table import Table

    from ..robot import builtin_robots, load_robot

    robots = [load_robot(name) for name in builtin_robots()]
    if args.json:
        print(json_text.dumps([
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
