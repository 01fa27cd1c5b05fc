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
from ..control.loop import Loop, LoopSettings
from ..control.trajectory import MasterTrajectory
from ..errors import SceneError
from ..ik import ik_solver_for
from ..io import json_text
from ..io.scene_file import APPROACH_DISTANCE, Scene
from ..io.atomic import atomic_directory, atomic_savefig
from ..io.telemetry_file import write_telemetry_csv
from ..io.recording_file import write_recording_info
from ..io.trajectory_file import write_master_csv
from ..records import follow_record_dtype, records

APPROACH = APPROACH_DISTANCE  # m, out along the normal (the scene format's)
TOUCH_S, DWELL_S, RETRACT_S = 0.8, 1.5, 0.6
#: The error is measured over the last MEASURE_S of each dwell.
MEASURE_S = 0.05
#: The fewest evaluations a cycle (the exact IK: FK solves and analytic Jacobian passes; the
#: model IK: iterations) the planner assumes the loop's IK gets. The loop stops its IK at
#: LoopSettings.ik_max_iterations (8) evaluations or ik_budget_us (300 us), whichever comes
#: first, so its clock cuts a cycle at a varying count; on this class of machine an exact FK
#: evaluation costs 10-15 us and a Jacobian pass 34-42 us on one idle core (examples/my_robot),
#: so 4 fit in 300 us even at twice that cost. A clock is not repeatable: the planner simulates
#: each move with every count from this to the loop's (``_budgets``) and keeps it only when all
#: pass, since the IK's path is not monotone in its budget (examples/my_robot: a move followed
#: with 4, 5 and 8 evaluations a cycle was lost, 2.2 mm off and held, with 6 and 12).
PLAN_IK_EVALUATIONS = 4
#: A planned move is kept when the simulated loop follows every command without a hold, its IK
#: within this of every command (m), and within TOUCH_TOLERANCE of the touch during the dwell.
TRACK_TOLERANCE = 1e-4
TOUCH_TOLERANCE = 1e-6
@dataclass
class Plan:
    """The scripted operator's master waypoints, and when each bead is touched."""
    times: np.ndarray
    positions: np.ndarray
    tangents: np.ndarray
    touches: list  # (bead index, dwell start, dwell end, touch position, touch tangent)


class PlanError(SceneError):
    """A bead the planner cannot visit: no planned move is one the loop's IK follows.
    ``bead`` is its index in the scene (0-based)."""

    def __init__(self, message: str, bead: int):
        super().__init__(message)
        self.bead = bead


def _budgets(count: int, seed: int, settings: LoopSettings) -> list:
    """The per-cycle evaluation budgets a move is simulated with: the loop's
    ``ik_budget.max_evaluations``, each count down to PLAN_IK_EVALUATIONS, and a fixed
    pseudo-random mix of them (the loop's clock cuts cycles differently from one to the next)."""
    hi = settings.ik_budget.max_evaluations
    out = [np.full(count, e, dtype=np.int32) for e in range(hi, PLAN_IK_EVALUATIONS - 1, -1)]
    out.append(np.random.default_rng(seed).integers(PLAN_IK_EVALUATIONS, hi + 1, count).astype(np.int32))
    return out


def simulate_loop_ik(kinematics, commands: np.ndarray, q0: np.ndarray, twist=None, budget=None,
                     settings: Optional[LoopSettings] = None) -> np.ndarray:
    """The loop's IK stage over `commands` (N x 6: position, tangent; one a 1 ms cycle) from
    desired joints `q0`: the same C++ code as the loop's cycle (CommandFollower: the rate limits,
    the IK from the last desired joints, the holds), with the loop's IK strategy on `kinematics`,
    `budget` evaluations a cycle (a number, or one a command; None: the loop's
    ``ik_budget.max_evaluations``) and no clock, so the result is repeatable. On the exact model
    the IK starts on the branch of `twist` (the twists the loop's IK had at q0, as the loop
    carries them from cycle to cycle; None: cold, the loop's first cycle). Returns the records
    (q_desired, target_position, position_error, angle_error, evaluations, status, safety)."""
    settings = settings if settings is not None else LoopSettings()
    sim = kinematics.follower_simulation(settings, q0)
    if twist is not None and not sim.warm_start(np.ascontiguousarray(twist, dtype=float)):
        raise SceneError("no exact solution at q0 on the branch of the given twists")
    c = np.ascontiguousarray(commands, dtype=float)
    ev = np.broadcast_to(settings.ik_budget.max_evaluations if budget is None else budget, len(c))
    return records(sim.run(np.ascontiguousarray(ev, dtype=np.int32), c), follow_record_dtype(kinematics.robot))


