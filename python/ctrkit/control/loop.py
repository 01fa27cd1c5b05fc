"""The 1 kHz loop from Python: :class:`Loop` owns the loop's settings, its
kinematics (the fitted model's IK or the exact model's) and its plant (the
simulated robot or a motor-driver process), and is what the demo, teleop, replay
and the bead task's planner use, so that they all run the loop they plan for.
The loop itself is C++ (``ctrkit::control::ControlLoop``)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .. import _core
from ..errors import Error, InputError
from ..io.plant_file import load_plant
from ..records import records, telemetry_dtype
from .trajectory import MasterTrajectory

__all__ = ["DEFAULT_DRIVER_LOST_AFTER_S", "ExternalActuators", "Loop", "LoopSettings", "loop_settings"]

LoopSettings = _core.LoopSettings

# A driver process silent this long is lost (the loop holds and flags it). Longer
# than the C++ default (20 ms) because the example driver is a Python process on
# a machine that may be busy; still within the 50 ms the loop must hold in.
DEFAULT_DRIVER_LOST_AFTER_S = 0.04


def loop_settings(**fields) -> LoopSettings:
    """A :class:`LoopSettings` with the given fields set (``ik_budget`` and
    ``plant_checks`` take their own objects); unknown names are a TypeError, bad
    values an InputError naming the field."""
    s = LoopSettings()
    for name, value in fields.items():
        if name.startswith("_") or not hasattr(s, name):
            raise TypeError(f"LoopSettings has no field {name!r}")
        setattr(s, name, value)
    try:
        s.validate()
    except ValueError as exc:
        raise InputError(str(exc)) from None
    return s


@dataclass(frozen=True)
class ExternalActuators:
    """The loop's plant is a motor-driver process over UDP (docs/actuator-protocol.md):
    it listens on 127.0.0.1:`port` (0: any free one), declares the driver lost after
    `lost_after_s` of silence, and takes only state packets carrying the run's
    secret (`secret`; 0: a random one, :attr:`Loop.secret`)."""
    port: int = 0
    lost_after_s: float = DEFAULT_DRIVER_LOST_AFTER_S
    secret: int = 0


def _state(name: str, doc: str) -> property:
    return property(lambda self: getattr(self._loop, name), doc=doc)


class Loop:
    """The real-time loop on `kinematics` (a fitted :class:`~ctrkit.model.Model` or
    :class:`~ctrkit.ik.ExactKinematics`: its ``cycle_ik()`` is the loop's IK).

    Args:
        kinematics: what the IK runs on; its robot is the exact model of the measured joints.
        plant_settings: a plant file's settings (``io.plant_file.load_plant``: the
            simulated actuators, the PID gains, a tip load); default the built-in plant.
        settings: the loop's :class:`LoopSettings` (default: its defaults).
        actuators: :class:`ExternalActuators` to drive a motor-driver process instead
            of the simulated robot.

    One thread drives it: start, stop, drain and set_trajectory are not for
    concurrent callers (``command`` is: any thread, any number of them).
    """

    def __init__(self, kinematics, plant_settings=None, settings: Optional[LoopSettings] = None,
                 actuators: Optional[ExternalActuators] = None):
        self.kinematics = kinematics
        self.robot = kinematics.robot
        self.settings = settings if settings is not None else LoopSettings()
        self.plant_settings = plant_settings if plant_settings is not None else load_plant()
        self.actuators = actuators
        self._dtype = telemetry_dtype(self.robot)
        try:
            if actuators is None:
                plant = _core.SimulatedPlant(self.robot.core, self.plant_settings)
            else:
                ext = _core.ExternalPlantSettings()
                ext.port = int(actuators.port)
                ext.lost_after_s = float(actuators.lost_after_s)
                ext.secret = int(actuators.secret)
                plant = _core.ExternalPlant(self.robot.core, ext)
            self._loop = _core.ControlLoop(self.robot.core, kinematics.cycle_ik(), plant, self.settings,
                                           self.plant_settings)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        except RuntimeError as exc:  # a port it cannot bind
            raise Error(str(exc)) from None

    # --- the plant ---------------------------------------------------------------
    @property
    def port(self) -> Optional[int]:
        """The UDP port the loop listens on for its motor driver (None: simulated plant)."""
        return self._loop.plant.port if self.actuators is not None else None

    @property
    def secret(self) -> Optional[int]:
        """The run's secret the motor driver must send (None: simulated plant)."""
        return self._loop.plant.secret if self.actuators is not None else None

    def driver_stats(self):
        """Packet counts of the motor-driver link (``_core.ExternalPlantStats``); None when simulated."""
        return self._loop.plant.stats() if self.actuators is not None else None

    # --- running -----------------------------------------------------------------
    def set_trajectory(self, trajectory: MasterTrajectory) -> None:
        """The scripted master the loop follows from its next start (while stopped only)."""
        trajectory.apply(self._loop)

    def start(self, q0, plant_wait_s: float = _core.DEFAULT_PLANT_WAIT_S) -> None:
        """Starts from joints q0 (a simulated plant is put there; an external one is
        waited for up to `plant_wait_s` and the loop starts where its driver is)."""
        q = np.ascontiguousarray(q0, dtype=float)
        try:
            self._loop.start(q, float(plant_wait_s))
        except ValueError as exc:
            raise InputError(str(exc)) from None
        except RuntimeError as exc:
            raise Error(str(exc)) from None

    def stop(self) -> None:
        """Stops the loop (a last hold command to the plant) and joins its thread; idempotent."""
        self._loop.stop()

    def command(self, position, tangent) -> None:
        """The newest master command (m, unit tangent; any thread)."""
        self._loop.command(np.ascontiguousarray(position, dtype=float), np.ascontiguousarray(tangent, dtype=float))

    def drain(self) -> np.ndarray:
        """Telemetry since the last drain, oldest first: a structured array
        (``control.records.telemetry_dtype``; fields time, safety, q_measured, ...)."""
        return records(self._loop.drain(), self._dtype).copy()

    def feedback(self):
        """((fx, fy, fz) N, (x, y, z) slave tip m, safety flags) of the last cycle."""
        return self._loop.feedback()

    def run_scripted(self, trajectory: MasterTrajectory, q0, progress: Optional[Callable] = None,
                     on_waiting: Optional[Callable] = None, plant_wait_s: float = 60.0) -> np.ndarray:
        """Runs `trajectory` from joints q0 in real time, draining at 30 Hz
        (``progress(t, total)`` after each drain; ``on_waiting(loop)`` before waiting
        for an external driver); returns the whole telemetry once it ends, the loop
        stops itself on a fault, or a plant fault (``_core.SAFETY_PLANT_FAULTS``: the
        driver lost or caught lying) is latched: the robot then holds until the next
        start, so the rest of the run would only hold."""
        self.set_trajectory(trajectory)
        if on_waiting is not None and self.actuators is not None:
            on_waiting(self)
        self.start(q0, plant_wait_s)
        chunks = []
        try:
            while not self._loop.trajectory_done and self._loop.running:
                time.sleep(1 / 30)
                chunks.append(self.drain())
                if np.any(chunks[-1]["safety"] & _core.SAFETY_PLANT_FAULTS):
                    break
                if progress:
                    progress(min(self._loop.time, trajectory.duration), trajectory.duration)
        finally:
            self.stop()
        chunks.append(self.drain())
        return np.concatenate(chunks)

    def udp_master(self, address: str = "127.0.0.1", port: int = 0, allow_remote: bool = False):
        """A network master input feeding this loop (``_core.UdpMaster``, docs/teleop-protocol.md)."""
        return _core.UdpMaster(self._loop, address, port, allow_remote)

    # --- state of the C++ loop (read-only) -------------------------------------------
    running = _state("running", "False once stopped, also once the loop stopped itself on a fault.")
    cycles = _state("cycles", "Cycles run since the start.")
    deadline_misses = _state("deadline_misses", "Cycles that started a whole period late.")
    ik_budget_exceeded = _state("ik_budget_exceeded", "Cycles whose IK ran over its time budget.")
    mailbox_busy = _state("mailbox_busy", "Command reads that gave up (the previous command was kept).")
    realtime_granted = _state("realtime_granted", "Whether SCHED_FIFO was granted.")
    memory_locked = _state("memory_locked", "Whether the memory was locked.")
    dropped = _state("dropped", "Telemetry records lost because nobody drained them in time.")
    fault = _state("fault", "The flags of a fault that stopped the loop by itself (0: none).")
    fault_message = _state("fault_message", "What that fault was.")
    trajectory_done = _state("trajectory_done", "The scripted trajectory has ended.")
    time = _state("time", "Seconds since the loop's time 0.")
    plant_checks = _state("plant_checks", "What the measurement checks tripped on (read while stopped).")
    ik_name = _state("ik", "The IK strategy's name (model, exact).")

    def __enter__(self) -> "Loop":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

