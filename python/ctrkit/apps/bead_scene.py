"""Laying out a bead scene for a robot: dice whose beads the robot can touch
along their face normals (checked on the exact model). Used by
tools/make_bead_scene.py to make the shipped scenes."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SceneError
from ..io.scene_file import Die, Scene, dodecahedron_normals

__all__ = ["make_scene"]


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
