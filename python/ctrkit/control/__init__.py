"""The control loop from Python: :class:`Loop` (the C++ 1 kHz loop with its
settings, kinematics and plant) and scripted master trajectories for it."""

from .loop import DEFAULT_DRIVER_LOST_AFTER_S, ExternalActuators, Loop, LoopSettings, loop_settings
from .trajectory import MasterTrajectory, TrajectoryFileError, from_csv, point_to_point, sinusoid

__all__ = ["DEFAULT_DRIVER_LOST_AFTER_S", "ExternalActuators", "Loop", "LoopSettings", "MasterTrajectory",
           "TrajectoryFileError", "from_csv", "loop_settings", "point_to_point", "sinusoid"]