def _joint_path(kinematics, q0: np.ndarray, q1: np.ndarray, speed: float = 1.0, twist=None):
    """Waypoints (durations, positions, tangents) of the tips along the straight joint-space
    path q0 -> q1 (at most speed * 1.5 rad/s on rotations, speed * 20 mm/s on translations, on
    average), and the branch at q1 (twists; None for a fitted model), the tips those the loop's IK
    follows (``path_tips``: on the exact model, those of the branch the loop's IK is on at q0, the
    branch of `twist`, followed by Newton from row to row; where the robot is bistable a cold
    solve at each waypoint may land on the other branch, tips the loop's IK cannot reach without
    a snap). None when the branch ends between q0 and q1."""
    n = kinematics.robot.num_tubes
    dq = q1 - q0
    span = max(np.abs(dq[:n]).max() / 1.5, np.abs(dq[n:]).max() / 0.02 if dq.size > n else 0.0, 0.6) / speed
    steps = max(2, int(math.ceil(span / 0.25)))
    # The branch between waypoints too: Newton steps of about 0.02 rad / 0.3 mm.
    fine = max(1, int(math.ceil(max(np.abs(dq[:n]).max() / 0.02,
                                    np.abs(dq[n:]).max() / 3e-4 if dq.size > n else 0.0) / steps)))
    qf = q0 + dq * (np.arange(0, steps * fine + 1)[:, None] / (steps * fine))
    tips = kinematics.path_tips(qf, twist)
    if tips is None:
        return None
    p, t, tw = tips
    return [span / steps] * steps, list(p[fine::fine]), list(t[fine::fine]), tw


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


#: Speeds of a planned move (fractions of _joint_path's), fastest first; a slower one is tried
#: when the loop's IK does not follow the faster.
SPEEDS = (1.0, 0.4, 0.15)


def _simulate_move(sims, kinds, move, p_touch, holds, dtype, score=(0, 0.0, 0.0)):
    """The loop's IK stage over a planned move (its commands), continued from each of `sims`
    (``_core.FollowerSimulation``, forked: they stay as they were) with the budgets `kinds` (one
    array each), until one misses the bead while dwelling. Returns the worst (held cycles,
    distance from the bead while dwelling, lag behind a command) over them and `score`, the
    forked simulations, and the first one's records."""
    _, _, _, commands, dwell, _ = move
    forks, first = [], None
    for sim, ev in zip(sims, kinds):
        f = sim.fork()
        rec = records(f.run(ev, commands), dtype)
        forks.append(f)
        first = rec if first is None else first
        # The loop's IK on the bead during the dwell, the target it follows the bead itself.
        on_bead = max(float(np.max(rec["position_error"][dwell])),
                      float(np.max(np.linalg.norm(rec["target_position"][dwell] - p_touch, axis=1))))
        score = (max(score[0], int(np.count_nonzero(rec["safety"] & holds))), max(score[1], on_bead),
                 max(score[2], float(np.max(rec["position_error"]))))
        if on_bead > TOUCH_TOLERANCE:
            break
    return score, forks, first


