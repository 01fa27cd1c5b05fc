"""Measured tips for calibration: a CSV file (docs/calibration.md).

A header row names the robot's joints (as in its file, e.g.
``theta1,theta2,theta3,l1,l3``, in any order), then ``x,y,z`` (the measured tip
position, m, base frame) and optionally ``tx,ty,tz`` (the measured unit tip
tangent). One row per measured configuration, SI units. Every error names the
file, the line and the column, and is an :class:`InputError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..errors import InputError
from .atomic import atomic_write_bytes
from .csv_input import read_csv_input

__all__ = ["Measurements", "read_measurements"]

POSITION_COLUMNS = ("x", "y", "z")
TANGENT_COLUMNS = ("tx", "ty", "tz")
#: Most measurements (rows) and bytes a file may have. Each least-squares evaluation of the
#: calibration solves every row (about 1 ms a row on one core), so the row cap bounds a fit's time.
MAX_ROWS = 10_000
MAX_BYTES = 8 << 20


@dataclass(frozen=True)
class Measurements:
    """Measured tips: joints (N, num_joints) in the robot's joint order,
    positions (N, 3) in m, and unit tangents (N, 3) or None."""

    joints: np.ndarray
    position: np.ndarray
    tangent: Optional[np.ndarray]
    source: str = ""

    def __len__(self) -> int:
        return len(self.joints)

    def subset(self, rows) -> "Measurements":
        """The measurements at ``rows`` (an index array or mask), e.g. a held-out split."""
        t = None if self.tangent is None else self.tangent[rows]
        return Measurements(self.joints[rows], self.position[rows], t, self.source)


def read_measurements(path, joint_names: list[str]) -> Measurements:
    """Reads a measurement CSV for a robot with these joint names: a regular file of at most
    MAX_BYTES and MAX_ROWS rows (io/csv_input.py: checked before anything is parsed)."""
    path = Path(path)
    source = str(path)
    table = read_csv_input(path, "measurement file", MAX_BYTES, MAX_ROWS)
    header = table.header
    seen = set()
    for name in header:
        if name in seen:
            raise InputError(f"{source}: line 1: column {name!r} appears twice")
        seen.add(name)
    missing = [n for n in list(joint_names) + list(POSITION_COLUMNS) if n not in seen]
    if missing:
        raise InputError(
            f"{source}: line 1: missing column(s) {', '.join(missing)} (the header needs the "
            f"robot's joints {', '.join(joint_names)}, then x, y, z and optionally tx, ty, tz)"
        )
    tangent_cols = [n for n in TANGENT_COLUMNS if n in seen]
    if tangent_cols and len(tangent_cols) != 3:
        raise InputError(f"{source}: line 1: give all of tx, ty, tz or none, got {', '.join(tangent_cols)}")
    allowed = set(joint_names) | set(POSITION_COLUMNS) | set(TANGENT_COLUMNS)
    unknown = [n for n in header if n not in allowed]
    if unknown:
        raise InputError(
            f"{source}: line 1: unknown column(s) {', '.join(repr(u) for u in unknown)} "
            f"(allowed: {', '.join(joint_names)}, x, y, z, tx, ty, tz)"
        )
    if table.rows == 0:
        raise InputError(f"{source}: no measurements after the header")
    index = {name: k for k, name in enumerate(header)}
    values = np.empty((table.rows, len(header)))
    for line, row in table:
        if len(row) != len(header):
            raise InputError(f"{source}: line {line}: {len(row)} values, the header has {len(header)}")
        for c, cell in enumerate(row):
            try:
                v = float(cell.strip())
            except ValueError:
                raise InputError(f"{source}: line {line}, column {header[c]}: {cell.strip()!r} is not a number") from None
            if not math.isfinite(v):
                raise InputError(f"{source}: line {line}, column {header[c]}: {cell.strip()!r} is not finite")
            values[line - 2, c] = v
    joints = values[:, [index[n] for n in joint_names]]
    position = values[:, [index[n] for n in POSITION_COLUMNS]]
    tangent = None
    if tangent_cols:
        tangent = values[:, [index[n] for n in TANGENT_COLUMNS]]
        norms = np.linalg.norm(tangent, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
        if bad.size:
            raise InputError(
                f"{source}: line {bad[0] + 2}: the tangent (tx, ty, tz) must be a unit vector, "
                f"its length is {norms[bad[0]]:.6g}"
            )
        tangent = tangent / norms[:, None]
    return Measurements(joints, position, tangent, source)


def write_measurements(path, joint_names: list[str], m: Measurements) -> None:
    """Writes measurements in the same CSV format (round-trip floats)."""
    header = list(joint_names) + list(POSITION_COLUMNS)
    cols = [m.joints, m.position]
    if m.tangent is not None:
        header += list(TANGENT_COLUMNS)
        cols.append(m.tangent)
    table = np.hstack(cols)
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in row) for row in table]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode("utf-8"))
