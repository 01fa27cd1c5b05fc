"""Shared pieces of the command line."""

from __future__ import annotations

import math

__all__ = ["UsageError", "parse_numbers"]


class UsageError(Exception):
    """Bad input from the user: reported on one line, exit status 2."""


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
