"""Scripted master inputs for the control loop: a sinusoid, point-to-point moves
with minimum-jerk profiles, and recorded trajectories from CSV files.

A trajectory is handed to ``ControlLoop`` before it starts and is evaluated
inside the loop thread at every cycle (no Python in the loop).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

__all__ = ["MasterTrajectory", "TrajectoryFileError", "concat_telemetry", "from_csv", "point_to_point", "run_scripted",
           "sinusoid"]

CSV_COLUMNS = ("time_s", "x", "y", "z", "tx", "ty", "tz")


class TrajectoryFileError(ValueError):
    pass


@dataclass(frozen=True)
class MasterTrajectory:
    times: Optional[np.ndarray] = None
    positions: Optional[np.ndarray] = None
    tangents: Optional[np.ndarray] = None
    linear: bool = False
    sinusoid: Optional[dict] = None

    @property
    def duration(self) -> float:
        return float(self.sinusoid["duration"]) if self.sinusoid else float(self.times[-1])

    def apply(self, loop) -> None:
        if self.sinusoid:
            s = self.sinusoid
            loop.set_sinusoid(s["center"], s["tangent"], s["direction"], s["amplitude"], s["frequency"], s["duration"])
        else:
            loop.set_waypoints(self.times, self.positions, self.tangents, self.linear)


def sinusoid(center, tangent, direction, amplitude: float, frequency: float, duration: float) -> MasterTrajectory:
    """center + amplitude sin(2 pi f t) direction, tangent fixed (the paper's example: 10 mm, 10 Hz)."""
    d = np.asarray(direction, dtype=float)
    if not np.linalg.norm(d) > 0 or not amplitude > 0 or not frequency > 0 or not duration > 0:
        raise ValueError("sinusoid needs a direction, and amplitude, frequency and duration > 0")
    return MasterTrajectory(sinusoid={"center": np.asarray(center, float), "tangent": np.asarray(tangent, float),
                                      "direction": d / np.linalg.norm(d), "amplitude": float(amplitude),
                                      "frequency": float(frequency), "duration": float(duration)})


def point_to_point(positions: Sequence, tangents: Sequence, durations: Sequence[float]) -> MasterTrajectory:
    """Waypoints joined by minimum-jerk moves; durations[k] is the time from waypoint k to k+1."""
    p = np.asarray(positions, dtype=float)
    t = np.asarray(tangents, dtype=float)
    d = np.asarray(durations, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or t.shape != p.shape or d.shape != (len(p) - 1,) or np.any(d <= 0):
        raise ValueError("point_to_point needs N positions, N tangents and N-1 positive durations")
    return MasterTrajectory(np.concatenate([[0.0], np.cumsum(d)]), p, t, linear=False)


def from_csv(path) -> MasterTrajectory:
    """A recorded trajectory: columns time_s, x, y, z (m), tx, ty, tz; linear between samples."""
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
    return MasterTrajectory(a[:, 0] - a[0, 0], a[:, 1:4].copy(), a[:, 4:7].copy(), linear=True)


def concat_telemetry(chunks: list) -> dict:
    """Telemetry drained in chunks (dicts of arrays), joined per field."""
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


def run_scripted(model, trajectory: MasterTrajectory, q0, plant=None, progress=None):
    """Runs `trajectory` through a new 1 kHz loop from joints q0, in real time,
    draining the telemetry at 30 Hz (``progress(t, total)`` after each drain).
    Returns the stopped loop and its whole telemetry."""
    import time

    from . import _core
    from .plant import load_plant

    loop = _core.ControlLoop(model.core, _core.LoopSettings(), plant or load_plant())
    trajectory.apply(loop)
    chunks = []
    loop.start(model.core, np.asarray(q0, dtype=float))
    try:
        while not loop.trajectory_done:
            time.sleep(1 / 30)
            chunks.append(loop.drain(model.core))
            if progress:
                progress(min(loop.time, trajectory.duration), trajectory.duration)
    finally:
        loop.stop()
    chunks.append(loop.drain(model.core))
    return loop, concat_telemetry(chunks)
