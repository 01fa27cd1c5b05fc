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
from .csv_input import read_csv_input

__all__ = ["CSV_COLUMNS", "MasterWriter", "TrajectoryFileError", "read_trajectory_csv", "write_master_csv"]

CSV_COLUMNS = ("time_s", "x", "y", "z", "tx", "ty", "tz")


#: Longest trajectory (s): a day. Replay runs in real time, so a time beyond this is a broken
#: file, not a session.
MAX_DURATION_S = 86400.0
#: Most samples (half an hour at the loop's 1 kHz) and bytes a trajectory file may have.
MAX_SAMPLES = 2_000_000
MAX_BYTES = 256 << 20


def read_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times from 0, positions (N, 3) m, tangents (N, 3)) of a trajectory file: a regular file
    of at most MAX_BYTES and MAX_SAMPLES rows lasting at most MAX_DURATION_S."""
    path = Path(path)
    table = read_csv_input(path, "trajectory file", MAX_BYTES, MAX_SAMPLES, TrajectoryFileError)
    if table.header != list(CSV_COLUMNS):
        raise TrajectoryFileError(f"{path}: the first line must be {','.join(CSV_COLUMNS)}")
    a = np.empty((table.rows, 7))
    n = 0
    for k, row in table:
        if len(row) != 7:
            raise TrajectoryFileError(f"{path}: line {k}: expected 7 values, got {len(row)}")
        try:
            v = [float(x) for x in row]
        except ValueError:
            raise TrajectoryFileError(f"{path}: line {k}: not a number") from None
        if not all(math.isfinite(x) for x in v):
            raise TrajectoryFileError(f"{path}: line {k}: values must be finite")
        if n and not v[0] > a[n - 1, 0]:
            raise TrajectoryFileError(f"{path}: line {k}: time {v[0]} does not increase")
        if n and not v[0] - a[0, 0] <= MAX_DURATION_S:
            raise TrajectoryFileError(f"{path}: line {k}: time {v[0]:g} s is {v[0] - a[0, 0]:.6g} s after the "
                                      f"first sample; a trajectory lasts at most {MAX_DURATION_S:g} s")
        if not math.hypot(*v[4:]) > 0:
            raise TrajectoryFileError(f"{path}: line {k}: zero tangent")
        a[n] = v
        n += 1
    if n < 2:
        raise TrajectoryFileError(f"{path}: needs at least two samples")
    a = a[:n]
    return a[:, 0] - a[0, 0], a[:, 1:4].copy(), a[:, 4:7].copy()


class MasterWriter:
    """The master commands the loop received, one row per cycle that had one (not held by the
    watchdog, not refused, not before the first command: at the loop's rate, 1 kHz), times
    strictly increasing at the file's 0.1 ms resolution so that `ctrkit replay` (or
    control.from_csv) plays it back; to an open text file, the header first. The whole-file
    writer below and teleop's streaming recording share it."""

    def __init__(self, f):
        self._w = csv.writer(f)
        self._w.writerow(list(CSV_COLUMNS))
        self._last = -math.inf

    def write(self, tel) -> int:
        """Appends the commanded cycles of `tel`; returns how many rows it wrote."""
        ok = (tel["safety"] & _core.SAFETY_NO_COMMAND) == 0
        rows = 0
        for i in np.flatnonzero(ok):
            t = round(float(tel["time"][i]), 4)
            if t <= self._last:
                continue
            self._w.writerow([f"{t:.4f}", *[f"{v:.9f}" for v in tel["master_position"][i]],
                              *[f"{v:.9f}" for v in tel["master_tangent"][i]]])
            self._last = t
            rows += 1
        return rows


def write_master_csv(path: Path, tel: dict) -> int:
    """Writes MasterWriter's rows of `tel` to `path`, atomically; returns how many."""
    with atomic_write(path, "w", newline="") as f:
        return MasterWriter(f).write(tel)
