"""Shared pieces of the command line: number lists, robots and models named on it."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import UsageError

__all__ = ["UsageError", "model_from_arg", "parse_numbers"]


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


def model_from_arg(arg: str):
    """A model file, or a robot (built-in name or YAML file): its cached default model."""
    from ..fitting import cached_model
    from ..model import load_model
    from ..robot import load_robot

    path = Path(arg)
    if path.is_file() and path.suffix not in (".yaml", ".yml"):
        return load_model(path)
    robot = load_robot(arg)
    return cached_model(robot, on_fit=lambda p: print(
        f"ctrkit: fitting the default model of {robot.name} once (cached in {p})", file=sys.stderr))
