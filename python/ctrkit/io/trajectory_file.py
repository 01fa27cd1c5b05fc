"""Master trajectory files (CSV): ``time_s,x,y,z,tx,ty,tz``, one row per sample,
SI units, time increasing. ``ctrkit replay`` reads them; recordings (``ctrkit
teleop --record``, the demo's report) write them; :func:`write_master_csv`
writes a whole file atomically (io/atomic.py)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .. import _core

from ..errors import TrajectoryFileError
from .atomic import atomic_write

__all__ = ["CSV_COLUMNS", "TrajectoryFileError", "read_trajectory_csv", "write_master_csv"]

CSV_COLUMNS = ("time_s", "x", "y", "z", "tx", "ty", "tz")


def read_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times from 0, positions (N, 3) m, tangents (N, 3)) of a trajectory file."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise TrajectoryFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not rows or [c.strip() for c in rows[0]] != list(CSV_COLUMNS):
        raise TrajectoryFileError(f"{path}: the first line must be {','.join(CSV_COLUMNS)}")
    values = []
    for k, row in enumerate(rows[1:], start=2):
        if len(row) != 7:
            raise TrajectoryFileError(f"{path}: line {k}: expected 7 values, got {len(row)}")
        try:
            v = [float(x) for x in row]
        except ValueError:
            raise TrajectoryFileError(f"{path}: line {k}: not a number") from None
        if not all(math.isfinite(x) for x in v):
            raise TrajectoryFileError(f"{path}: line {k}: values must be finite")
        if values and not v[0] > values[-1][0]:
            raise TrajectoryFileError(f"{path}: line {k}: time {v[0]} does not increase")
        if not np.linalg.norm(v[4:]) > 0:
            raise TrajectoryFileError(f"{path}: line {k}: zero tangent")
        values.append(v)
    if len(values) < 2:
        raise TrajectoryFileError(f"{path}: needs at least two samples")
    a = np.array(values)
    return a[:, 0] - a[0, 0], a[:, 1:4].copy(), a[:, 4:7].copy()


def write_master_csv(path: Path, tel: dict) -> int:
    """The master commands the loop received, one row per cycle that had one: a
    recorded trajectory that `ctrkit replay` (or control.from_csv) plays back."""
    ok = (tel["safety"] & _core.SAFETY_NO_COMMAND) == 0  # not watchdog, not refused, not before the first command
    with atomic_write(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(CSV_COLUMNS))
        for i in np.flatnonzero(ok):
            w.writerow([f"{tel['time'][i]:.4f}", *[f"{v:.9f}" for v in tel["master_position"][i]],
                        *[f"{v:.9f}" for v in tel["master_tangent"][i]]])
    return int(ok.sum())
