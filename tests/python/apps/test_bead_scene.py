"""The bead scene generator for any robot (apps/bead_scene.py)."""

import numpy as np
import pytest

import ctrkit
from ctrkit.apps.bead_scene import default_scene, exact_pose_ok, make_scene, scene_cache_path
from ctrkit.fitting import FitOptions, fit_model
from ctrkit.ik import IKSolver
from ctrkit.io.scene_file import load_scene


@pytest.fixture(scope="module")
def small_model(tmp_path_factory):
    """A quick model of dupont2010 under another name (so no shipped scene applies)."""
    from importlib import resources

    text = (resources.files("ctrkit") / "robots" / "dupont2010.yaml").read_text()
    assert "name: dupont2010" in text
    path = tmp_path_factory.mktemp("robot") / "dupont_copy.yaml"
    path.write_text(text.replace("name: dupont2010", "name: dupont_copy", 1))
    robot = ctrkit.load_robot(path)
    return fit_model(robot, FitOptions(grid=16, angle_orders=[6, 6], enforce_targets=False, random_samples=20)).model


def test_a_scene_is_laid_out_where_the_exact_model_reaches_every_bead(small_model):
    robot = small_model.robot
    solver = IKSolver(small_model)
    scene = make_scene(robot, solver, np.random.default_rng(3), dice=2)
    assert scene.robot == "dupont_copy" and len(scene.dice) == 2 and len(scene.beads) == 6
    radius = scene.bead_diameter / 2
    for bead in scene.beads:
        p, t = bead.touch_pose(radius)
        res = solver.solve(p, t, None, exact=True)
        assert res.status == "converged"
        assert exact_pose_ok(robot, res.joints, small_model)
        fk = robot.fk(res.joints)  # an independent check of the touch on the exact model
        assert np.linalg.norm(fk.position - p) < 1e-6
        assert np.degrees(np.arccos(min(1.0, float(fk.tangent @ t)))) < 1e-3
    c = [d.center for d in scene.dice]
    assert np.linalg.norm(c[0] - c[1]) >= 0.012


def test_exact_pose_ok_refuses_poses_out_of_limits_or_domain(small_model):
    robot = small_model.robot
    q = robot.home()
    assert exact_pose_ok(robot, q, small_model)
    q_out = q.copy()
    q_out[4] = robot.joint_limits[4, 1] + 0.001
    assert not exact_pose_ok(robot, q_out)


def test_a_robot_with_fewer_than_five_joints_is_told_why_no_scene():
    robot = ctrkit.load_robot("twotube")
    with pytest.raises(ctrkit.errors.SceneError, match="twotube has 4 joints.*5 degrees of freedom.*--scene"):
        make_scene(robot, None, np.random.default_rng(0))


def test_the_shipped_scene_for_builtins_and_a_cached_one_for_other_robots(small_model, tmp_path, monkeypatch):
    monkeypatch.setenv("CTRKIT_CACHE", str(tmp_path))
    dupont = ctrkit.load_robot("dupont2010")
    scene, path = default_scene(dupont, None)
    assert path.name == "beads_dupont2010.yaml" and len(scene.beads) == 9
    made = []
    scene, path = default_scene(small_model.robot, small_model, on_make=made.append)
    assert made == [path] and path == scene_cache_path(small_model.robot) and path.is_file()
    assert oct(path.stat().st_mode & 0o777) in ("0o644", "0o664", "0o666")
    assert len(scene.dice) == 3 and load_scene(path).dice[0].faces == scene.dice[0].faces
    again, _ = default_scene(small_model.robot, small_model, on_make=made.append)
    assert len(made) == 1 and np.array_equal(again.dice[0].center, scene.dice[0].center)


def _exact_solver(robot):
    from ctrkit.ik import ExactKinematics, ik_solver_for

    return ik_solver_for(ExactKinematics(robot))


