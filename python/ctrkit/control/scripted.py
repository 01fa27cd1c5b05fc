"""Running a scripted master trajectory through the 1 kHz loop (the bead task,
replay), and joining drained telemetry."""

from __future__ import annotations

import time

import numpy as np

from .. import _core
from ..io.plant_file import load_plant
from .trajectory import MasterTrajectory

__all__ = ["concat_telemetry", "run_scripted"]


def concat_telemetry(chunks: list) -> dict:
    """Telemetry drained in chunks (dicts of arrays), joined per field."""
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


def run_scripted(model, trajectory: MasterTrajectory, q0, plant=None, progress=None):
    """Runs `trajectory` through a new 1 kHz loop from joints q0, in real time,
    draining the telemetry at 30 Hz (``progress(t, total)`` after each drain).
    Returns the stopped loop and its whole telemetry."""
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
