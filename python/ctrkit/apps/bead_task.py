"""The bead task (paper IV.C) on the simulated robot, in real time.

A scripted operator visits every bead of the scene: it moves to a point 10 mm
out along the bead's face normal (through poses of the real-time model along a
joint-space path, so every waypoint is reachable), approaches along the normal
until the tip touches the bead, dwells, and retracts. The 1 kHz loop follows
these master commands; each bead's errors are measured at the end of its dwell
on the exact model of the measured joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .. import _core

from ..control.scripted import run_scripted
from ..control.trajectory import MasterTrajectory
from ..errors import SceneError
from ..ik import ik_solver_for
from ..io import json_text
from ..io.plant_file import load_plant
from ..io.scene_file import Scene
from ..io.atomic import atomic_directory, atomic_savefig
from ..io.telemetry_file import write_telemetry_csv
from ..io.trajectory_file import write_master_csv
from ..model import Model

APPROACH = 0.010  # m, out along the normal
TOUCH_S, DWELL_S, RETRACT_S = 0.8, 1.5, 0.6
#: The error is measured over the last MEASURE_S of each dwell.
MEASURE_S = 0.05
#: The loop's IK as the planner simulates it: per cycle (1 kHz) this many iterations (the
#: model IK) or exact FK evaluations (the exact IK), as LoopSettings.ik_max_iterations.
LOOP_IK_ITERATIONS = 8
#: A planned move is kept when the simulated loop IK stays within this of every command (m)
#: and within TOUCH_TOLERANCE of the touch during the dwell.
TRACK_TOLERANCE = 1e-4
TOUCH_TOLERANCE = 1e-6


@dataclass
class Plan:
    """The scripted operator's master waypoints, and when each bead is touched."""
    times: np.ndarray
    positions: np.ndarray
    tangents: np.ndarray
    touches: list  # (bead index, dwell start, dwell end, touch position, touch tangent)


def _loop_tracker(model):
    """The loop's per-cycle IK as a batch: each target warm-started from the last answer,
    with the loop's budget (LOOP_IK_ITERATIONS) and, for the exact IK, its stability margin."""
    from ..ik import ExactIKSolver, ExactKinematics, IKSolver, exact_ik_settings, ik_settings

    if isinstance(model, ExactKinematics):
        return ExactIKSolver(model.robot, exact_ik_settings(max_evaluations=LOOP_IK_ITERATIONS,
                                                             min_stability=_core.EXACT_LOOP_STABILITY_MARGIN))
    return IKSolver(model, ik_settings(max_iterations=LOOP_IK_ITERATIONS))


def _joint_path(model, q0: np.ndarray, q1: np.ndarray, speed: float = 1.0):
    """Waypoints (durations, positions, tangents) of the model's tips along the straight joint-space
    path q0 -> q1 (at most speed * 1.5 rad/s on rotations, speed * 20 mm/s on translations, on average)."""
    n = model.robot.num_tubes
    dq = q1 - q0
    span = max(np.abs(dq[:n]).max() / 1.5, np.abs(dq[n:]).max() / 0.02 if dq.size > n else 0.0, 0.6) / speed
    steps = max(2, int(math.ceil(span / 0.25)))
    out = model.evaluate(q0 + dq * (np.arange(1, steps + 1)[:, None] / steps))
    return [span / steps] * steps, list(out.position), list(out.tangent)


def _candidate_paths(solver, p_touch, t_touch, p_app, q, q_loop, home):
    """Joint paths (tuples of joint vectors, the last at the approach pose) to try for a visit,
    in order: from the plan's last joints `q`; from the loop's (simulated) joints; from those
    through the home pose; and through the home pose to the joints of a cold solve of the
    approach pose, and to those of the approach solved from a cold solve of the touch. Each is solved only when asked for (a generator)."""
    for via in ((q,), (q_loop,), (q_loop, home)):
        res = solver.solve(p_app, t_touch, via[-1])
        if res.status == "converged":
            yield (*via, res.joints)
    for seed in (None, "touch"):
        if seed == "touch":
            touch = solver.solve(p_touch, t_touch, None)
            if touch.status != "converged":
                continue
            seed = touch.joints
        res = solver.solve(p_app, t_touch, seed)
        if res.status == "converged":
            yield q_loop, home, res.joints


