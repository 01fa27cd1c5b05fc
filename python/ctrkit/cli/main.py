"""The ``ctrkit`` command line: the parser and the dispatch. Run ``ctrkit --help``.

Each command is one module of this package with ``add_parser(sub)`` and
``run(args) -> exit status``; heavy imports happen inside ``run`` so that
``ctrkit --help`` stays fast.

Every command exits 0 on success and 2 on bad input (robot files, joint
vectors, options), with one line ``ctrkit: error: ...`` on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Callable, Optional, Sequence

from .._version import __version__

#: The command modules, in the order ``ctrkit --help`` lists them.
COMMANDS = ("robots", "fk", "demo", "fit", "eval", "plot_fit", "ik", "teleop", "replay")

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
    for name in COMMANDS:
        importlib.import_module(f"{__package__}.{name}").add_parser(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(_glue_negative_values(argv))
    func: Callable[[argparse.Namespace], int] = args.func

    try:
        return func(args)
    except (ValueError, OSError) as exc:  # ctrkit.InputError is a ValueError
        print(f"ctrkit: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ctrkit: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
