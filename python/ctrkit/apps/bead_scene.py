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
#: Version of the generator in the cache file's name: a scene cached by an earlier generator
#: (e.g. one whose dice the planner now refuses) is laid out again.
GENERATOR_VERSION = 3


def exact_pose_ok(robot, q, model=None) -> bool:
    """Whether joints q are a usable pose on the exact model: within the joint limits
    and the coupled limits (``Robot.check_joints``), the forward kinematics converged, elastically stable (when the robot can say), and
    inside the real-time model's fitted domain when a model is given."""
    q = np.ascontiguousarray(q, dtype=float)
    if q.shape != (robot.num_joints,) or not np.all(np.isfinite(q)) or robot.core.check_joints(q, True):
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


def _random_rotations(count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 3, 3) rotations uniform on SO(3) (from uniform unit quaternions)."""
    w, x, y, z = rng.normal(size=(4, count))
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1)], axis=1)


def _beads_ok(robot, solver, model, c, rot, normals0, faces, rho, approach, near, qs, tans, margin) -> bool:
    """Whether every bead of a die at `c` turned by `rot` is touched and approached by the IK
    (seeded from the nearby samples whose tangents are closest), checked on the exact model,
    by joints at least `margin` inside the coupled limits."""
    for f in faces:
        nrm = rot @ normals0[f]
        touch = c + rho * nrm
        res = None
        for k in near[np.argsort(-(tans[near] @ -nrm))[:3]]:
            res = solver.solve(touch, -nrm, qs[k], exact=True)
            if res.status == "converged" and exact_pose_ok(robot, res.joints, model):
                break
        if res.status != "converged" or not exact_pose_ok(robot, res.joints, model) or _slack(robot, res.joints) < margin:
            return False
        back = solver.solve(touch + approach * nrm, -nrm, res.joints, exact=True)
        if (back.status != "converged" or not exact_pose_ok(robot, back.joints, model)
                or _slack(robot, back.joints) < margin):
            return False
        # The demo's planner has no samples to seed from: it must find the bead from a cold start
        # (apps/bead_task.py, _candidate_paths: the touch cold, then the approach from it).
        cold = solver.solve(touch, -nrm, None)
        if cold.status != "converged" or solver.solve(touch + approach * nrm, -nrm, cold.joints).status != "converged":
            return False
    return True


#: Joint vectors an FK call while sampling (progress between calls).
_FK_SLICE = 1000


def _slack(robot, q) -> float:
    """How far joints q are inside the coupled limits (m; inf without any)."""
    a, b = robot.coupled_constraints
    return float(np.min(a @ q - b)) if b.size else math.inf


def make_scene(robot, solver, rng: np.random.Generator, dice: int = 3, inradius: float = 0.005,
               bead_diameter: float = 0.002, approach: float = 0.01, spacing: Optional[float] = None,
               tries: int = 1000, progress: Optional[Callable[[str, float], None]] = None,
               samples: int = 20000, margin: float = 0.003, plan_rounds: int = 6, plan: bool = True) -> Scene:
    """Lays out dice whose beads the robot can touch along their normals and reach
    from `approach` back along them: three beads a die (the three faces around one
    vertex), or, for dice where the robot's tangents cannot span those (their
    normals are 63 deg apart), two beads on neighbouring faces, else one bead.

    `solver`: an IK solver with ``solve(position, tangent, seed, exact=...)``
    (``ctrkit.ik.IKSolver`` on the robot's real-time model, or
    ``ctrkit.ik.ExactIKSolver``). The robot's feasible joint set (joint limits
    and coupled limits: ``Robot.random_joints``) is sampled (`samples` joint
    vectors, converged and stable on the exact model, inside the model's domain),
    and each sample's tip pose gives the centre of a die it would touch along a
    face normal (one bead radius plus the inradius beyond the tip, along the
    tangent). A die is placed at such a centre when the samples with centres
    near it have tangents close to the bead tangents of some turn of the
    die (turns sampled uniformly; no bead on top, where the post holds it); each
    bead is then solved by the IK from those samples and checked on the exact
    model (touch and approach: converged, stable, within the limits and the
    model's domain, and `margin` (m) inside the coupled limits: the loop's IK,
    local, tends to stall on them; and found again from a cold start of the
    touch, then the approach from it, as the demo's planner does). The scene is then planned
    as the demo plans it (``bead_task.plan_visits``: the loop's IK simulated over every move);
    a die with a bead the loop would lose is dropped and another laid out elsewhere, up to
    `plan_rounds` times (``plan=False``: not planned, the dice as placed). `spacing` between die centres: m (None: from the
    workspace's size). `progress(phase, fraction)` (``apps/progress.py``'s ProgressReport)
    through the steps that take the time: "sampling poses" (the exact FK of the samples),
    "placing dice" (dice placed of `dice`, after each try) and "planning the visits" (beads
    planned). A :class:`SceneError` names the robot and why when the dice cannot be placed."""
    if robot.num_joints < 5:
        raise SceneError(f"{robot.name} has {robot.num_joints} joints: touching a bead along its face normal sets "
                         "the tip's position and tangent (5 degrees of freedom), so no bead scene can be laid out for "
                         "it; give one whose beads it reaches (--scene, docs/scene-format.md)")
    normals0 = dodecahedron_normals()
    # Beads on the three faces around one vertex (face 0 and its two mutual neighbours); where the robot's
    # tangents cannot span them (their normals are 63 deg apart), on two neighbouring faces, else on one.
    adj = [f for f in range(12) if 0.4 < normals0[0] @ normals0[f] < 0.5]
    pair = next((a, b) for a in adj for b in adj if a < b and 0.4 < normals0[a] @ normals0[b] < 0.5)
    layouts = ((0, *pair), (0, pair[0]), (0,))
    r_b = bead_diameter / 2
    rho = inradius + r_b
    report = progress if progress is not None else (lambda phase, fraction: None)
    model = getattr(solver, "model", None)
    report("sampling poses", 0.0)
    if spacing is None:
        spacing = _spacing(robot, rng)
    qs = robot.random_joints(samples, rng)
    # In slices, to report on (each row is solved cold: the same solutions as in one call);
    # 20000 samples of a three-tube robot with a front plate take ~10 s.
    stable, tips, tans = [], [], []
    for start in range(0, len(qs), _FK_SLICE):
        report("sampling poses", start / len(qs))
        fk = robot.fk_batch(qs[start:start + _FK_SLICE])
        stable.append(np.asarray(fk.stable, dtype=bool))
        tips.append(np.asarray(fk.position))
        tans.append(np.asarray(fk.tangent))
    report("sampling poses", 1.0)
    usable, tips, tans = np.concatenate(stable), np.concatenate(tips), np.concatenate(tans)
    if model is not None:
        usable &= np.asarray(model.in_domain(qs), dtype=bool)
    if not usable.any():
        raise SceneError(f"{robot.name}: none of {samples} random joint vectors inside its limits is a converged, "
                         "stable pose" + (" inside the model's domain" if model is not None else "")
                         + "; give a scene file (--scene, docs/scene-format.md)")
    qs, tips, tans = qs[usable], tips[usable], tans[usable]
    centres = tips + rho * tans
    near_radius = rho  # samples whose die centre is this close count as touching the same die
    rotations = _random_rotations(2000, rng)
    cos_ok = math.cos(math.radians(20.0))
    from .bead_task import PlanError, plan_visits
    from ..ik import ExactKinematics

    kin = model if model is not None else ExactKinematics(robot)  # what the demo's loop runs
    placed: list[Die] = []
    rejected: list[np.ndarray] = []  # centres of dice the planner found the loop would lose a bead of
    why = {"crowded": 0, "few tangents": 0, "bead": 0, "plan": 0}
    attempt = 0
    for _round in range(plan_rounds):
        for faces in layouts:
            bead_tangents = -np.einsum("rij,fj->rfi", rotations, normals0[list(faces)])  # (R, faces, 3)
            top = np.einsum("rij,fj->rfi", rotations, normals0[list(faces)])[:, :, 2].max(axis=1) > 0.8
            misses = 0  # tries in a row that placed nothing: give this layout up after `tries` // 2
            for _ in range(tries):
                report("placing dice", len(placed) / dice)
                if len(placed) == dice or misses >= tries // 2:
                    break
                attempt += 1
                misses += 1
                c = centres[rng.integers(len(centres))]
                if any(np.linalg.norm(c - d.center) < spacing for d in placed) or any(
                        np.linalg.norm(c - r) < near_radius for r in rejected):
                    why["crowded"] += 1
                    continue
                near = np.flatnonzero(np.linalg.norm(centres - c, axis=1) < near_radius)
                # For every turn of the die, how close each bead's tangent comes to a nearby sample's tangent
                # (a bead on top, where the post holds the die, rules the turn out).
                best = np.einsum("rfi,ni->rfn", bead_tangents, tans[near]).max(axis=2)  # (R, faces) best cosines
                score = np.where(top, -2.0, best.min(axis=1))
                order = [r for r in np.argsort(-score)[:4] if score[r] > cos_ok]
                if not order:
                    why["few tangents"] += 1
                    continue
                for r in order:
                    if _beads_ok(robot, solver, model, c, rotations[r], normals0, faces, rho, approach, near, qs,
                                 tans, margin):
                        placed.append(Die(c.copy(), inradius, rotations[r], float(c[2] + inradius + 0.03), faces))
                        misses = 0
                        break
                else:
                    why["bead"] += 1
            if len(placed) == dice:
                break
        if len(placed) < dice:
            break
        # The demo's planner on the whole scene (the loop's IK simulated over every move): a die
        # with a bead it would lose is laid out again elsewhere.
        if not plan:
            return Scene("beads", robot.name, bead_diameter, tuple(placed))
        try:
            report("placing dice", 1.0)
            plan_visits(Scene("beads", robot.name, bead_diameter, tuple(placed)), kin, robot.home(),
                        progress=lambda fraction: report("planning the visits", fraction))
            return Scene("beads", robot.name, bead_diameter, tuple(placed))
        except PlanError as exc:
            die = Scene("beads", robot.name, bead_diameter, tuple(placed)).beads[exc.bead].die
            rejected.append(placed.pop(die).center)
            why["plan"] += 1
    raise SceneError(
        f"{robot.name}: could not place {dice} dice with a reachable, stable bead in {attempt} tries "
        f"(placed {len(placed)}; {len(qs)} of {samples} random joint vectors inside its limits were usable "
        f"poses): of the die centres tried, {why['crowded']} were closer than {spacing * 1e3:.0f} mm to a "
        f"placed die, at {why['few tangents']} the poses nearby had no tangents within 20 deg of the beads' "
        f"of any turn of the die (even with one bead a die), at {why['bead']} the IK did not touch and "
        f"approach every bead on the exact model, and {why['plan']} placed dice had a bead the loop's IK "
        "would lose on the way (the demo's planner); give a scene file (--scene, docs/scene-format.md)")


def scene_cache_path(robot) -> Path:
    """Where the scene laid out for a robot without a shipped one is kept (by its hash)."""
    return cache_dir() / "scenes" / f"beads_{robot.name}-{robot.hash[:16]}-v{GENERATOR_VERSION}.yaml"


def default_scene(robot, model, on_make: Optional[Callable[[Path], None]] = None,
                  solver=None, progress: Optional[Callable[[str, float], None]] = None) -> tuple[Scene, Path]:
    """The bead scene of a robot: the shipped one for a built-in robot (unchanged), else
    one laid out by :func:`make_scene` (seed 7) on first use and cached
    (``scene_cache_path``). The IK is ``solver`` when given (e.g. an exact-model IK with
    the same ``solve(position, tangent, seed, exact=...)``), else the model's IKSolver.
    ``on_make(path)`` is called before laying one out, ``progress(phase, fraction)`` while
    it is laid out (:func:`make_scene`)."""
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
    scene = make_scene(robot, solver if solver is not None else IKSolver(model), np.random.default_rng(DEFAULT_SEED),
                       progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, (f"# Laid out for {robot.name} (hash {robot.hash[:16]}) by ctrkit.apps.bead_scene "
                            f"(seed {DEFAULT_SEED}). Format: docs/scene-format.md.\n" + scene.to_yaml()).encode())
    return load_scene(path), path
