"""Scene files: the scene of the paper's bead task (Section IV, Fig. 7),
dodecahedral dice on posts with 2 mm beads set in their faces, touched with the
tip along each face's normal; and the anatomy the robot works in.

Scene files (YAML, SI units; see docs/scene-format.md; read and checked in C++)::

    name: beads
    robot: dupont2010          # the robot the scene was laid out for
    bead_diameter: 0.002
    dice:                      # optional when there is anatomy
      - center: [x, y, z]      # m, base frame
        inradius: 0.005        # m, centre to face
        rotation: [[...], [...], [...]]   # die frame in the base frame
        post_top: 0.25       # m: the die hangs from a vertical post reaching up to this z
        beads: [0, 4, 7]       # face numbers (0..11) holding a bead
    anatomy:                   # meshes: io/anatomy.py reads them
      - mesh: vessel.stl       # STL, OBJ or PLY, relative to the scene file
        units: mm              # m or mm
        side: inside           # inside: a lumen the robot works in; outside: an obstacle
        pose: {position: [0, 0, 0], rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}   # optional
    clearance: 0.0003          # m: the smallest distance allowed from any tube's surface
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from .. import _core
from ..errors import SceneError
from .anatomy import AnatomyEntry

__all__ = ["APPROACH_DISTANCE", "Bead", "Die", "Scene", "SceneError", "builtin_scene_path", "dodecahedron_normals", "load_scene"]

PHI = (1 + 5 ** 0.5) / 2
#: The bead task approaches every bead from this far out along its normal, m (and
#: retracts there): a scene's bead asks for the touch pose and this approach pose.
APPROACH_DISTANCE = 0.010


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

    def approach_pose(self, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """The touch pose moved APPROACH_DISTANCE out along the normal (same tangent)."""
        return self.center + (radius + APPROACH_DISTANCE) * self.normal, -self.normal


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
    """A scene (docs/scene-format.md): the dice and their beads, the anatomy's meshes
    (:class:`~ctrkit.io.anatomy.AnatomyEntry`; ``io.anatomy.load_anatomy`` reads
    them) and the clearance the tubes must keep from it (m)."""
    name: str
    robot: str
    bead_diameter: float
    dice: tuple
    anatomy: tuple = ()
    clearance: float = 0.0
    source: str = ""  #: the file read ("" for a scene made in code)

    @property
    def beads(self) -> list[Bead]:
        """Every bead, die by die, in face order."""
        out = []
        for k, d in enumerate(self.dice):
            n = d.normals()
            for f in d.faces:
                out.append(Bead(k, f, d.center + d.inradius * n[f], n[f]))
        return out

    def check_bead_task(self, user: str, anatomy: bool = False) -> None:
        """Raises a SceneError unless this scene is one for the bead task as `user` (the
        command or study that runs it) runs it: beads to touch, and (unless `anatomy`: it
        plans inside one) no anatomy, whose clearance that task's planner does not check."""
        where = self.source or self.name
        if not self.beads:
            raise SceneError(f"{where}: no beads for {user} (the scene has no dice: the bead task needs beads)")
        if self.anatomy and not anatomy:
            raise SceneError(f"{where}: {user} does not plan around anatomy (its moves would not be checked for "
                             "clearance): give a scene without 'anatomy'")

    def to_yaml(self) -> str:
        """The scene as scene-file YAML text."""
        data = {"name": self.name, "robot": self.robot, "bead_diameter": self.bead_diameter}
        if self.dice:
            data["dice"] = [{"center": [float(v) for v in d.center], "inradius": float(d.inradius),
                             "rotation": [[float(v) for v in row] for row in d.rotation],
                             "post_top": float(d.post_top), "beads": [int(f) for f in d.faces]}
                            for d in self.dice]
        if self.anatomy:
            data["anatomy"] = [a.to_dict() for a in self.anatomy]
            data["clearance"] = float(self.clearance)
        return yaml.safe_dump(data, sort_keys=False)


def load_scene(path) -> Scene:
    """Reads a scene file; reading and checks are in C++ (``ctrkit::load_scene_file``);
    its meshes are read by ``ctrkit.io.anatomy.load_anatomy``."""
    core = _core.load_scene_file(str(path))  # SceneError from C++
    dice = tuple(Die(np.array(d.center, dtype=float), float(d.inradius),
                     np.array(d.rotation, dtype=float).reshape(3, 3), float(d.post_top), tuple(d.beads))
                 for d in core.dice)
    anatomy = tuple(AnatomyEntry(a.mesh, Path(a.path), a.units, float(a.scale), "inside" if a.inside else "outside",
                                 np.array(a.position, dtype=float), np.array(a.rotation, dtype=float).reshape(3, 3))
                    for a in core.anatomy)
    return Scene(core.name, core.robot, float(core.bead_diameter), dice, anatomy, float(core.clearance), str(path))


def builtin_scene_path(name: str = "beads_dupont2010") -> Optional[Path]:
    """The shipped scene file of that name, or None."""
    p = resources.files("ctrkit") / "scenes" / f"{name}.yaml"
    return Path(str(p)) if p.is_file() else None
