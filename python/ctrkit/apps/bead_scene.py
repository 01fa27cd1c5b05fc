"""Laying out a bead scene for any robot: three dice whose beads the robot can
touch along their face normals, in its stable, reachable workspace (every touch
and approach pose checked on the exact model: converged, stable, within the
joint limits and the real-time model's domain). Used by ``ctrkit demo`` and
``ctrkit teleop`` for robots without a shipped scene (``default_scene``: laid
out once, then read from the cache), and by tools/make_bead_scene.py to make
the shipped scenes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..errors import InputError, SceneError
from ..io.atomic import atomic_write_bytes
from ..io.model_file import cache_dir
from ..io.scene_file import Die, Scene, builtin_scene_path, dodecahedron_normals, load_scene

__all__ = ["default_scene", "exact_pose_ok", "make_scene", "scene_cache_path"]

#: Seed of the scenes laid out for robots without a shipped one.
DEFAULT_SEED = 7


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


def exact_pose_ok(robot, q, model=None) -> bool:
    """Whether joints q are a usable pose on the exact model: within the limits, the
    forward kinematics converged, elastically stable (when the robot can say), and
    inside the real-time model's fitted domain when a model is given."""
    q = np.asarray(q, dtype=float)
    lim = robot.joint_limits
    if np.any(q < lim[:, 0] - 1e-12) or np.any(q > lim[:, 1] + 1e-12):
        return False
    if model is not None and not bool(model.in_domain(q)[0]):
        return False
    try:
        fk = robot.fk(q)
    except InputError:
        return False
    if not fk.converged:
        return False
    stable = getattr(fk, "stable", None)  # the FK's own verdict, where it gives one
    if stable is None:
        try:  # the loaded model's measure at zero load (robots with absolute stiffness)
            stable = robot.fk(q, force=np.zeros(3), stability=True).stable
        except InputError:
            stable = None  # relative stiffness: no measure; such robots are checked not to snap when fitted
    return stable is None or bool(stable)


def _spacing(robot, rng) -> float:
    """Die spacing from the workspace's size: a fifth of the spread of random tips, 12 to 30 mm."""
    tips = robot.fk_batch(robot.random_joints(200, rng)).position
    spread = float(np.linalg.norm(np.percentile(tips, 90, axis=0) - np.percentile(tips, 10, axis=0)))
    return min(0.03, max(0.012, 0.2 * spread))


def make_scene(robot, solver, rng: np.random.Generator, dice: int = 3, inradius: float = 0.005,
               bead_diameter: float = 0.002, approach: float = 0.01, spacing: Optional[float] = None,
               tries: int = 300, progress: Optional[Callable[[int, int], None]] = None) -> Scene:
    """Lays out dice whose three beads (on the three faces around one vertex) the
    robot can touch along their normals and reach from `approach` back along them.

    `solver`: an IK solver with ``solve(position, tangent, seed, exact=...)``
    (``ctrkit.ik.IKSolver`` on the robot's real-time model). For a die centre in
    front of a stable pose, the tangents the tip can have there are sampled with
    the inverse kinematics; the die is turned so that the vertex whose three
    faces look toward the robot points against their mean, and each bead is then
    checked on the exact model (touch and approach: converged, stable, within
    the limits and the model's domain). `spacing` between die centres: m (None:
    from the workspace's size). `progress(placed, tries_used)` after each try."""
    if robot.num_joints < 5:
        raise SceneError(f"{robot.name} has {robot.num_joints} joints: touching a bead along its face normal sets "
                         "the tip's position and tangent (5 degrees of freedom), so no bead scene can be laid out for "
                         "it; give one whose beads it reaches (--scene, docs/scene-format.md)")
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
    model = getattr(solver, "model", None)
    if spacing is None:
        spacing = _spacing(robot, rng)
    n = robot.num_tubes
    lim = robot.joint_limits
    placed: list[Die] = []
    for attempt in range(tries):
        if progress is not None:
            progress(len(placed), attempt)
        if len(placed) == dice:
            break
        q = robot.random_joints(1, rng)[0]
        # Translations away from their limits (room to approach), relative angles away from 0 (straight-ish
        # poses point the tip along the axis, where few tangents are reachable).
        for j in range(n, robot.num_joints):
            lo, hi = lim[j]
            q[j] = lo + (hi - lo) * rng.uniform(0.15, 0.85)
        if n > 1:
            q[1] = q[0] + rng.uniform(1.0, 2.2)
        if not exact_pose_ok(robot, q, model):
            continue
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
                nrm = normals[f]
                touch = c + rho * nrm
                res = solver.solve(touch, -nrm, seed, exact=True)
                if res.status != "converged":
                    res = solver.solve(touch, -nrm, None, exact=True)
                back = solver.solve(touch + approach * nrm, -nrm, res.joints, exact=True)
                if (res.status != "converged" or back.status != "converged"
                        or not exact_pose_ok(robot, res.joints, model) or not exact_pose_ok(robot, back.joints, model)):
                    ok = False
                    break
                seed = res.joints
            if ok:
                placed.append(Die(c, inradius, rot, float(c[2] + inradius + 0.03), faces))
                break
    if len(placed) < dice:
        raise SceneError(f"{robot.name}: could not place {dice} dice with 3 reachable, stable beads each in {tries} "
                         f"tries (placed {len(placed)}); give a scene file (--scene, docs/scene-format.md)")
    return Scene("beads", robot.name, bead_diameter, tuple(placed))


def scene_cache_path(robot) -> Path:
    """Where the scene laid out for a robot without a shipped one is kept (by its hash)."""
    return cache_dir() / "scenes" / f"beads_{robot.name}-{robot.hash[:16]}.yaml"


def default_scene(robot, model, on_make: Optional[Callable[[Path], None]] = None,
                  solver=None) -> tuple[Scene, Path]:
    """The bead scene of a robot: the shipped one for a built-in robot (unchanged), else
    one laid out by :func:`make_scene` (seed 7) on first use and cached
    (``scene_cache_path``). The IK is ``solver`` when given (e.g. an exact-model IK with
    the same ``solve(position, tangent, seed, exact=...)``), else the model's IKSolver.
    ``on_make(path)`` is called before laying one out."""
    from ..ik import IKSolver
    from ..robot import builtin_robots, load_robot

    path = builtin_scene_path(f"beads_{robot.name}")
    if path is not None and robot.name in builtin_robots() and load_robot(robot.name).hash == robot.hash:
        return load_scene(path), path
    path = scene_cache_path(robot)
    if path.exists():
        try:
            scene = load_scene(path)
            if scene.robot == robot.name:
                return scene, path
        except SceneError:
            pass  # damaged: lay it out again
    if on_make is not None:
        on_make(path)
    scene = make_scene(robot, solver if solver is not None else IKSolver(model), np.random.default_rng(DEFAULT_SEED))
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, (f"# Laid out for {robot.name} (hash {robot.hash[:16]}) by ctrkit.apps.bead_scene "
                            f"(seed {DEFAULT_SEED}). Format: docs/scene-format.md.\n" + scene.to_yaml()).encode())
    return load_scene(path), path
