"""Replaying a recorded master trajectory through the 1 kHz loop, with a report."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import _core
from ..control.loop import Loop
from ..control.trajectory import MasterTrajectory
from ..io.telemetry_file import write_telemetry_csv

__all__ = ["replay"]


def replay(loop: Loop, trajectory: MasterTrajectory, q0, output: Path) -> dict:
    """Runs `trajectory` through `loop` from joints q0 in real time, writes
    output/telemetry.csv and returns the summary (tracking error, loop lateness,
    deadline misses)."""
    robot = loop.robot
    tel = loop.run_scripted(trajectory, q0)
    output.mkdir(parents=True, exist_ok=True)
    write_telemetry_csv(output / "telemetry.csv", tel, robot)
    live = (tel["safety"] & _core.SAFETY_NO_COMMAND) == 0  # cycles that had a master command
    err = np.linalg.norm(tel["slave_position"][live] - tel["master_position"][live], axis=1)
    # No commanded cycle (the loop refused every command): no tracking figure (null in JSON).
    rms = float(np.sqrt(np.mean(err ** 2)) * 1e3) if err.size else None
    worst = float(err.max() * 1e3) if err.size else None
    return {"cycles": int(loop.cycles), "duration_s": trajectory.duration,
            "commanded_cycles": int(live.sum()),
            "tracking_error_rms_mm": rms,
            "tracking_error_max_mm": worst,
            "lateness_median_us": float(np.median(tel["lateness_us"])),
            "lateness_p99_us": float(np.percentile(tel["lateness_us"], 99)),
            "deadline_misses": int(loop.deadline_misses), "sched_fifo": bool(loop.realtime_granted)}
