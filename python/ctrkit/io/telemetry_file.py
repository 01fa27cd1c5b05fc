"""Telemetry files (CSV): one row per loop cycle, as drained from the loop.
Written atomically (io/atomic.py): a reader sees the old file or the new one."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from .atomic import atomic_write

__all__ = ["TelemetryWriter", "telemetry_columns", "write_telemetry_csv"]


def telemetry_columns(robot) -> list:
    """The header: the robot's joint names in the joint columns."""
    return ["time_s", "lateness_us", "ik_us", "ik_iterations", "safety",
            "master_x", "master_y", "master_z", "slave_x", "slave_y", "slave_z",
            "force_x", "force_y", "force_z", *[f"q_{n}" for n in robot.joint_names],
            "tip_force_x", "tip_force_y", "tip_force_z", "clearance_m",
            "wall_force_x", "wall_force_y", "wall_force_z"]


class TelemetryWriter:
    """Rows of drained telemetry (``Loop.drain``'s structured array, or a dict of arrays), one a
    cycle, to an open text file, the header first: the whole-file writer below and teleop's
    recording (which streams one drained batch at a time) share it. After the joints, the
    plant's modelled force on the tip (N, zero without a load), the measured joints' clearance
    from the anatomy (``clearance_m``, m; empty without an anatomy or a measured tip) and the
    virtual fixture's share of the force (``wall_force_*``, N)."""

    def __init__(self, f, robot):
        self._w = csv.writer(f)
        self._w.writerow(telemetry_columns(robot))

    def write(self, tel) -> int:
        """Appends every cycle of `tel`; returns how many."""
        fields = tel.dtype.names if hasattr(tel, "dtype") else tuple(tel)
        tip_force = tel["tip_force"] if "tip_force" in fields else None
        clearance = tel["clearance"] if "clearance" in fields else None
        wall = tel["wall_force"] if "wall_force" in fields else None
        for i in range(len(tel["time"])):
            self._w.writerow([f"{tel['time'][i]:.4f}", f"{tel['lateness_us'][i]:.1f}", f"{tel['ik_us'][i]:.2f}",
                              int(tel["ik_iterations"][i]), int(tel["safety"][i]),
                              *[f"{v:.7f}" for v in tel["master_position"][i]],
                              *[f"{v:.7f}" for v in tel["slave_position"][i]],
                              *[f"{v:.4f}" for v in tel["force"][i]],
                              *[f"{v:.7f}" for v in tel["q_measured"][i]],
                              *[f"{v:.5f}" for v in (tip_force[i] if tip_force is not None else (0.0, 0.0, 0.0))],
                              f"{clearance[i]:.7f}" if clearance is not None and math.isfinite(clearance[i]) else "",
                              *[f"{v:.5f}" for v in (wall[i] if wall is not None else (0.0, 0.0, 0.0))]])
        return len(tel["time"])


def write_telemetry_csv(path: Path, tel, robot) -> None:
    """Writes drained telemetry to `path` (TelemetryWriter's columns), atomically."""
    with atomic_write(path, "w", newline="") as f:
        TelemetryWriter(f, robot).write(tel)
