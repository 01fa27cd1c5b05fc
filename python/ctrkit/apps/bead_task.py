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
TOUCH_S, DWELL_S, RETRACT_S = 0.8, 0.5, 0.6


@dataclass
class Plan:
    """The scripted operator's master waypoints, and when each bead is touched."""
    times: np.ndarray
    positions: np.ndarray
    tangents: np.ndarray
    touches: list  # (bead index, dwell start, dwell end, touch position, touch tangent)


def plan_visits(scene: Scene, model: Model, q_start: np.ndarray) -> Plan:
    """Waypoints visiting every bead of `scene` from joints `q_start` (module docstring); SceneError if a bead cannot be approached."""
    solver = ik_solver_for(model)
    radius = scene.bead_diameter / 2
    times, pos, tan, touches = [0.0], [], [], []
    out = model.evaluate(q_start)
    pos.append(out.position[0])
    tan.append(out.tangent[0])
    q = np.array(q_start, dtype=float)
    t = 0.0
    n = model.robot.num_tubes
    for k, bead in enumerate(scene.beads):
        p_touch, t_touch = bead.touch_pose(radius)
        p_app = p_touch + APPROACH * bead.normal
        res = solver.solve(p_app, t_touch, q)
        if res.status != "converged":
            res = solver.solve(p_app, t_touch, None)
        if res.status != "converged":
            raise SceneError(f"bead {k + 1} cannot be approached: {res.status}")
        q_app = res.joints
        # A joint-space path to the approach point, commanded as the model's tip poses.
        dq = q_app - q
        span = max(np.abs(dq[:n]).max() / 1.5, np.abs(dq[n:]).max() / 0.02 if dq.size > n else 0.0, 0.6)
        steps = max(2, int(math.ceil(span / 0.25)))
        for s in range(1, steps + 1):
            o = model.evaluate(q + dq * (s / steps))
            t += span / steps
            times.append(t)
            pos.append(o.position[0])
            tan.append(o.tangent[0])
        # Approach along the normal, dwell touching, retract.
        for dt, p in ((TOUCH_S, p_touch), (DWELL_S, p_touch), (RETRACT_S, p_app)):
            t += dt
            times.append(t)
            pos.append(p)
            tan.append(t_touch)
        dwell_end = t - RETRACT_S
        touches.append((k, dwell_end - DWELL_S, dwell_end, p_touch, t_touch))
        q = q_app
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
        sel = (tel["time"] > end - 0.05) & (tel["time"] <= end)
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
