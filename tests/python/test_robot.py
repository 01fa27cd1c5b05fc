"""The Python API: shapes, dtypes, batch = single, warm starts, input errors."""

import math
from pathlib import Path

import numpy as np
import pytest

import ctrkit

CHECK = [0.0, 0.0, 0.0, 0.0, -0.018]


def test_fk_check_configuration_is_planar_and_bends_126_degrees(dupont):
    res = dupont.fk(CHECK)
    assert res.converged and res.iterations == 0
    assert res.position.shape == (3,) and res.rotation.shape == (3, 3)
    assert abs(res.position[1]) < 1e-15
    bend = math.degrees(math.acos(res.tangent[2]))
    assert 125.5 < bend < 126.5
    assert np.allclose(res.rotation.T @ res.rotation, np.eye(3), atol=1e-14)
    j = res.to_json()
    assert set(j) == {"position", "tangent", "rotation", "converged", "iterations", "stable", "stability",
                      "status", "stable_branches"}


def test_batch_equals_single_calls(niti4):
    q = niti4.random_joints(12, np.random.default_rng(0))
    batch = niti4.fk_batch(q)
    assert batch.position.shape == (12, 3) and batch.rotation.shape == (12, 3, 3)
    assert batch.converged.dtype == bool and batch.iterations.dtype.kind == "i"
    for k in range(12):
        single = niti4.fk(q[k])
        assert np.allclose(single.position, batch.position[k], atol=1e-14)
        assert np.allclose(single.rotation, batch.rotation[k], atol=1e-13)


def test_warm_start_follows_a_trajectory_with_fewer_iterations(dupont):
    t = np.linspace(0, 1, 200)
    q = np.column_stack([0.3 * t, 2.0 * t, -3.0 * t, 0.02 * t, -0.075 + 0.05 * t])
    cold = dupont.fk_batch(q)
    warm = dupont.fk_batch(q, warm_start=True)
    assert np.allclose(cold.position, warm.position, atol=1e-12)
    assert warm.iterations[1:].mean() < cold.iterations[1:].mean()
    again = dupont.fk(q[50], twist_guess=warm.twist[49])
    assert again.iterations <= 2


def test_settings_change_accuracy_and_jacobian_method(dupont):
    q = [0.2, 1.0, -2.0, 0.01, -0.06]
    coarse = ctrkit.FKSettings()
    coarse.integration.max_step = 0.2
    coarse.integration.max_turn = 1.0
    fd = ctrkit.FKSettings()
    fd.jacobian = ctrkit.JacobianMethod.finite_difference
    a, b, c = dupont.fk(q), dupont.fk(q, settings=coarse), dupont.fk(q, settings=fd)
    assert 1e-9 < np.linalg.norm(a.position - b.position) < 1e-4
    assert np.linalg.norm(a.position - c.position) < 1e-11


def test_tip_ivp_batch_shapes_and_aligned_case(dupont):
    tip = dupont.tip_ivp(np.zeros((3, 2)), [[-0.018], [-0.05], [-0.075]])
    assert tip.alpha.shape == (3, 2) and tip.position.shape == (3, 3)
    assert np.allclose(tip.alpha, 0.0, atol=1e-15)
    fk = dupont.fk(CHECK)
    assert np.allclose(tip.position[0], fk.position, atol=1e-15)
    single = dupont.tip_ivp([0.5, 1.0], [-0.05])
    assert single.alpha.shape == (1, 2)


def test_shape_runs_from_base_to_tip(dupont):
    q = [0.5, 1.0, -1.0, 0.02, -0.05]
    shape = dupont.shape(q, num=50)
    assert shape.position.shape == (50, 3)
    assert np.allclose(shape.position[0], [0, 0, 0.02])
    assert np.linalg.norm(shape.position[-1] - shape.fk.position) < 1e-8
    assert shape.present[:, 2].all()  # tube 3 runs to the tip
    assert shape.present[-1].tolist() == [False, False, True]
    assert np.allclose(shape.offsets, [0, 0, -0.05])
    assert dupont.tip_arc_length(q) == pytest.approx(0.193)


