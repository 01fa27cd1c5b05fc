"""Shared pieces of the command line: number lists, robots and models named on it."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import UsageError

__all__ = ["IK_CHOICES", "UsageError", "add_ik_argument", "fit_default_model", "kinematics_from_arg", "model_from_arg",
           "parse_numbers", "random_generator"]


def parse_numbers(text: str, what: str) -> list[float]:
    """'1,2.5,-3' -> [1.0, 2.5, -3.0]; a clear UsageError otherwise."""
    values = []
    for part in text.split(","):
        part = part.strip()
        try:
            v = float(part)
        except ValueError:
            raise UsageError(f"{what}: {part!r} is not a number") from None
        if not math.isfinite(v):
            raise UsageError(f"{what}: {part!r} is not a finite number")
        values.append(v)
    return values


def random_generator(seed: int):
    """numpy's random Generator for ``--seed N``, N a whole number in [0, 2^64); a UsageError otherwise."""
    import numpy as np

    if not 0 <= seed < 2 ** 64:
        raise UsageError(f"--seed must be a whole number in [0, 2^64), got {seed}")
    return np.random.default_rng(seed)


def model_from_arg(arg: str):
    """A model file, or a robot (built-in name or YAML file): its cached default model."""
    from ..model import load_model
    from ..robot import load_robot

    path = Path(arg)
    if path.is_file() and path.suffix not in (".yaml", ".yml"):
        return load_model(path)
    robot = load_robot(arg)
    return fit_default_model(robot, lambda text: print(f"ctrkit: {text}", file=sys.stderr))


def fit_default_model(robot, say):
    """The robot's cached default model, fitted once if missing: ``say`` tells that it
    fits, and the fit's progress goes to stderr (bars on a terminal, else lines)."""
    from ..apps.progress import ProgressReport
    from ..fitting import cached_model

    with ProgressReport(f"fit {robot.name}") as report:
        return cached_model(robot, on_fit=lambda p: say(f"fitting the default model of {robot.name} once "
                                                        f"(cached in {p})"), progress=report)


IK_CHOICES = ("auto", "exact", "model")  # ik.IK_MODES


def add_ik_argument(parser) -> None:
    """Adds ``--ik exact|model|auto`` to a command that solves IK."""
    parser.add_argument("--ik", choices=IK_CHOICES, default="auto",
                        help="which IK: 'model' (the fitted real-time model, fitted once and cached if "
                             "needed), 'exact' (the exact model: no model file, no fit) or 'auto' "
                             "(default: a fitted model where one exists and is valid, else exact; says which)")


def kinematics_from_arg(arg: str, mode: str, model_file: str = None, loop: bool = True):
    """What the IK runs on for ``--ik MODE`` (``ik.select_kinematics``; ``loop``: for the
    1 kHz loop, ``ctrkit ik`` passes False), saying which on stderr (stdout stays clean for --json)."""
    from ..ik import IK_MODES, select_kinematics

    if mode not in IK_MODES:
        raise UsageError(f"--ik must be one of {', '.join(IK_MODES)}, got {mode!r}")
    return select_kinematics(arg, mode, model_file, say=lambda text: print(f"ctrkit: {text}", file=sys.stderr),
                             fit=fit_default_model, loop=loop)
