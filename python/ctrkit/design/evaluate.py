"""One design's evaluation (docs/design-format.md, "Evaluation"): a handful of
arithmetic for the design-level constraints, then one C++ call
(``_core.task_reach``: the stability survey and the exact IK of every target,
no Python loop per configuration).

The result is a flat dict of numbers and short strings (a row of the results
table): the objectives (``reached_fraction``, ``min_stability``, ``cost``), the
constraint values (``violation_*``, > 0 violated), the cost of the evaluation
(``survey_ms``, ``reach_ms``, ``ik_evaluations``) and which targets were reached.

Clearance (anatomy in scenes) plugs in at :func:`evaluate_robot`: a
``clearance(robot, joints) -> (N,) m`` callable, the smallest distance from any
tube to the anatomy for each reached configuration; a configuration closer than
``clearance_margin`` does not count as reaching its target.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Optional

import numpy as np

from .. import _core
from ..errors import InputError
from ..robot import Robot
from .problem import DesignProblem

__all__ = ["Clearance", "angle_grid", "evaluate_design", "evaluate_robot", "evaluate_start", "robot_strain", "translation_samples"]

#: ``clearance(robot, joints (N, num_joints)) -> (N,)`` distances, m.
Clearance = Callable[[Robot, np.ndarray], np.ndarray]

#: The stream of unit samples every design maps into its translation limits (the
#: same for every design: their surveys are comparable, and repeatable).
SAMPLE_SEED = 20240
#: Unit vectors drawn at most (in chunks) for the samples inside the coupled limits.
MAX_SAMPLE_DRAWS = 1_000_000


def translation_samples(robot: Robot, count: int) -> np.ndarray:
    """(count, num_translations) translation vectors uniform in the robot's translation
    limits and inside its coupled limits (rejection from a fixed stream of unit
    samples; fewer rows when the coupled limits leave too little room)."""
    n, nj = robot.num_tubes, robot.num_joints
    lim = robot.joint_limits[n:]
    rng = np.random.default_rng(SAMPLE_SEED)
    found, drawn = [], 0
    have = 0
    while have < count and drawn < MAX_SAMPLE_DRAWS:
        chunk = max(256, 4 * (count - have))
        u = rng.random((chunk, nj - n))
        drawn += chunk
        q = np.zeros((chunk, nj))
        q[:, n:] = lim[:, 0] + u * (lim[:, 1] - lim[:, 0])
        ok = q[robot.within_coupled_limits(q), n:]
        found.append(ok)
        have += len(ok)
    return np.ascontiguousarray(np.concatenate(found)[:count])


def angle_grid(num_tubes: int, points: int) -> np.ndarray:
    """(points^(n-1), n-1) distal angles of tubes 2..n relative to tube 1: a uniform grid
    over the torus, shifted half a step off 0 (where the aligned robot's equilibrium sits)."""
    axis = -math.pi + (np.arange(points) + 0.5) * (2 * math.pi / points)
    mesh = np.meshgrid(*([axis] * (num_tubes - 1)), indexing="ij")
    return np.ascontiguousarray(np.stack([m.reshape(-1) for m in mesh], axis=1))


def robot_strain(robot: Robot) -> float:
    """The largest bending strain of straightening any curved section: OD / 2 x |curvature|."""
    worst = 0.0
    for t in robot.core.description.tubes:
        for s in t.sections:
            worst = max(worst, 0.5 * t.outer_diameter * abs(s.curvature))
    return worst


def _nesting(problem: DesignProblem, od: list, inner: list) -> float:
    """How far the worst tube fails to fit in the one around it (> 0: it does not), m."""
    return max(od[i + 1] + problem.study.nesting_gap - inner[i] for i in range(len(od) - 1))


def _settings(problem: DesignProblem):
    s = _core.ReachSettings()
    s.stability_margin = problem.study.stability_margin
    s.position_tolerance = problem.study.position_tolerance
    s.angle_tolerance = problem.study.angle_tolerance
    s.seeds_per_target = problem.study.seeds_per_target
    s.ik.max_evaluations = problem.study.ik_evaluations
    return s


def evaluate_robot(problem: DesignProblem, robot: Robot, *, clearance: Optional[Clearance] = None,
                   clearance_margin: float = 0.0, snap_free_only: bool = False) -> dict:
    """The survey and the targets of one robot: min_stability, reached, its cost breakdown.
    ``snap_free_only``: no target is tried when the survey's minimum is below the margin
    (the design violates the snap-free constraint; the search needs only how far)."""
    t0 = time.perf_counter()
    samples = translation_samples(robot, problem.study.translation_samples)
    psi = angle_grid(robot.num_tubes, problem.study.angle_grid)
    reach = _core.TaskReach(robot.core, _settings(problem))
    survey = reach.survey(samples, psi)
    min_stability = float(survey["min_stability"]) if len(samples) else math.nan
    poses = problem.poses
    if snap_free_only and not min_stability >= problem.study.stability_margin:
        poses = poses[:0]
    out = reach.reach(poses)
    pose_reached = np.zeros(len(problem.poses), dtype=bool)
    pose_reached[:len(poses)] = out["reached"]
    if clearance is not None and pose_reached.any():
        clear = np.asarray(clearance(robot, np.asarray(out["joints"])[pose_reached]), dtype=float)
        pose_reached[np.flatnonzero(pose_reached)[~(clear >= clearance_margin)]] = False
    reached = np.ones(problem.num_targets, dtype=bool)  # a target is reached when all its poses are
    np.logical_and.at(reached, problem.pose_target, pose_reached)
    seconds = time.perf_counter() - t0
    survey_ms = survey["microseconds"] * 1e-3
    return {
        "reached": int(reached.sum()),
        "targets": int(len(reached)),
        "reached_fraction": float(reached.mean()),
        "reached_mask": "".join("1" if r else "0" for r in reached),
        "min_stability": min_stability,
        "translation_samples": int(len(samples)),
        "equilibria": int(survey["equilibria"]),
        "seeds": int(survey["seeds"]),
        "poses": int(len(problem.poses)),
        "ik_evaluations": int(np.sum(out["evaluations"])),
        "ik_tries": int(np.sum(out["tries"])),
        "survey_ms": survey_ms,
        "reach_ms": float(np.sum(out["microseconds"])) * 1e-3,
        "evaluation_ms": seconds * 1e3,
        "joints": np.asarray(out["joints"]),
    }


def evaluate_design(problem: DesignProblem, x, *, clearance: Optional[Clearance] = None,
                    clearance_margin: float = 0.0) -> dict:
    """A design (optimiser vector x): its constraints, and, when the cheap ones hold
    (strain, nesting, length; a robot whose limits are consistent), its survey and targets."""
    t0 = time.perf_counter()
    design = problem.decode(x)
    row: dict = {"x": [float(v) for v in np.asarray(x, dtype=float).reshape(-1)]}
    for i, d in enumerate(design):
        row[f"tube{i + 1}_curvature"] = d.curvature
        row[f"tube{i + 1}_curved_length"] = d.curved_length
        row[f"tube{i + 1}_straight_length"] = d.straight_length
        row[f"tube{i + 1}_size"] = d.size
    sizes = [problem.catalogue[d.size] for d in design]
    row["max_strain"] = max(0.5 * c.outer_diameter * abs(d.curvature) for c, d in zip(sizes, design))
    row["cost"] = sum(c.cost_per_metre * d.length for c, d in zip(sizes, design))
    row["violation_strain"] = row["max_strain"] - problem.study.max_strain
    row["violation_nesting"] = _nesting(problem, [c.outer_diameter for c in sizes], [c.inner_diameter for c in sizes])
    row["violation_length"] = (max(d.length for d in design) - problem.study.max_length
                               if problem.study.max_length is not None else -math.inf)
    row.update(_not_evaluated(problem))
    cheap_ok = row["violation_strain"] <= 0 and row["violation_nesting"] <= 0 and row["violation_length"] <= 0
    if cheap_ok:
        try:
            robot = problem.robot(design)
        except InputError as exc:  # e.g. coupled limits that no joint vector meets with these lengths
            row["error"] = " ".join(str(exc).split())[:300]
            row["violation_robot"] = 1.0
        else:
            found = evaluate_robot(problem, robot, clearance=clearance, clearance_margin=clearance_margin,
                                   snap_free_only=True)
            found.pop("joints")
            row.update(found)
            row["violation_stability"] = (problem.study.stability_margin - row["min_stability"]
                                          if math.isfinite(row["min_stability"]) else 1.0)
    else:
        row["error"] = "not evaluated: " + ", ".join(
            k for k in ("strain", "nesting", "length") if row[f"violation_{k}"] > 0)
    row["feasible"] = bool(all(row[f"violation_{k}"] <= 0 for k in ("strain", "nesting", "length", "stability",
                                                                     "robot")))
    row["seconds"] = time.perf_counter() - t0
    return row


def _not_evaluated(problem: DesignProblem) -> dict:
    """The survey's and the reach's fields of a design that was not surveyed."""
    return {"reached": 0, "targets": problem.num_targets, "reached_fraction": 0.0,
            "reached_mask": "0" * problem.num_targets, "poses": int(len(problem.poses)), "min_stability": math.nan, "translation_samples": 0,
            "equilibria": 0, "seeds": 0, "ik_evaluations": 0, "ik_tries": 0, "survey_ms": 0.0, "reach_ms": 0.0,
            "evaluation_ms": 0.0, "violation_stability": 0.0, "violation_robot": 0.0, "error": ""}


def evaluate_start(problem: DesignProblem, *, clearance: Optional[Clearance] = None,
                   clearance_margin: float = 0.0) -> dict:
    """The study's base robot, evaluated as a design is (its own sections, sizes and
    limits): the figures a study starts from. Its cost prices each tube at the
    catalogue tube of its diameters (NaN when the catalogue has none)."""
    from ..io.robot_file import json_safe, parse_robot

    t0 = time.perf_counter()
    robot = Robot(parse_robot(json_safe(problem.base), problem.base_name))
    tubes = robot.core.description.tubes
    od = [t.outer_diameter for t in tubes]
    inner = [t.inner_diameter for t in tubes]
    cost = 0.0
    row: dict = {}
    for i, t in enumerate(tubes):
        match = [c for c in problem.catalogue.values()
                 if abs(c.outer_diameter - t.outer_diameter) < 1e-9 and abs(c.inner_diameter - t.inner_diameter) < 1e-9]
        cost += match[0].cost_per_metre * t.length if match else math.nan
        curved = [s for s in t.sections if s.curvature != 0.0]
        row[f"tube{i + 1}_curvature"] = curved[-1].curvature if curved else 0.0
        row[f"tube{i + 1}_curved_length"] = sum(s.length for s in curved)
        row[f"tube{i + 1}_straight_length"] = t.length - row[f"tube{i + 1}_curved_length"]
        row[f"tube{i + 1}_size"] = match[0].name if match else "-"
    row["x"] = []
    row["max_strain"] = robot_strain(robot)
    row["cost"] = cost
    row["violation_strain"] = row["max_strain"] - problem.study.max_strain
    row["violation_nesting"] = _nesting(problem, od, inner)
    row["violation_length"] = (max(t.length for t in tubes) - problem.study.max_length
                               if problem.study.max_length is not None else -math.inf)
    row.update(_not_evaluated(problem))
    found = evaluate_robot(problem, robot, clearance=clearance, clearance_margin=clearance_margin)
    found.pop("joints")
    row.update(found)
    row["violation_stability"] = (problem.study.stability_margin - row["min_stability"]
                                  if math.isfinite(row["min_stability"]) else 1.0)
    row["feasible"] = bool(all(row[f"violation_{k}"] <= 0 for k in ("strain", "nesting", "length", "stability",
                                                                     "robot")))
    row["seconds"] = time.perf_counter() - t0
    return row
