"""The bead task of the paper (Section IV, Fig. 7): dodecahedral dice on posts
with 2 mm beads set in their faces, touched with the tip along each face's
normal.

Scene files (YAML, SI units; see docs/scene-format.md):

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

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

__all__ = ["Bead", "Die", "Scene", "dodecahedron_normals", "load_scene", "make_scene"]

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
    die: int
    face: int
    center: np.ndarray  #: bead centre, m (on the face)
    normal: np.ndarray  #: outward face normal

    def touch_pose(self, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Tip position on the bead's surface along the normal, tangent into the face."""
        return self.center + radius * self.normal, -self.normal


@dataclass(frozen=True)
class Die:
    center: np.ndarray
    inradius: float
    rotation: np.ndarray
    post_top: float
    faces: tuple

    def normals(self) -> np.ndarray:
        return dodecahedron_normals() @ self.rotation.T


@dataclass(frozen=True)
class Scene:
    name: str
    robot: str
    bead_diameter: float
    dice: tuple

    @property
    def beads(self) -> list[Bead]:
        out = []
        for k, d in enumerate(self.dice):
            n = d.normals()
            for f in d.faces:
                out.append(Bead(k, f, d.center + d.inradius * n[f], n[f]))
        return out

    def to_yaml(self) -> str:
        data = {"name": self.name, "robot": self.robot, "bead_diameter": self.bead_diameter,
                "dice": [{"center": [float(v) for v in d.center], "inradius": float(d.inradius),
                          "rotation": [[float(v) for v in row] for row in d.rotation],
                          "post_top": float(d.post_top), "beads": [int(f) for f in d.faces]}
                         for d in self.dice]}
        return yaml.safe_dump(data, sort_keys=False)


class SceneError(ValueError):
    pass


def _vec(v, where, n=3):
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise SceneError(f"{where}: must be {n} numbers") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise SceneError(f"{where}: must be {n} finite numbers, got {v!r}")
    return a


def load_scene(path) -> Scene:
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
        rot = np.array(d.get("rotation", np.eye(3)), dtype=float)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9):
            raise SceneError(f"{w} rotation: must be a 3x3 rotation matrix")
        faces = d.get("beads", [])
        if not isinstance(faces, list) or not all(isinstance(f, int) and 0 <= f < 12 for f in faces):
            raise SceneError(f"{w} beads: face numbers 0..11")
        inr = float(d.get("inradius", 0.005))
        if not inr > 0:
            raise SceneError(f"{w} inradius: must be > 0")
        dice.append(Die(_vec(d.get("center"), w + " center"), inr, rot, float(d.get("post_top", 0.0)),
                        tuple(faces)))
    bd = float(data.get("bead_diameter", 0.002))
    return Scene(str(data.get("name", path.stem)), str(data.get("robot", "")), bd, tuple(dice))


def _rotation_taking(a: np.ndarray, b: np.ndarray, roll: float) -> np.ndarray:
    """A rotation taking unit vector a to unit vector b, then turning by `roll` about b."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-12:
        base = np.eye(3) if c > 0 else -np.eye(3) + 2 * np.outer(_perp(a), _perp(a))
    else:
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        base = np.eye(3) + vx + vx @ vx / (1 + c)
    k = np.array([[0, -b[2], b[1]], [b[2], 0, -b[0]], [-b[1], b[0], 0]])
    roll_m = np.eye(3) + math.sin(roll) * k + (1 - math.cos(roll)) * k @ k
    return roll_m @ base


def _perp(a):
    p = np.cross(a, [1, 0, 0] if abs(a[0]) < 0.9 else [0, 1, 0])
    return p / np.linalg.norm(p)


def _fibonacci_sphere(count: int) -> np.ndarray:
    k = np.arange(count) + 0.5
    polar = np.arccos(1 - 2 * k / count)
    azimuth = math.pi * (1 + 5 ** 0.5) * k
    return np.column_stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)])


def make_scene(robot, solver, rng: np.random.Generator, dice: int = 3, inradius: float = 0.005,
               bead_diameter: float = 0.002, approach: float = 0.01, spacing: float = 0.03,
               tries: int = 200) -> Scene:
    """Lays out dice whose three beads (on the three faces around one vertex) the
    robot can touch along their normals and reach from `approach` back along them.

    For a die centre in front of a reachable pose, the tangents the tip can have
    there are sampled with the inverse kinematics; the die is turned so that the
    vertex whose three faces look toward the robot points against their mean,
    and each bead is then checked on the exact model (touch and approach)."""
    normals0 = dodecahedron_normals()
    # The vertex shared by faces 0 and its two mutual neighbours.
    adj = [f for f in range(12) if 0.4 < normals0[0] @ normals0[f] < 0.5]
    pair = next((a, b) for a in adj for b in adj if a < b and 0.4 < normals0[a] @ normals0[b] < 0.5)
    faces = (0, *pair)
    vertex = normals0[list(faces)].sum(axis=0)
    vertex /= np.linalg.norm(vertex)
    r_b = bead_diameter / 2
    rho = inradius + r_b
    dirs = _fibonacci_sphere(300)
    placed: list[Die] = []
    for _ in range(tries):
        if len(placed) == dice:
            break
        q = robot.random_joints(1, rng)[0]
        q[1] = q[0] + rng.uniform(1.0, 2.2)  # keep the pair away from its extreme bends
        fk = robot.fk(q)
        c = fk.position + rho * fk.tangent
        if any(np.linalg.norm(c - d.center) < spacing for d in placed):
            continue
        reach = [t for t in dirs if solver.solve(c - rho * t, t, q).status == "converged"]
        if len(reach) < 10:
            continue
        mean = np.mean(reach, axis=0)
        mean /= np.linalg.norm(mean)
        for roll in rng.uniform(0, 2 * math.pi, 6):
            rot = _rotation_taking(vertex, -mean, roll)
            normals = normals0 @ rot.T
            if max(normals[f][2] for f in faces) > 0.8:  # a bead on top, where the post holds the die
                continue
            ok = True
            seed = q
            for f in faces:
                n = normals[f]
                touch = c + rho * n
                res = solver.solve(touch, -n, seed, exact=True)
                if res.status != "converged":
                    res = solver.solve(touch, -n, None, exact=True)
                back = solver.solve(touch + approach * n, -n, res.joints, exact=True)
                if res.status != "converged" or back.status != "converged":
                    ok = False
                    break
                seed = res.joints
            if ok:
                placed.append(Die(c, inradius, rot, float(c[2] + inradius + 0.03), faces))
                break
    if len(placed) < dice:
        raise SceneError(f"could not place {dice} dice with 3 reachable beads each in {tries} tries")
    return Scene("beads", robot.name, bead_diameter, tuple(placed))


def builtin_scene_path(name: str = "beads_dupont2010") -> Optional[Path]:
    from importlib import resources

    p = resources.files("ctrkit") / "scenes" / f"{name}.yaml"
    return Path(str(p)) if p.is_file() else None