def plan_visits(scene: Scene, model, q_start: np.ndarray, settings: Optional[LoopSettings] = None,
                progress: Optional[Callable[[float], None]] = None) -> Plan:
    """Waypoints visiting every bead of `scene` from joints `q_start` (module docstring), for
    the loop with `settings` (its ``Loop.settings``; default: the defaults) on `model` (a
    fitted model or the exact kinematics: the Kinematics protocol). ``progress(fraction)``:
    the share of the beads planned, before each bead and at the end (each bead's moves are
    simulated cycle by cycle: about a second a bead).

    Each visit's move is checked before it is kept by running the loop's IK stage over
    it as the loop will (every 1 ms command, rate-limited, solved from the last desired
    joints, held where the loop holds: ``_core.FollowerSimulation``, the cycle's own code,
    its state carried from move to move as the loop carries it), once for each budget of
    ``_budgets`` (the loop's 8 evaluations a cycle down to PLAN_IK_EVALUATIONS): a move is kept at once when, with every
    budget, no cycle holds, the IK stays within TRACK_TOLERANCE of every command and within
    TOUCH_TOLERANCE of the bead while dwelling. Else it is planned again
    (``_candidate_paths``: from the joints the loop's IK will have, through the home pose,
    toward the joints of a cold solve of the touch; each at the SPEEDS), and if none is
    kept at once, the one with the fewest held cycles (then the least lag) among those on
    the bead while dwelling with every budget (a brief hold on the way, e.g. one cycle 2.004
    mm behind a fast command, is recovered from). A :class:`PlanError` (a SceneError)
    names the bead when no move touches it with every budget: the loop would lose it, and
    the demo is not run on a plan it knows to fail.

    With an anatomy (``settings.anatomy``) every cycle of a kept move keeps the clearance:
    the simulated IK is the loop's, which keeps the commanded joints clear, and a cycle at
    the wall (``fixture``) or held for clearance counts as held, so a move that would scrape
    along the wall is planned again; the visits' joints come from the anatomy-aware IK, and
    start joints that are not clear are a SceneError."""
    robot = model.robot
    settings = settings if settings is not None else LoopSettings()
    holds = _core.SAFETY_FOLLOWER_HOLDS
    anatomy = settings.anatomy.anatomy
    if anatomy is None:
        solver = ik_solver_for(model)
    else:
        # Inside an anatomy: the visits' joints are the anatomy-aware IK's, and a move that
        # touches the wall (the loop's IK at the fixture or held clear) is not kept.
        from ..clearance import Clearance
        from ..ik import ExactIKSolver, exact_ik_settings

        margin = settings.anatomy.clearance + settings.anatomy.command_margin
        # No null-space steps: where the plain IK's visit joints are clear they are kept, and
        # the moves between them stay the ones the loop's IK follows (the null space would
        # move them, and the robot with them, toward other walls).
        solver = ExactIKSolver(robot, exact_ik_settings(max_evaluations=2000, clearance=margin), anatomy=anatomy,
                               grid=True)
        holds |= _core.SAFETY_FLAGS["fixture"] | _core.SAFETY_FLAGS["clearance"]
        start = Clearance(robot, anatomy, margin=margin)(q_start)
        if not start.meets:
            raise SceneError(f"{scene.source or scene.name}: the robot's start joints (its home) are not clear of the "
                             f"anatomy: clearance {start.clearance * 1e3:.3f} mm at s = {start.arc_length * 1e3:.1f} mm "
                             f"on {start.tube}, {margin * 1e3:.3f} mm needed")
    dtype = follow_record_dtype(robot)
    radius = scene.bead_diameter / 2
    out = model.evaluate(q_start)
    times, pos, tan, touches = [0.0], [out.position[0]], [out.tangent[0]], []
    q = np.array(q_start, dtype=float)  # joints the plan's IK reached
    q_loop = q.copy()  # joints the loop's IK will have (simulated)
    branch = None  # the exact model's branch there (the IK's twists; None: the loop's first cycle, cold)
    # The loop's IK stage, one simulation per budget kind (``_budgets``), carried from move to move.
    sims = [model.follower_simulation(settings, q_start) for _ in _budgets(1, 0, settings)]
    t = 0.0
    home = robot.home()
    for k, bead in enumerate(scene.beads):
        if progress is not None:
            progress(k / len(scene.beads))
        p_touch, t_touch = bead.touch_pose(radius)
        p_app = p_touch + APPROACH * bead.normal
        kept, best, tried, deferred = None, None, 0, []
        for path, speed in ((pa, sp) for pa in _candidate_paths(solver, p_touch, t_touch, p_app, q, q_loop, home)
                            for sp in SPEEDS):
            tried += 1
            dts, ps, ts = [], [], []
            legs = list(zip(path[:-1], path[1:]))
            if np.any(path[0] != q_loop):  # start where the loop's IK is
                legs.insert(0, (q_loop, path[0]))
            tw, leg = branch, ()
            for a, b in legs:
                leg = _joint_path(model, a, b, speed, tw)
                if leg is None:
                    break
                d, p_, t_, tw = leg
                dts += d
                ps += p_
                ts += t_
            if leg is None:
                continue  # the path leaves the branch the loop's IK is on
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
            dwell = (at > seg_t[-3]) & (at <= seg_t[-2])
            move = (dts, ps, ts, np.hstack([mp, mt]), dwell, path[-1])
            kinds = _budgets(len(at), k, settings)
            clean = lambda sc: sc[0] == 0 and sc[1] <= TOUCH_TOLERANCE and sc[2] <= TRACK_TOLERANCE  # noqa: E731
            score, forks, rec = _simulate_move(sims[:1], kinds[:1], move, p_touch, holds, dtype)
            if clean(score):
                score, rest, _ = _simulate_move(sims[1:], kinds[1:], move, p_touch, holds, dtype, score)
                if clean(score):
                    kept = (move, forks + rest, rec)
                    break
            if score[1] <= TOUCH_TOLERANCE:  # on the bead with the loop's budget: held or behind on the way
                deferred.append((score[0], score[2], len(deferred), move, kinds))
            elif best is None or score < best:
                best = score  # misses the bead with the loop's own budget
        # No move followed cleanly with every budget: the least held (then least behind) of those
        # that touch the bead with every budget.
        for _, _, _, move, kinds in (sorted(deferred, key=lambda d: d[:3]) if kept is None else ()):
            score, forks, rec = _simulate_move(sims, kinds, move, p_touch, holds, dtype)
            if score[1] <= TOUCH_TOLERANCE and len(forks) == len(sims):
                kept = (move, forks, rec)
                break
            best = score if best is None else min(best, score)
        if kept is None:
            if best is None:
                raise PlanError(f"bead {k + 1} cannot be approached: " + (
                    "every planned move leaves the branch of the exact model the loop's IK is on (a snap on the way)"
                    if tried else "the IK reaches no joints 10 mm out along its normal"), k)
            raise PlanError(
                f"bead {k + 1} (die {bead.die + 1}): the loop's IK, simulated over each of {tried} planned moves, "
                f"loses it (best: {best[0]} cycles held, {best[1] * 1e3:.3f} mm off the bead while dwelling, "
                f"{best[2] * 1e3:.3f} mm behind a command); the demo would not touch it", k)
        (dts, ps, ts, _, _, q), sims, rec = kept
        q_loop, branch = rec["q_desired"][-1], sims[0].twist
        for dt, p, tt in zip(dts, ps, ts):
            t += dt
            times.append(t)
            pos.append(p)
            tan.append(tt)
        dwell_end = t - RETRACT_S
        touches.append((k, dwell_end - DWELL_S, dwell_end, p_touch, t_touch))
    if progress is not None:
        progress(1.0)
    times.append(t + 0.3)
    pos.append(pos[-1])
    tan.append(tan[-1])
    return Plan(np.array(times), np.array(pos), np.array(tan), touches)


