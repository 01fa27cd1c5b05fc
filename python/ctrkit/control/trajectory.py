"""Scripted master inputs for the control loop: a sinusoid, point-to-point moves
with minimum-jerk profiles, and recorded trajectories from CSV files.

A trajectory is handed to ``ControlLoop`` before it starts and is evaluated
inside the loop thread at every cycle (no Python in the loop).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ..errors import InputError
from ..io.trajectory_file import TrajectoryFileError, read_trajectory_csv

__all__ = ["MasterTrajectory", "TrajectoryFileError", "from_csv", "point_to_point", "sinusoid"]


@dataclass(frozen=True)
class MasterTrajectory:
    """A scripted master input: waypoints (times s, positions m, tangents; minimum-jerk
    between them, or ``linear``) or a sinusoid. Make one with :func:`sinusoid`,
    :func:`point_to_point` or :func:`from_csv`."""
    times: Optional[np.ndarray] = None
    positions: Optional[np.ndarray] = None
    tangents: Optional[np.ndarray] = None
    linear: bool = False
    sinusoid: Optional[dict] = None

    @property
    def duration(self) -> float:
        """Seconds from the start to the last sample."""
        return float(self.sinusoid["duration"]) if self.sinusoid else float(self.times[-1])

    def sample(self, at) -> tuple[np.ndarray, np.ndarray]:
        """The commands (positions (N, 3), unit tangents (N, 3)) at times `at` (s, within the
        duration), as the loop samples them (the same C++ trajectory); waypoints only."""
        from .. import _core

        if self.sinusoid:
            raise InputError("MasterTrajectory.sample: waypoint trajectories only")
        at = np.ascontiguousarray(at, dtype=float).reshape(-1)
        try:
            return _core.sample_waypoints(self.times, self.positions, self.tangents, self.linear, at)
        except ValueError as exc:
            raise InputError(f"MasterTrajectory.sample: {exc}") from None

    def apply(self, loop) -> None:
        """Hands the trajectory to a ``_core.ControlLoop`` before it starts."""
        if self.sinusoid:
            s = self.sinusoid
            loop.set_sinusoid(s["center"], s["tangent"], s["direction"], s["amplitude"], s["frequency"], s["duration"])
        else:
            loop.set_waypoints(self.times, self.positions, self.tangents, self.linear)


def sinusoid(center, tangent, direction, amplitude: float, frequency: float, duration: float) -> MasterTrajectory:
    """center + amplitude sin(2 pi f t) direction, tangent fixed (the paper's example: 10 mm, 10 Hz)."""
    d = np.asarray(direction, dtype=float)
    if not np.linalg.norm(d) > 0 or not amplitude > 0 or not frequency > 0 or not duration > 0:
        raise InputError("sinusoid needs a direction, and amplitude, frequency and duration > 0")
    return MasterTrajectory(sinusoid={"center": np.asarray(center, float), "tangent": np.asarray(tangent, float),
                                      "direction": d / np.linalg.norm(d), "amplitude": float(amplitude),
                                      "frequency": float(frequency), "duration": float(duration)})


def point_to_point(positions: Sequence, tangents: Sequence, durations: Sequence[float]) -> MasterTrajectory:
    """Waypoints joined by minimum-jerk moves; durations[k] is the time from waypoint k to k+1."""
    p = np.asarray(positions, dtype=float)
    t = np.asarray(tangents, dtype=float)
    d = np.asarray(durations, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or t.shape != p.shape or d.shape != (len(p) - 1,) or np.any(d <= 0):
        raise InputError("point_to_point needs N positions, N tangents and N-1 positive durations")
    return MasterTrajectory(np.concatenate([[0.0], np.cumsum(d)]), p, t, linear=False)


def from_csv(path) -> MasterTrajectory:
    """A recorded trajectory (io/trajectory_file.py: time_s, x, y, z (m), tx, ty, tz);
    linear between samples."""
    times, positions, tangents = read_trajectory_csv(path)
    return MasterTrajectory(times, positions, tangents, linear=True)
