"""Writing robot files (docs/robot-format.md): a robot with new section values,
in the format every loader reads, written atomically.

The file is the robot's canonical form (everything the loaded file said, resolved:
names, diameters, joints and limits, front plate and coupled limits when set)
with each section's stiffness and precurvature written explicitly in the robot's
own style: ``relative_EI``/``relative_GJ`` for a robot with relative stiffness,
``EI``/``GJ`` (N m^2) otherwise, and ``curvature`` (1/m).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Optional

import yaml

from .atomic import atomic_write_bytes
from .robot_file import RobotSpec

__all__ = ["robot_file_data", "write_robot_file"]

_STIFFNESS_KEYS = ("EI", "relative_EI", "E", "GJ", "relative_GJ", "curvature", "radius")


def robot_file_data(spec: RobotSpec, sections: list[list[dict]], relative: bool,
                    description: Optional[str] = None) -> dict:
    """The robot-file mapping of ``spec`` (its canonical form) with new section values.

    ``sections[i][k]``: ``{"EI", "GJ", "curvature"}`` of tube i's section k (in
    the units of the robot: ratios to tube 1's first section when ``relative``).
    """
    data = copy.deepcopy(spec.canonical)
    # The canonical form's flag; a robot file says it by relative_EI (below).
    data.pop("relative_stiffness", None)
    tubes = data["tubes"]
    if len(tubes) != len(sections):
        raise ValueError(f"{len(sections)} tubes of section values for a robot of {len(tubes)}")
    ei_key, gj_key = ("relative_EI", "relative_GJ") if relative else ("EI", "GJ")
    for tube, values in zip(tubes, sections):
        if len(tube["sections"]) != len(values):
            raise ValueError("section count mismatch")
        for sec, v in zip(tube["sections"], values):
            for key in _STIFFNESS_KEYS:
                sec.pop(key, None)
            if v["curvature"] != 0.0:
                sec["curvature"] = float(v["curvature"])
            sec[ei_key] = float(v["EI"])
            sec[gj_key] = float(v["GJ"])
    if description is not None:
        data["description"] = description
    return data


def write_robot_file(path, data: dict, comment: str = "") -> Path:
    """Writes a robot-file mapping as YAML, atomically (io/atomic.py)."""
    text = "".join(f"# {line}\n" for line in comment.splitlines())
    text += yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return atomic_write_bytes(path, text.encode("utf-8"))
