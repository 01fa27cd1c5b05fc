"""Robot files: YAML in, a validated robot description out.

The format is documented in docs/robot-format.md. Reading and every check are in
C++ (``ctrkit::load_robot_file``, src/robot_file.cpp), the one reader a C++
program uses too; this module wraps it. Every error names the file, the place in
it and the offending value, and is a :class:`ctrkit.RobotFileError`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import _core
from ..errors import RobotFileError

__all__ = ["RobotFileError", "RobotSpec", "canonical_json", "json_safe", "parse_robot", "read_robot_file"]

DEFAULT_POISSON_RATIO = 0.3


@dataclass(frozen=True)
class RobotSpec:
    """A parsed robot: the C++ description and its canonical form.

    ``canonical`` holds every resolved number in SI units (stiffnesses as EI and
    GJ; infinite limits as floats); ``canonical_text`` is its JSON text as C++
    writes it (docs/robot-format.md, "Identity") and ``hash`` the SHA-256 of that
    text, so two files that describe the same robot have the same hash.
    """

    description: Any  # _core.RobotDescription
    canonical: dict
    hash: str
    source: str
    canonical_text: str = ""


def _limits_as_floats(canonical: dict) -> dict:
    joints = canonical.get("joints", {})
    for group in ("rotations", "translations"):
        for joint in joints.get(group, []):
            joint["limits"] = [float(v) if v in ("inf", "-inf") else v for v in joint["limits"]]
    return canonical


def spec_from_core(robot_file) -> RobotSpec:
    """A RobotSpec from a _core.RobotFile (a robot file, or the robot a model embeds)."""
    canonical = _limits_as_floats(json.loads(robot_file.canonical_json))
    return RobotSpec(robot_file.description, canonical, robot_file.hash, robot_file.source,
                     robot_file.canonical_json)


def parse_robot(data: Any, source: str = "") -> RobotSpec:
    """Validates a robot given as a dictionary (the parsed YAML).

    The dictionary is handed to the C++ reader as JSON text (a JSON document is a
    YAML document), so it meets exactly the checks a file meets.
    """
    try:
        text = json.dumps(data, ensure_ascii=False, allow_nan=True)
    except (TypeError, ValueError) as exc:
        prefix = f"{source}: " if source else ""
        raise RobotFileError(f"{prefix}cannot be read as a robot: {exc}") from None
    return spec_from_core(_core.parse_robot_yaml(text, source))  # RobotFileError from C++


def read_robot_file(path: str | Path) -> RobotSpec:
    """Reads and validates a robot YAML file (regular files of at most 1 MiB)."""
    return spec_from_core(_core.load_robot_file(str(path)))  # RobotFileError from C++


def json_safe(v: Any) -> Any:
    """A copy with infinities as the strings "inf" / "-inf" (JSON has none) and
    numpy scalars as Python numbers."""
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):  # numpy scalar
        v = v.item()
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def canonical_json(data: Any) -> str:
    """JSON text with sorted keys and round-trip floats (infinities as strings): the
    same text the C++ reader gives for a canonical robot (RobotSpec.canonical_text)."""
    return json.dumps(json_safe(data), sort_keys=True, separators=(",", ":"), allow_nan=False)
