"""The control loop from Python: scripted master trajectories and running them
through the 1 kHz loop (the loop itself is C++: ``ctrkit._core.ControlLoop``)."""

from .scripted import concat_telemetry, run_scripted
from .trajectory import MasterTrajectory, TrajectoryFileError, from_csv, point_to_point, sinusoid

__all__ = ["MasterTrajectory", "TrajectoryFileError", "concat_telemetry", "from_csv", "point_to_point",
           "run_scripted", "sinusoid"]