@pytest.mark.parametrize(
    "q, message",
    [
        ([0, 0, 0, 0], "expected 5 joint values"),
        ([0, 0, 0, 0, -0.1], "joint l3 = -0.1 is outside its limits [-0.075, -0.018]"),
        ([0, float("nan"), 0, 0, -0.02], "joint theta2 must be finite, got nan"),
        ([0, 0, float("inf"), 0, -0.02], "joint theta3 must be finite, got inf"),
        ([0, 0, 0, 1e300, -0.02], "joint l1 = 1e+300 m is beyond any robot"),
        ([0, 0, 0, 0.01, 0.5], "joint l3 = 0.5 is outside its limits"),
        (["a", 0, 0, 0, 0], "joints must be 5 numbers"),
        ([[0, 0, 0, 0, -0.02]], "expected 5 joint values"),
    ],
)
def test_bad_joint_vectors_get_clear_errors(dupont, q, message):
    with pytest.raises(ValueError) as info:
        dupont.fk(q)
    assert message in str(info.value)


def test_bad_batches_get_clear_errors(dupont):
    with pytest.raises(ValueError, match="shape"):
        dupont.fk_batch(np.zeros((3, 4)))
    q = np.tile(CHECK, (4, 1))
    q[2, 4] = np.nan
    with pytest.raises(ValueError, match="row 2: joint l3 must be finite"):
        dupont.fk_batch(q)
    with pytest.raises(ValueError, match="distal angle array"):
        dupont.tip_ivp(np.zeros((2, 3)), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="translations must be finite"):
        dupont.tip_ivp(np.zeros((1, 2)), [[np.inf]])
    with pytest.raises(ValueError, match="within 1000 m"):
        dupont.tip_ivp(np.zeros((1, 2)), [[1e300]])
    with pytest.raises(ValueError, match="outside"):
        dupont.shape(CHECK, [0.0, 1.0])
    with pytest.raises(ValueError, match="twist guess must have 3 values"):
        dupont.fk(CHECK, twist_guess=[0.0])


def test_limits_can_be_waived_for_model_studies(dupont):
    res = dupont.fk([0, 0, 0, 0, -0.2], check_limits=False)
    assert res.converged


# --- front plate and coupled limits (issue 12 item 4) -------------------------


def test_niti6_random_joints_and_home_respect_the_coupled_limits():
    robot = ctrkit.load_robot("niti6")
    a, b = robot.coupled_constraints
    assert a.shape == (4, 6) and b.shape == (4,)
    q = robot.random_joints(2000, np.random.default_rng(1))
    assert np.all(q @ a.T >= b - 1e-12)
    lim = robot.joint_limits
    assert np.all(q[:, 3:] >= lim[3:, 0]) and np.all(q[:, 3:] <= lim[3:, 1])
    # Uniform inside: the carriages' spacing l1 - l2 covers its whole window [20, 60] mm.
    gap = q[:, 3] - q[:, 4]
    assert gap.min() < 0.022 and gap.max() > 0.058
    home = robot.home()
    assert robot.core.check_joints(home, True) == ""
    assert np.all(home @ a.T >= b - 1e-12)


def test_within_coupled_limits_agrees_with_the_core_check():
    robot = ctrkit.load_robot("niti6")
    lim = robot.joint_limits
    rng = np.random.default_rng(3)
    q = np.zeros((500, 6))
    q[:, 3:] = lim[3:, 0] + (lim[3:, 1] - lim[3:, 0]) * rng.random((500, 3))  # the box, mostly outside
    inside = robot.within_coupled_limits(q)
    assert 0 < inside.sum() < len(q)
    assert list(inside) == [robot.core.check_joints(row, True) == "" for row in q]
    assert robot.within_coupled_limits(q[0]) == inside[0]  # one vector: one bool
    assert ctrkit.load_robot("dupont2010").within_coupled_limits(np.zeros((3, 5))).tolist() == [True] * 3
    with pytest.raises(ctrkit.InputError, match=r"niti6: joint vectors have 6 values .*got shape \(2, 5\)"):
        robot.within_coupled_limits(np.zeros((2, 5)))


def test_fk_names_the_joints_of_a_violated_coupled_limit():
    robot = ctrkit.load_robot("niti6")
    q = robot.home()
    q[4] = q[3] - 0.005  # tube 2's carriage 5 mm behind tube 1's
    with pytest.raises(ctrkit.InputError, match=r"joints l1 = .*, l2 = .* violate the coupled limit "
                                                 r"l1 - l2 >= 0.02 m \(carriage_spacing, tubes 1 and 2\)"):
        robot.fk(q)
    assert robot.fk(q, check_limits=False).converged