def plan_visits(scene: Scene, model: Model, q_start: np.ndarray) -> Plan:
    """Waypoints visiting every bead of `scene` from joints `q_start` (module docstring); SceneError if a bead cannot be approached.

    Each visit's move is checked before it is kept by running the loop's IK over
    it as the loop will (every 1 ms command, warm-started from the last answer,
    within the loop's per-cycle budget: ``_loop_tracker``): a move the loop's IK
    would lose (its answer more than TRACK_TOLERANCE from a command, or short of
    the bead by more than TOUCH_TOLERANCE while dwelling) is planned again
    (``_candidate_paths``: from the joints the loop's IK will have, through the
    home pose, toward the joints of a cold solve of the touch); the move the
    loop's IK follows best is kept."""
    solver = ik_solver_for(model)
    tracker = _loop_tracker(model)
    robot = model.robot
    radius = scene.bead_diameter / 2
    out = model.evaluate(q_start)
    times, pos, tan, touches = [0.0], [out.position[0]], [out.tangent[0]], []
    q = np.array(q_start, dtype=float)  # joints the plan's IK reached
    q_loop = q.copy()  # joints the loop's IK will have (simulated)
    t = 0.0
    home = robot.home()
    for k, bead in enumerate(scene.beads):
        p_touch, t_touch = bead.touch_pose(radius)
        p_app = p_touch + APPROACH * bead.normal
        kept = None
        for path, speed in ((pa, sp) for pa in _candidate_paths(solver, p_touch, t_touch, p_app, q, q_loop, home)
                            for sp in (1.0, 0.4)):
            dts, ps, ts = [], [], []
            legs = list(zip(path[:-1], path[1:]))
            if np.any(path[0] != q_loop):  # start where the loop's IK is
                legs.insert(0, (q_loop, path[0]))
            for a, b in legs:
                d, p_, t_ = _joint_path(model, a, b, speed)
                dts += d
                ps += p_
                ts += t_
            # Approach along the normal, dwell touching, retract.
            for dt, p in ((TOUCH_S, p_touch), (DWELL_S, p_touch), (RETRACT_S, p_app)):
                dts.append(dt)
                ps.append(p)
                ts.append(t_touch)
            seg_t = np.concatenate([[0.0], np.cumsum(dts)])
            traj = MasterTrajectory(seg_t, np.vstack([pos[-1], ps]), np.vstack([tan[-1], ts]))
            # The loop samples its commands at t = k ms from its start (its absolute cycle grid).
            at = np.arange(math.floor(t * 1000) + 1, math.floor((t + seg_t[-1]) * 1000) + 1) * 1e-3 - t
            at = at[(at > 0) & (at <= seg_t[-1])]
            mp, mt = traj.sample(at)
            track = tracker.solve_batch(np.hstack([mp, mt]), q_loop)
            dwell = (at > seg_t[-3]) & (at <= seg_t[-2])
            # Best: the loop's IK on the bead during the dwell, then the closest following.
            score = (float(np.max(track.position_error[dwell])) > TOUCH_TOLERANCE,
                     float(np.max(track.position_error)))
            if kept is None or score < kept[0]:
                kept = (score, dts, ps, ts, track.joints[-1], path[-1])
            if score[0] is False and score[1] <= TRACK_TOLERANCE:
                break
        if kept is None:
            raise SceneError(f"bead {k + 1} cannot be approached: the IK reaches no joints 10 mm out along its normal")
        _, dts, ps, ts, q_loop, q = kept
        for dt, p, tt in zip(dts, ps, ts):
            t += dt
            times.append(t)
            pos.append(p)
            tan.append(tt)
        dwell_end = t - RETRACT_S
        touches.append((k, dwell_end - DWELL_S, dwell_end, p_touch, t_touch))
    times.append(t + 0.3)
    pos.append(pos[-1])
    tan.append(tan[-1])
    return Plan(np.array(times), np.array(pos), np.array(tan), touches)