def test_a_scene_for_a_robot_with_coupled_limits_samples_its_feasible_set():
    """niti6: carriage order, spacing and distal extension leave ~10 % of the translation
    box; the dice are laid out from the feasible set, every bead touched on the exact model
    by joints inside the coupled limits."""
    robot = ctrkit.load_robot("niti6")
    solver = _exact_solver(robot)
    scene = make_scene(robot, solver, np.random.default_rng(1), dice=2, samples=5000, plan=False)
    assert len(scene.dice) == 2 and all(len(d.faces) >= 1 for d in scene.dice)
    radius = scene.bead_diameter / 2
    for bead in scene.beads:
        p, t = bead.touch_pose(radius)
        res = solver.solve(p, t, None)
        assert res.status == "converged"
        assert robot.core.check_joints(res.joints, True) == ""  # limits and coupled limits
        fk = robot.fk(res.joints)
        assert fk.stable and np.linalg.norm(fk.position - p) < 1e-6
    a, b = robot.coupled_constraints
    q = robot.home()
    q[3], q[4] = -0.15, -0.14  # l1 - l2 = 10 mm < the 20 mm carriage spacing
    assert np.any(a @ q < b) and not exact_pose_ok(robot, q)


def test_dice_get_fewer_beads_where_the_tangents_cannot_span_three_faces():
    """niti4's tip tangents stay within 38 deg of its axis: the three faces around a vertex
    (normals 63 deg apart) are out of reach at one point, so each die gets what it can."""
    robot = ctrkit.load_robot("niti4")
    tangents = robot.fk_batch(robot.random_joints(2000, np.random.default_rng(0))).tangent
    assert np.degrees(np.arccos(tangents[:, 2].min())) < 40
    scene = make_scene(robot, _exact_solver(robot), np.random.default_rng(2), samples=3000, tries=40, plan=False)
    assert len(scene.dice) == 3 and all(1 <= len(d.faces) < 3 for d in scene.dice)


def test_a_scene_that_cannot_be_placed_names_the_robot_and_why():
    robot = ctrkit.load_robot("niti6")
    with pytest.raises(ctrkit.errors.SceneError,
                       match=r"niti6: could not place 3 dice .*placed 1.* closer than 1000 mm .*--scene"):
        make_scene(robot, _exact_solver(robot), np.random.default_rng(1), spacing=1.0, samples=3000, tries=60)


@pytest.mark.parametrize("name", ["niti6", "niti4"])
def test_the_shipped_scenes_of_the_built_in_robots_are_reached_on_the_exact_model(name):
    robot = ctrkit.load_robot(name)
    scene, path = default_scene(robot, None)
    assert path.name == f"beads_{name}.yaml" and scene.robot == name and len(scene.dice) == 3
    solver = _exact_solver(robot)
    for bead in scene.beads:
        p, t = bead.touch_pose(scene.bead_diameter / 2)
        res = solver.solve(p, t, None)
        assert res.status == "converged" and exact_pose_ok(robot, res.joints)


def test_the_layout_reports_its_progress_step_by_step(tmp_path):
    """The layout took from seconds to minutes without a word: it reports each step (the
    exact FK of the samples, slice by slice; the dice placed; the beads planned)."""
    from importlib import resources

    text = (resources.files("ctrkit") / "robots" / "dupont2010.yaml").read_text()
    (tmp_path / "copy.yaml").write_text(text.replace("name: dupont2010", "name: dupont_copy", 1))
    robot = ctrkit.load_robot(tmp_path / "copy.yaml")
    calls = []
    scene = make_scene(robot, _exact_solver(robot), np.random.default_rng(3), dice=1, samples=2500,
                       progress=lambda phase, fraction: calls.append((phase, fraction)))
    phases = [phase for phase, _ in calls]
    assert sorted(set(phases), key=phases.index) == ["sampling poses", "placing dice", "planning the visits"]
    assert phases == sorted(phases, key=["sampling poses", "placing dice", "planning the visits"].index)
    assert [f for p, f in calls if p == "sampling poses"] == [0.0, 0.0, 0.4, 0.8, 1.0]  # slices of 1000
    assert [f for p, f in calls if p == "placing dice"][-1] == 1.0
    beads = len(scene.beads)
    assert [f for p, f in calls if p == "planning the visits"] == [k / beads for k in range(beads)] + [1.0]