def run_bead_task(loop: Loop, scene: Scene, output: Path, progress: Optional[Callable[[float, float], None]] = None,
                  on_waiting: Optional[Callable] = None,
                  planning: Optional[Callable[[float], None]] = None) -> dict:
    """Plans the bead task for `loop` (its kinematics and settings), runs it in real time, writes
    `output` (summary.json, telemetry.csv, master.csv, recording.json, tip_path.png) and returns the summary.
    ``planning(fraction)`` as the visits are planned (about a second a bead, before the loop
    starts), ``progress(t, total)`` at 30 Hz while it runs; ``on_waiting(loop)`` before the loop waits for an
    external actuator driver. A plant with a tip load (docs/plant-format.md) puts the modelled
    force on the tip in each bead's ``tip_force_n`` and the summary's ``load``. A fault that
    holds the robot for good (the plant's measurement not believed, ``faults``) ends the run
    early; beads after it have no errors (None)."""
    robot = loop.robot
    plant = loop.plant_settings
    q_start = robot.home()
    plan = plan_visits(scene, loop.kinematics, q_start, loop.settings, planning)
    anatomy = loop.settings.anatomy.anatomy
    tel = loop.run_scripted(MasterTrajectory(plan.times, plan.positions, plan.tangents), q_start, progress,
                            on_waiting=on_waiting)
    faults = fault_report(tel)

    beads = []
    for k, start, end, p_touch, t_touch in plan.touches:
        sel = (tel["time"] > end - MEASURE_S) & (tel["time"] <= end)
        if not np.any(sel):  # the run ended before (a fault held the robot)
            beads.append({"bead": k + 1, "die": scene.beads[k].die + 1, "position_error_mm": None,
                          "angle_error_deg": None, "time_s": float(end), "tip_force_n": None})
            continue
        p = tel["slave_position"][sel].mean(axis=0)
        tt = tel["slave_tangent"][sel].mean(axis=0)
        tt /= np.linalg.norm(tt)
        ang = math.degrees(math.atan2(np.linalg.norm(np.cross(tt, t_touch)), float(tt @ t_touch)))
        tip_force = tel["tip_force"][sel].mean(axis=0)
        beads.append({"bead": k + 1, "die": scene.beads[k].die + 1,
                      "position_error_mm": float(np.linalg.norm(p - p_touch) * 1e3),
                      "angle_error_deg": ang, "time_s": float(end),
                      "tip_force_n": float(np.linalg.norm(tip_force))})
    lat = tel["lateness_us"]
    live = (tel["safety"] & _core.SAFETY_NO_COMMAND) == 0  # cycles that had a master command
    summary = {
        "robot": robot.name,
        "ik": loop.kinematics.label,
        "beads": beads,
        "faults": faults,
        "loop": {"cycles": int(loop.cycles), "lateness_mean_us": float(np.mean(lat)),
                 "lateness_median_us": float(np.median(lat)),
                 "lateness_p99_us": float(np.percentile(lat, 99)), "lateness_max_us": float(lat.max()),
                 "deadline_misses": int(loop.deadline_misses), "sched_fifo": bool(loop.realtime_granted),
                 "memory_locked": bool(loop.memory_locked), "ik_budget_exceeded": int(loop.ik_budget_exceeded),
                 "ik_iterations_max": int(tel["ik_iterations"].max()),
                 "ik_us_median": float(np.median(tel["ik_us"])), "ik_us_p99": float(np.percentile(tel["ik_us"], 99)),
                 "telemetry_dropped": int(loop.dropped)},
        "load": _load_summary(plant, tel),
        "anatomy": _anatomy_summary(robot, scene, anatomy, tel) if anatomy is not None else None,
        "tracking_error_rms_mm": float(np.sqrt(np.mean(np.sum(
            (tel["slave_position"][live] - tel["master_position"][live]) ** 2, axis=1))) * 1e3),
    }
    # The report is swapped in whole: a run killed while writing it (even by
    # SIGKILL) leaves the previous report as it was (issue 9, defect 9).
    with atomic_directory(output) as folder:
        (folder / "summary.json").write_text(json_text.dumps(summary, indent=2))
        write_telemetry_csv(folder / "telemetry.csv", tel, robot)
        write_master_csv(folder / "master.csv", tel)
        write_recording_info(folder, robot)  # which robot made master.csv: ctrkit replay uses it
        _plot(folder / "tip_path.png", scene, tel, plan, anatomy)
    return summary


