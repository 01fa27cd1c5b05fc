"""Bead scene files: the scene of the paper's bead task (Section IV, Fig. 7),
dodecahedral dice on posts with 2 mm beads set in their faces, touched with the
tip along each face's normal.

Scene files (YAML, SI units; see docs/scene-format.md)::

    name: beads
    robot: dupont2010          # the robot the scene was laid out for
    bead_diameter: 0.002
    dice:
      - center: [x, y, z]      # m, base frame
        inradius: 0.005        # m, centre to face
        rotation: [[...], [...], [...]]   # die frame in the base frame
        post_top: 0.25       # m: the die hangs from a vertical post reaching up to this z
        beads: [0, 4, 7]       # face numbers (0..11) holding a bead
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from ..errors import SceneError

__all__ = ["Bead", "Die", "Scene", "SceneError", "builtin_scene_path", "dodecahedron_normals", "load_scene"]

PHI = (1 + 5 ** 0.5) / 2


def dodecahedron_normals() -> np.ndarray:
    """The 12 outward face normals of a regular dodecahedron (the icosahedron's vertices)."""
    v = []
    for a in (-1, 1):
        for b in (-1, 1):
            v += [(0, a, b * PHI), (a, b * PHI, 0), (b * PHI, 0, a)]
    v = np.array(v, dtype=float)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@dataclass(frozen=True)
class Bead:
    """A bead on a die's face: centre (m) and outward face normal."""
    die: int
    face: int
    center: np.ndarray  #: bead centre, m (on the face)
    normal: np.ndarray  #: outward face normal

    def touch_pose(self, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Tip position on the bead's surface along the normal, tangent into the face."""
        return self.center + radius * self.normal, -self.normal


@dataclass(frozen=True)
class Die:
    """A dodecahedral die: centre (m), inradius (m), rotation, post top (m), faces with beads."""
    center: np.ndarray
    inradius: float
    rotation: np.ndarray
    post_top: float
    faces: tuple

    def normals(self) -> np.ndarray:
        """The 12 outward face normals in the base frame."""
        return dodecahedron_normals() @ self.rotation.T


@dataclass(frozen=True)
class Scene:
    """A bead scene (docs/scene-format.md): the dice and their beads."""
    name: str
    robot: str
    bead_diameter: float
    dice: tuple

    @property
    def beads(self) -> list[Bead]:
        """Every bead, die by die, in face order."""
        out = []
        for k, d in enumerate(self.dice):
            n = d.normals()
            for f in d.faces:
                out.append(Bead(k, f, d.center + d.inradius * n[f], n[f]))
        return out

    def to_yaml(self) -> str:
        """The scene as scene-file YAML text."""
        data = {"name": self.name, "robot": self.robot, "bead_diameter": self.bead_diameter,
                "dice": [{"center": [float(v) for v in d.center], "inradius": float(d.inradius),
                          "rotation": [[float(v) for v in row] for row in d.rotation],
                          "post_top": float(d.post_top), "beads": [int(f) for f in d.faces]}
                         for d in self.dice]}
        return yaml.safe_dump(data, sort_keys=False)


def _vec(v, where, n=3):
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise SceneError(f"{where}: must be {n} numbers") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise SceneError(f"{where}: must be {n} finite numbers, got {v!r}")
    return a


def _number(v, where) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise SceneError(f"{where}: must be a finite number, got {v!r}")
    return float(v)


def load_scene(path) -> Scene:
    """Reads and checks a scene file; SceneError naming the file and field otherwise."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SceneError(f"{path}: cannot read: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("dice"), list) or not data["dice"]:
        raise SceneError(f"{path}: needs a list of dice")
    dice = []
    for k, d in enumerate(data["dice"]):
        w = f"{path}: dice[{k + 1}]"
        if not isinstance(d, dict):
            raise SceneError(f"{w}: must be a mapping")
        try:
            rot = np.array(d.get("rotation", np.eye(3)), dtype=float)
        except (TypeError, ValueError):
            raise SceneError(f"{w} rotation: must be a 3x3 rotation matrix") from None
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9):
            raise SceneError(f"{w} rotation: must be a 3x3 rotation matrix")
        faces = d.get("beads", [])
        if not isinstance(faces, list) or not all(isinstance(f, int) and 0 <= f < 12 for f in faces):
            raise SceneError(f"{w} beads: face numbers 0..11")
        inr = _number(d.get("inradius", 0.005), w + " inradius")
        if not inr > 0:
            raise SceneError(f"{w} inradius: must be > 0")
        dice.append(Die(_vec(d.get("center"), w + " center"), inr, rot, _number(d.get("post_top", 0.0), w + " post_top"),
                        tuple(faces)))
    bd = _number(data.get("bead_diameter", 0.002), f"{path}: bead_diameter")
    if not bd > 0:
        raise SceneError(f"{path}: bead_diameter: must be > 0, got {bd}")
    return Scene(str(data.get("name", path.stem)), str(data.get("robot", "")), bd, tuple(dice))


def builtin_scene_path(name: str = "beads_dupont2010") -> Optional[Path]:
    """The shipped scene file of that name, or None."""
    p = resources.files("ctrkit") / "scenes" / f"{name}.yaml"
    return Path(str(p)) if p.is_file() else None
