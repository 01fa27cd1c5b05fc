"""The scripted operator of the bead task (apps/bead_task.py): moves the loop's IK can
follow, a dwell long enough for the slave to settle, the error measured at the touch."""

import numpy as np
import pytest

import ctrkit
from ctrkit import _core
from ctrkit.control import Loop
from ctrkit.apps import bead_task
from ctrkit.apps.bead_scene import default_scene
from ctrkit.control.trajectory import MasterTrajectory
from ctrkit.ik import ExactKinematics
from ctrkit.io.plant_file import load_plant
from ctrkit.io.scene_file import Scene


@pytest.mark.parametrize("name", ["niti6", pytest.param("examples/my_robot/lab3.yaml", marks=pytest.mark.slow)])
def test_the_whole_plan_is_followed_by_the_loops_ik_stage_at_every_budget(name):
    """niti6 (6 joints for a 5-dof touch): the loop's IK drifts along the null space away
    from the planner's joints, and a joint-space move planned from the planner's joints lost
    it (10 mm from the command, then held out of the workspace: beads 7-9 36-42 mm off).
    examples/my_robot (bistable in places): the planner's cold FK put waypoints on the other
    branch (44 mm jumps), and its IK simulation (no rate limits, no holds, 8 evaluations a cycle
    with no clock) passed a move the loop, its clock cutting cycles at 6 or 7, lost (die 3, 44 mm).
    The plan is checked here as the loop runs it: one run of the loop's IK stage (the cycle's own
    code) over every 1 ms command from the home, carrying its state from move to move, with each
    evaluation budget the loop's clock may leave it. The robot file's scene is laid out by the
    generator (on examples/my_robot it found bead 2's approach from its sampled seeds, the planner's
    cold starts did not, and every demo run stopped on 'bead 2 cannot be approached': it keeps only
    beads the planner finds, now by planning the whole scene)."""
    from pathlib import Path

    from ctrkit.apps.bead_scene import make_scene
    from ctrkit.ik import ik_solver_for

    if name.endswith(".yaml"):  # laid out by the generator (fewer samples than the demo's, to be quick)
        robot = ctrkit.load_robot(Path(__file__).resolve().parents[3] / name)
        kin = ExactKinematics(robot)
        scene = make_scene(robot, ik_solver_for(kin), np.random.default_rng(7), samples=4000, dice=2)
    else:
        robot = ctrkit.load_robot(name)
        kin = ExactKinematics(robot)
        scene, _ = default_scene(robot, None)
    plan = bead_task.plan_visits(scene, kin, robot.home())
    assert len(plan.touches) == len(scene.beads) >= 2
    traj = MasterTrajectory(plan.times, plan.positions, plan.tangents)
    at = np.arange(1, int(plan.times[-1] * 1000)) * 1e-3  # the loop's cycle grid
    mp, mt = traj.sample(at)
    holds = _core.SAFETY_FOLLOWER_HOLDS
    for budget in range(bead_task.PLAN_IK_EVALUATIONS, 9):
        sim = bead_task.simulate_loop_ik(kin, np.hstack([mp, mt]), robot.home(), None, budget)
        assert np.count_nonzero(sim["safety"] & holds) < 0.001 * len(at), budget  # at most brief holds on the way
        for _, start, end, p, t in plan.touches:  # settled on every bead during its dwell
            sel = (at > start + 0.1) & (at <= end)
            assert sim["position_error"][sel].max() < 1e-6 and sim["angle_error"][sel].max() < 1e-6, budget
            assert np.abs(sim["target_position"][sel] - p).max() < 1e-9, budget


def test_the_dwell_outlasts_the_slaves_slowest_closed_loop_pole():
    """The joint PIDs (kp, ki, kd) have a slow real pole near -ki/kp (1.4/s with the default
    plant: time constant 0.7 s), the tail of each move; the error is measured at the end of a
    dwell of two time constants and more."""
    plant = load_plant()
    for stage in (plant.rotation, plant.translation):
        poles = np.roots([1.0, stage.kd + stage.viscous, stage.kp, stage.ki])
        slow = min(abs(p.real) for p in poles)
        assert bead_task.DWELL_S - bead_task.MEASURE_S >= 2.0 / slow


@pytest.mark.realtime
@pytest.mark.parametrize("name", ["niti6"])
def test_the_demo_on_a_short_scene_reaches_the_goal_with_the_exact_ik(tmp_path, name):
    """The first die of the built-in niti6 scene (two beads) through the real-time loop with the
    exact-model IK: within 0.3 mm and 0.5 deg (the issue's goal)."""
    robot = ctrkit.load_robot(name)
    scene, _ = default_scene(robot, None)
    beads = [0, 1]
    dice = sorted({scene.beads[b].die for b in beads})
    short = Scene(scene.name, scene.robot, scene.bead_diameter,
                  tuple(type(d)(d.center, d.inradius, d.rotation, d.post_top,
                                tuple(f for f in d.faces if any(scene.beads[b].die == i and scene.beads[b].face == f
                                                                for b in beads)))
                        for i, d in enumerate(scene.dice) if i in dice))
    assert len(short.beads) == 2
    summary = bead_task.run_bead_task(Loop(ExactKinematics(robot)), short, tmp_path / "report")
    for b in summary["beads"]:
        assert b["position_error_mm"] <= 0.3 and b["angle_error_deg"] <= 0.5, summary["beads"]