def fault_report(tel: np.ndarray) -> list:
    """The faults the telemetry shows (``_core.SAFETY_FAULTS``), in the order they first
    appeared: ``[{"flag", "meaning", "first_time_s", "cycles"}]``."""
    out = []
    for name, bit in _core.SAFETY_FLAGS.items():
        if not bit & _core.SAFETY_FAULTS:
            continue
        hit = np.flatnonzero(tel["safety"] & bit)
        if hit.size:
            out.append({"flag": name, "meaning": _core.SAFETY_MEANINGS[name],
                        "first_time_s": float(tel["time"][hit[0]]), "cycles": int(hit.size)})
    return sorted(out, key=lambda f: f["first_time_s"])


def _anatomy_summary(robot, scene, anatomy, tel) -> dict:
    """The clearance the run kept (``clearance.measured_clearance``): on the exact model of
    the measured joints."""
    from ..clearance import measured_clearance

    return measured_clearance(robot, scene, anatomy, tel)


def _load_summary(plant, tel) -> Optional[dict]:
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


def _plot(path: Path, scene: Scene, tel, plan: Plan, anatomy=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 8))
    ax = fig.add_subplot(projection="3d")
    if anatomy is not None:  # the meshes, semi-transparent (at most 4000 triangles each)
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        for k in range(anatomy.num_meshes):
            m = anatomy.mesh(k)
            v, tri = np.asarray(m.vertices()) * 1e3, np.asarray(m.triangles())
            step = max(1, len(tri) // 4000)
            ax.add_collection3d(Poly3DCollection(v[tri[::step]], alpha=0.12, edgecolor="none",
                                                 facecolor="#d98880" if m.side == "inside" else "#7f8c8d"))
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
    pts = np.vstack([sp, mp, *([[d.center * 1e3 for d in scene.dice]] if scene.dice else [])])
    ax.set_box_aspect(np.maximum(np.ptp(pts, axis=0), 1.0))  # equal scale on the three axes
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"{scene.robot or 'robot'}: bead task, tip path among the dice (equal axes)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