def test_plate_translations_are_measured_from_the_plate():
    robot = ctrkit.load_robot("niti6")
    q = robot.home()
    _, offsets, l1 = robot.core.place(q)
    assert l1 == 0.0 and np.allclose(offsets, q[3:])
    # The tip is at s = max(l_i + L_i) from the plate.
    lengths = [t.length for t in robot.core.description.tubes]
    assert robot.tip_arc_length(q) == pytest.approx(max(q[3 + i] + lengths[i] for i in range(3)))


@pytest.mark.parametrize("name", ["dupont2010", "niti6", "niti4"])
def test_no_tip_lies_beyond_max_reach_and_some_come_near_it(name):
    """Robot.max_reach bounds every tip (the IK refuses targets beyond it at once), and is not
    loose by an order of magnitude."""
    robot = ctrkit.load_robot(name)
    batch = robot.fk_batch(robot.random_joints(300, np.random.default_rng(5)))
    distance = np.linalg.norm(batch.position[batch.converged], axis=1)
    assert distance.max() <= robot.max_reach()
    assert distance.max() >= 0.3 * robot.max_reach()


def test_shipped_robots_have_no_implausible_values():
    import yaml

    root = Path(__file__).resolve().parents[2]
    for name in ctrkit.robot.builtin_robots():
        assert ctrkit.load_robot(name).implausible_values() == [], name
    robot_files = [p for p in sorted((root / "examples").rglob("*.yaml"))
                   if isinstance(doc := yaml.safe_load(p.read_text()), dict) and "tubes" in doc and "robot" not in doc]
    assert robot_files  # the lab's example robot at least
    for path in robot_files:
        assert ctrkit.load_robot(path).implausible_values() == [], path


@pytest.mark.parametrize("old, new, says", [
    ("outer_diameter: 1.40e-3", "outer_diameter: 40.0e-3", "millimetres given for metres"),
    ("E: 60.0e9", "E: 60.0", "GPa given for Pa"),
])
def test_a_unit_slip_in_a_robot_file_is_warned_once_in_one_line(tmp_path, old, new, says):
    import subprocess
    import sys
    import warnings
    from ctrkit.errors import RobotFileWarning

    text = (Path(ctrkit.__file__).parent / "robots" / "niti6.yaml").read_text()
    assert old in text
    path = tmp_path / "slip.yaml"
    path.write_text(text.replace(old, new, 1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ctrkit.load_robot(path)
    assert [w.category for w in caught] == [RobotFileWarning] and says in str(caught[0].message)
    res = subprocess.run([sys.executable, "-m", "ctrkit", "fk", str(path), "--joints", "0,0,0,-0.16,-0.2,-0.25"],
                         capture_output=True, text=True)
    assert res.returncode == 0
    assert [line for line in res.stderr.splitlines() if line.startswith("ctrkit: warning: ")] == \
        [line for line in res.stderr.splitlines()] and len(res.stderr.splitlines()) == 1 and says in res.stderr


def test_batches_over_threads_give_the_bits_of_one_thread():
    robot = ctrkit.load_robot("niti6")
    rng = np.random.default_rng(4)
    q = robot.random_joints(400, rng)
    one, two = robot.fk_batch(q, threads=1), robot.fk_batch(q, threads=2)
    np.testing.assert_array_equal(one.position, two.position)
    np.testing.assert_array_equal(one.twist, two.twist)
    np.testing.assert_array_equal(one.status, two.status)
    psi = rng.uniform(-np.pi, np.pi, (400, 2))
    tr = rng.uniform(-0.01, 0.0, (400, robot.core.num_free_translations))
    np.testing.assert_array_equal(robot.tip_ivp(psi, tr, threads=1).position,
                                  robot.tip_ivp(psi, tr, threads=3).position)
    loaded1 = robot.fk_batch(q[:200], force=[0.02, 0, 0], threads=1)
    loaded2 = robot.fk_batch(q[:200], force=[0.02, 0, 0], threads=2)
    np.testing.assert_array_equal(loaded1.position, loaded2.position)


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_a_bad_thread_count_is_refused(threads):
    robot = ctrkit.load_robot("niti6")
    with pytest.raises(ctrkit.InputError, match="threads must be an integer"):
        robot.fk_batch(robot.random_joints(3, np.random.default_rng(0)), threads=threads)
