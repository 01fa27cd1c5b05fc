"""The scripted operator of the bead task (apps/bead_task.py): moves the loop's IK can
follow, a dwell long enough for the slave to settle, the error measured at the touch."""

import numpy as np
import pytest

import ctrkit
from ctrkit.apps import bead_task
from ctrkit.apps.bead_scene import default_scene
from ctrkit.control.trajectory import MasterTrajectory
from ctrkit.ik import ExactKinematics
from ctrkit.io.plant_file import load_plant
from ctrkit.io.scene_file import Scene


def test_every_planned_move_is_one_the_loops_exact_ik_follows():
    """niti6 (6 joints for a 5-dof touch): the loop's IK drifts along the null space away
    from the planner's joints, and a joint-space move planned from the planner's joints lost
    it (10 mm from the command, then held out of the workspace: beads 7-9 36-42 mm off).
    The plan is checked by running the loop's per-cycle IK over every 1 ms command."""
    robot = ctrkit.load_robot("niti6")
    kin = ExactKinematics(robot)
    scene, _ = default_scene(robot, None)
    plan = bead_task.plan_visits(scene, kin, robot.home())
    traj = MasterTrajectory(plan.times, plan.positions, plan.tangents)
    at = np.arange(1, int(plan.times[-1] * 1000)) * 1e-3  # the loop's cycle grid
    mp, mt = traj.sample(at)
    track = bead_task._loop_tracker(kin).solve_batch(np.hstack([mp, mt]), robot.home())
    assert track.position_error.max() < 0.5e-3
    for _, start, end, p, t in plan.touches:  # settled on every bead during its dwell
        sel = (at > start + 0.1) & (at <= end)
        assert track.position_error[sel].max() < 1e-6 and track.angle_error[sel].max() < 1e-6


def test_the_dwell_outlasts_the_slaves_slowest_closed_loop_pole():
    """The joint PIDs (kp, ki, kd) have a slow real pole near -ki/kp (1.4/s with the default
    plant: time constant 0.7 s), the tail of each move; the error is measured at the end of a
    dwell of two time constants and more."""
    plant = load_plant()
    for stage in (plant.rotation, plant.translation):
        poles = np.roots([1.0, stage.kd + stage.viscous, stage.kp, stage.ki])
        slow = min(abs(p.real) for p in poles)
        assert bead_task.DWELL_S - bead_task.MEASURE_S >= 2.0 / slow


@pytest.mark.parametrize("name", ["niti6"])
def test_the_demo_on_a_short_scene_reaches_the_goal_with_the_exact_ik(tmp_path, name):
    """Two beads of the built-in niti6 scene (the last of die 2, the first of die 3) through the
    real-time loop with the exact-model IK: within 0.3 mm and 0.5 deg (the issue's goal)."""
    robot = ctrkit.load_robot(name)
    scene, _ = default_scene(robot, None)
    dies = [b.die for b in scene.beads]
    beads = [dies.index(2) - 1, dies.index(2)]
    dice = sorted({scene.beads[b].die for b in beads})
    short = Scene(scene.name, scene.robot, scene.bead_diameter,
                  tuple(type(d)(d.center, d.inradius, d.rotation, d.post_top,
                                tuple(f for f in d.faces if any(scene.beads[b].die == i and scene.beads[b].face == f
                                                                for b in beads)))
                        for i, d in enumerate(scene.dice) if i in dice))
    assert len(short.beads) == 2
    summary = bead_task.run_bead_task(ExactKinematics(robot), short, tmp_path / "report")
    for b in summary["beads"]:
        assert b["position_error_mm"] <= 0.3 and b["angle_error_deg"] <= 0.5, summary["beads"]


def test_a_scene_laid_out_for_a_robot_file_can_be_planned(tmp_path, monkeypatch):
    """examples/my_robot: the generator found bead 2's approach from its sampled seeds, the planner
    (cold starts) did not, and every demo run stopped on 'bead 2 cannot be approached'; the
    generator now keeps only beads the planner finds from a cold start."""
    from pathlib import Path

    from ctrkit.ik import ik_solver_for

    monkeypatch.setenv("CTRKIT_CACHE", str(tmp_path))
    robot = ctrkit.load_robot(Path(__file__).resolve().parents[3] / "examples" / "my_robot" / "lab3.yaml")
    kin = ExactKinematics(robot)
    scene, _ = default_scene(robot, kin, solver=ik_solver_for(kin))
    plan = bead_task.plan_visits(scene, kin, robot.home())
    assert len(plan.touches) == len(scene.beads) >= 3
