"""The C++ loop's fixed-size records as numpy structured arrays: telemetry (one
record a cycle), the IK stage's simulated cycles, and path tips. The layout of
each (field names, offsets, formats) is declared once, in the bindings
(``_core.TELEMETRY_LAYOUT`` ...); a dtype is made from it for a robot, whose
per-joint and per-tube fields take the robot's counts."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import _core

__all__ = ["follow_record_dtype", "path_tip_dtype", "records", "telemetry_dtype"]


@lru_cache(maxsize=64)
def _dtype(layout_name: str, num_joints: int, num_tubes: int) -> np.dtype:
    layout = getattr(_core, layout_name)
    extents = {"scalar": (), "3": (3,), "joints": (num_joints,), "tubes": (num_tubes,)}
    names, formats, offsets = [], [], []
    for name, offset, fmt, extent in layout["fields"]:
        names.append(name)
        shape = extents[extent]
        formats.append((np.dtype(fmt), shape) if shape else np.dtype(fmt))
        offsets.append(offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": layout["itemsize"]})


def telemetry_dtype(robot) -> np.dtype:
    """The dtype of a telemetry record of `robot` (a :class:`~ctrkit.robot.Robot`)."""
    return _dtype("TELEMETRY_LAYOUT", robot.num_joints, robot.num_tubes)


def follow_record_dtype(robot) -> np.dtype:
    """The dtype of one simulated cycle of the loop's IK stage (``_core.FollowerSimulation.run``)."""
    return _dtype("FOLLOW_RECORD_LAYOUT", robot.num_joints, robot.num_tubes)


def path_tip_dtype(robot) -> np.dtype:
    """The dtype of one row of ``_core.solve_along_path``."""
    return _dtype("PATH_TIP_LAYOUT", robot.num_joints, robot.num_tubes)


def records(raw: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """The (n, itemsize) bytes a binding returns, viewed as n records of `dtype` (no copy)."""
    return np.ascontiguousarray(raw).view(dtype).reshape(-1)
