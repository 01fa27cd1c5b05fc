"""The ``ctrkit`` command line: the parser and the dispatch. Run ``ctrkit --help``.

Each command is one module of this package with ``add_parser(sub)`` and
``run(args) -> exit status``; heavy imports happen inside ``run`` so that
``ctrkit --help`` stays fast.

Exit statuses: 0 success; 2 bad input only (a ``ctrkit.InputError``: robot,
model, plant, scene or trajectory files, joint vectors, options; or an argparse
usage error), with one line ``ctrkit: error: ...`` on stderr; 1 anything else:
the command ran but its answer is a failure (not converged, unreachable), or
ctrkit or the machine failed (one line on stderr; ``--debug`` prints the
traceback). An internal bug never exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import traceback
import warnings
from pathlib import Path
from typing import Callable, Optional, Sequence

from .._version import __version__
from ..errors import Error, InputError, RobotFileWarning

#: The command modules, in the order ``ctrkit --help`` lists them.
COMMANDS = ("robots", "fk", "shape", "clearance", "workspace", "stability", "design", "demo", "fit", "eval", "plot_fit", "ik",
            "calibrate", "teleop", "replay")

# Options whose values may start with '-' (negative numbers): argparse would take
# "-0.5,0,0" for an option, so such values are glued to their option first.
_VALUE_OPTIONS = ("--joints", "--position", "--tangent", "--seed", "--wavelength", "--force", "--moment")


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


def cmake_dir() -> Path:
    """The folder of the installed C++ package's ctrkitConfig.cmake (in the wheel)."""
    return Path(__file__).resolve().parents[1] / "lib" / "cmake" / "ctrkit"


class _PrintCMakeDir(argparse.Action):
    """``--cmake-dir``: like ``pybind11 --cmakedir``, for -DCMAKE_PREFIX_PATH."""

    def __call__(self, parser, namespace, values, option_string=None):
        path = cmake_dir()
        if not (path / "ctrkitConfig.cmake").is_file():
            parser.exit(1, f"ctrkit: error: no C++ package in this installation ({path} has no "
                           "ctrkitConfig.cmake): install ctrkit with pip install .\n")
        print(path)  # stdout, for $(ctrkit --cmake-dir)
        parser.exit(0)


def printable(text: str) -> str:
    """`text` with every character that is not printable written as its escape (a newline
    as \\n): a message quoting a user's argument stays one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class _Parser(argparse.ArgumentParser):
    """argparse's parser (the commands' too: subparsers take the parent's class) whose usage
    error is one line, whatever the arguments it quotes hold."""

    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {printable(message)}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``ctrkit`` argument parser with every command of :data:`COMMANDS`."""
    parser = _Parser(
        prog="ctrkit",
        description="Kinematics and real-time control of concentric tube robots. "
        "ROBOT is a built-in name (see 'ctrkit robots') or a robot YAML file; "
        "joint values are SI (rad, m) in the robot's joint order.",
    )
    parser.add_argument("--version", action="version", version=f"ctrkit {__version__}")
    parser.add_argument("--cmake-dir", action=_PrintCMakeDir, nargs=0,
                        help="print the folder of the C++ package (ctrkitConfig.cmake) and exit: "
                             "cmake -DCMAKE_PREFIX_PATH=\"$(ctrkit --cmake-dir)\" finds ctrkit::ctrkit")
    parser.add_argument("--debug", action="store_true",
                        help="on an error, print the Python traceback (also accepted after the command)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__package__}.{name}").add_parser(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _show_robot_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A robot file's implausible value as one line on stderr; other warnings as Python shows them."""
    if issubclass(category, RobotFileWarning):
        print(f"ctrkit: warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Runs one command; returns its exit status (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    parser = build_parser()
    args = parser.parse_args(_glue_negative_values(argv))  # usage errors: SystemExit(2)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("once", RobotFileWarning)
            warnings.showwarning = _show_robot_warning
            return func(args)
    except KeyboardInterrupt:
        print("ctrkit: interrupted", file=sys.stderr)
        return 130
    except InputError as exc:
        if debug:
            traceback.print_exc()
        print(f"ctrkit: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Error as exc:
        if debug:
            traceback.print_exc()
        print(f"ctrkit: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except OSError as exc:  # the machine: a file that cannot be written, a port in use
        if debug:
            traceback.print_exc()
        print(f"ctrkit: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug in ctrkit: say so, never as bad input
        if debug:
            traceback.print_exc()
        print(f"ctrkit: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(run again with --debug for the traceback, and please report it)", file=sys.stderr)
        return 1

if __name__ == "__main__":
    sys.exit(main())