def run_bead_task(model: Model, scene: Scene, output: Path,
                  progress: Optional[Callable[[float, float], None]] = None, plant=None, actuator_port=None,
                  on_waiting=None) -> dict:
    """Runs the bead task in real time, writes `output` (summary.json, telemetry.csv, master.csv,
    tip_path.png) and returns the summary. ``progress(t, total)`` is called at 30 Hz. With
    `actuator_port` the loop drives an external actuator driver (see control.run_scripted).
    A plant with a tip load (docs/plant-format.md) puts the modelled force on the tip in each
    bead's ``tip_force_n`` and the summary's ``load``."""
    robot = model.robot
    plant = plant or load_plant()
    q_start = robot.home()
    plan = plan_visits(scene, model, q_start)
    loop, tel = run_scripted(model, MasterTrajectory(plan.times, plan.positions, plan.tangents), q_start, plant,
                             progress, actuator_port=actuator_port, on_waiting=on_waiting)

    beads = []
    for k, start, end, p_touch, t_touch in plan.touches:
        sel = (tel["time"] > end - MEASURE_S) & (tel["time"] <= end)
        p = tel["slave_position"][sel].mean(axis=0)
        tt = tel["slave_tangent"][sel].mean(axis=0)
        tt /= np.linalg.norm(tt)
        ang = math.degrees(math.atan2(np.linalg.norm(np.cross(tt, t_touch)), float(tt @ t_touch)))
        tip_force = tel["tip_force"][sel].mean(axis=0) if "tip_force" in tel else np.zeros(3)
        beads.append({"bead": k + 1, "die": scene.beads[k].die + 1,
                      "position_error_mm": float(np.linalg.norm(p - p_touch) * 1e3),
                      "angle_error_deg": ang, "time_s": float(end),
                      "tip_force_n": float(np.linalg.norm(tip_force))})
    lat = tel["lateness_us"]
    live = (tel["safety"] & _core.SAFETY_NO_COMMAND) == 0  # cycles that had a master command
    summary = {
        "robot": robot.name,
        "beads": beads,
        "loop": {"cycles": int(loop.cycles), "lateness_mean_us": float(np.mean(lat)),
                 "lateness_median_us": float(np.median(lat)),
                 "lateness_p99_us": float(np.percentile(lat, 99)), "lateness_max_us": float(lat.max()),
                 "deadline_misses": int(loop.deadline_misses), "sched_fifo": bool(loop.realtime_granted),
                 "memory_locked": bool(loop.memory_locked), "ik_budget_exceeded": int(loop.ik_budget_exceeded),
                 "ik_iterations_max": int(tel["ik_iterations"].max()),
                 "ik_us_median": float(np.median(tel["ik_us"])), "ik_us_p99": float(np.percentile(tel["ik_us"], 99)),
                 "telemetry_dropped": int(loop.dropped)},
        "load": _load_summary(plant, tel),
        "tracking_error_rms_mm": float(np.sqrt(np.mean(np.sum(
            (tel["slave_position"][live] - tel["master_position"][live]) ** 2, axis=1))) * 1e3),
    }
    # The report is swapped in whole: a run killed while writing it (even by
    # SIGKILL) leaves the previous report as it was (issue 9, defect 9).
    with atomic_directory(output) as folder:
        (folder / "summary.json").write_text(json_text.dumps(summary, indent=2))
        write_telemetry_csv(folder / "telemetry.csv", tel, robot)
        write_master_csv(folder / "master.csv", tel)
        _plot(folder / "tip_path.png", scene, tel, plan)
    return summary


def _load_summary(plant, tel: dict) -> Optional[dict]:
    """The plant's tip load (docs/plant-format.md) and the largest modelled tip force; None without a load."""
    load = getattr(plant, "load", None)
    if load is None or not load.active:
        return None
    out = {"force_n": list(load.force), "feedback": load.feedback, "feedback_scale": load.feedback_scale,
           "contact": None,
           "max_tip_force_n": float(np.linalg.norm(tel["tip_force"], axis=1).max()) if len(tel["time"]) else 0.0}
    if load.contact:
        out["contact"] = {"point_m": list(load.plane_point), "normal": list(load.plane_normal),
                          "stiffness_n_per_m": load.stiffness}
    return out


def _plot(path: Path, scene: Scene, tel: dict, plan: Plan) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 8))
    ax = fig.add_subplot(projection="3d")
    sp = tel["slave_position"] * 1e3
    ax.plot(sp[:, 0], sp[:, 1], sp[:, 2], lw=1.0, color="tab:blue", label="slave tip (exact model of measured joints)")
    mp = plan.positions * 1e3
    ax.plot(mp[:, 0], mp[:, 1], mp[:, 2], ".", ms=3, color="gray", label="master waypoints")
    for k, d in enumerate(scene.dice):
        c = d.center * 1e3
        ax.scatter(*c, s=600, color="wheat", edgecolor="k", alpha=0.4, label="die (centre)" if k == 0 else None)
        ax.plot([c[0], c[0]], [c[1], c[1]], [c[2], d.post_top * 1e3], color="k", lw=2,
                label="post holding the die" if k == 0 else None)
    for k, b in enumerate(scene.beads):
        c = b.center * 1e3
        ax.scatter(*c, s=40, color="silver", edgecolor="k", label="bead" if k == 0 else None)
        e = c + 8 * b.normal
        ax.plot([c[0], e[0]], [c[1], e[1]], [c[2], e[2]], color="tab:red", lw=1,
                label="face normal (8 mm): approach direction" if k == 0 else None)
    pts = np.vstack([sp, mp, [d.center * 1e3 for d in scene.dice]])
    ax.set_box_aspect(np.maximum(np.ptp(pts, axis=0), 1.0))  # equal scale on the three axes
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"{scene.robot or 'robot'}: bead task, tip path among the dice (equal axes)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
