"""Running a scripted master trajectory through the 1 kHz loop (the bead task,
replay), and joining drained telemetry."""

from __future__ import annotations

import time

import numpy as np

from .. import _core
from ..io.plant_file import load_plant
from .trajectory import MasterTrajectory

__all__ = ["EXTERNAL_PLANT_TIMEOUT_S", "concat_telemetry", "run_scripted"]

# A driver process silent this long is lost (the loop holds and flags it). Longer
# than the C++ default (20 ms) because the example driver is a Python process on
# a machine that may be busy; still within the 50 ms the loop must hold in.
EXTERNAL_PLANT_TIMEOUT_S = 0.04


def concat_telemetry(chunks: list) -> dict:
    """Telemetry drained in chunks (dicts of arrays), joined per field."""
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}


def run_scripted(model, trajectory: MasterTrajectory, q0, plant=None, progress=None, actuator_port=None,
                 on_waiting=None, driver_timeout_s: float = 60.0):
    """Runs `trajectory` through a new 1 kHz loop from joints q0, in real time,
    draining the telemetry at 30 Hz (``progress(t, total)`` after each drain).
    Returns the stopped loop and its whole telemetry.

    `plant`: the PID gains and, for the simulated plant, its dynamics (a plant
    file's settings). With `actuator_port` (0: any free port) the loop drives an
    external actuator driver instead (docs/actuator-protocol.md): it listens on
    127.0.0.1:port, calls ``on_waiting(port)``, and starts where the driver is
    once it announces itself (within `driver_timeout_s`)."""
    gains = plant or load_plant()
    if actuator_port is None:
        # The robot as its file says (with relative stiffness flagged) for the exact model.
        if getattr(model, "kind", "model") == "exact":  # the robot itself: its exact IK, no fitted model
            loop = _core.ControlLoop(model.core, _core.LoopSettings(), gains)
        else:
            loop = _core.ControlLoop(model.core, _core.LoopSettings(), gains, model.robot.core)
    else:
        settings = _core.LoopSettings()
        settings.plant_timeout_s = EXTERNAL_PLANT_TIMEOUT_S
        loop = _core.ControlLoop.with_external_plant(model.core, settings, gains, "127.0.0.1", int(actuator_port))
        if on_waiting:
            on_waiting(loop.plant_port)
    trajectory.apply(loop)
    chunks = []
    try:
        loop.start(model.core, np.asarray(q0, dtype=float), driver_timeout_s)
    except RuntimeError as exc:
        from ..errors import Error

        raise Error(str(exc)) from None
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
