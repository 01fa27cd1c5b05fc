"""Writing robot files (docs/robot-format.md): a robot with new section values,
in the format every loader reads, written atomically.

The file keeps everything the original file says (joints, limits, names, any
other key) and writes each section's stiffness and precurvature explicitly, in
the robot's own style: ``relative_EI``/``relative_GJ`` for a robot with relative
stiffness, ``EI``/``GJ`` (N m^2) otherwise, and ``curvature`` (1/m).
"""

from __future__ import annotations

import copy
import os
import tempfile
from pathlib import Path
from typing import Optional

import yaml

from .robot_file import RobotSpec

__all__ = ["robot_file_data", "write_robot_file"]

_STIFFNESS_KEYS = ("EI", "relative_EI", "E", "GJ", "relative_GJ", "curvature", "radius")


def robot_file_data(spec: RobotSpec, sections: list[list[dict]], relative: bool,
                    description: Optional[str] = None) -> dict:
    """The robot-file mapping of ``spec`` with new section values.

    ``sections[i][k]``: ``{"EI", "GJ", "curvature"}`` of tube i's section k (in
    the units of the robot: ratios to tube 1's first section when ``relative``).
    """
    original = yaml.safe_load(spec.text) if spec.text else None
    if not isinstance(original, dict):
        original = _from_canonical(spec.canonical)
    data = copy.deepcopy(original)
    tubes = data["tubes"]
    if len(tubes) != len(sections):
        raise ValueError(f"{len(sections)} tubes of section values for a robot of {len(tubes)}")
    ei_key, gj_key = ("relative_EI", "relative_GJ") if relative else ("EI", "GJ")
    for tube, values in zip(tubes, sections):
        tube.pop("E", None)  # every section now says its own stiffness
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


def _from_canonical(c: dict) -> dict:
    return {
        "name": c["name"],
        "description": c.get("description", ""),
        "poisson_ratio": c["poisson_ratio"],
        "ik_gamma": c["ik_gamma"],
        "tubes": [
            {"name": t["name"], "outer_diameter": t["outer_diameter"],
             "inner_diameter": t["inner_diameter"],
             "sections": [{"length": s["length"]} for s in t["sections"]]}
            for t in c["tubes"]
        ],
        "joints": copy.deepcopy(c["joints"]),
    }


def write_robot_file(path, data: dict, comment: str = "") -> Path:
    """Writes a robot-file mapping as YAML, atomically (temporary file, then rename)."""
    path = Path(path)
    text = "".join(f"# {line}\n" for line in comment.splitlines())
    text += yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path
