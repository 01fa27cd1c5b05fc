"""Fitting in coordinates aligned with coupled carriages (fitting/coordinates.py):
u = (l1, l1 - l2, l2 - l3), knots on the crossing planes computed from the sections,
a rigid l1, the model file's translation map, the domain, and the stability check."""

import copy

import numpy as np
import pytest
import yaml

import ctrkit
from ctrkit.fitting import FitError, FitOptions, fit_model
from ctrkit.fitting.coordinates import choose_coordinates
from ctrkit.io.robot_file import parse_robot
from ctrkit.model import load_model


@pytest.fixture(scope="module")
def niti6():
    return ctrkit.load_robot("niti6")


def _niti6_dict():
    from ctrkit.robot import _builtin_dir

    with open(_builtin_dir() / "niti6.yaml") as f:
        return yaml.safe_load(f)


@pytest.fixture(scope="module")
def small_fit(niti6):
    """A quick fit of niti6 in its aligned coordinates (low orders, coarse nodes)."""
    return fit_model(niti6, FitOptions(grid=12, angle_orders=[3, 3], translation_step=0.01, enforce_targets=False,
                                       random_samples=50, threads=1))


def test_niti6_coordinates_follow_its_coupled_limits_and_sections(niti6):
    c = choose_coordinates(niti6)
    assert c.names == ["l1", "l1 - l2", "l2 - l3"]
    np.testing.assert_allclose(c.matrix, [[1, 0, 0], [1, -1, 0], [0, 1, -1]])
    np.testing.assert_allclose(c.box, [(-0.2, -0.12), (0.02, 0.06), (0.02, 0.06)])
    # Tube 2's curved start (0.3 m from its proximal end) meets tube 1's distal end (0.25 m)
    # at l1 - l2 = 50 mm; tube 3's (0.4 m) meets tube 2's distal end (0.345 m) at l2 - l3 = 55 mm.
    assert c.knots == [[], [pytest.approx(0.05)], [pytest.approx(0.055)]]
    assert c.diagonal == []
    # No section boundary passes the plate while l1 moves everything: l1 is a rigid shift.
    assert c.rigid == [True, False, False]
    d = np.array([[-0.15, -0.19, -0.235]])
    np.testing.assert_allclose(c.to_inputs(d), [[-0.15, 0.04, 0.045]])
    np.testing.assert_allclose(c.to_offsets(c.to_inputs(d)), d)


def test_knots_and_rigidity_are_computed_from_the_robot_file():
    spec = _niti6_dict()
    spec["tubes"][0]["sections"][1]["length"] = 0.045  # tube 1 ends 5 mm earlier
    spec["joints"]["translations"][0]["limits"] = [-0.21, -0.12]  # its curved start may go behind the plate
    c = choose_coordinates(ctrkit.Robot(parse_robot(spec, "variant.yaml")))
    # distal_extension: (l2 + 0.345) - (l1 + 0.245) >= 35 mm, so l1 - l2 <= 65 mm now.
    np.testing.assert_allclose(c.box[1], (0.02, 0.065))
    assert c.knots[1] == [pytest.approx(0.055)]
    # Tube 1's curved start (0.2 m) passes the plate at l1 = -200 mm: a knot, and l1 is no rigid shift.
    assert c.knots[0] == [pytest.approx(-0.2)]
    assert c.rigid == [False, False, False]


def test_robots_without_coupled_carriages_keep_their_coordinates(dupont, niti4, twotube):
    for robot in (dupont, niti4, twotube):
        assert choose_coordinates(robot) is None


def test_a_mapped_fit_is_the_model_of_the_exact_tip(niti6, small_fit, tmp_path):
    model = small_fit.model
    assert model.translation_map["inputs"] == ["l1", "l1 - l2", "l2 - l3"]
    assert model.domain == [{"joint": "l1", "lower": -0.2, "upper": -0.12},
                            {"joint": "l1 - l2", "lower": 0.02, "upper": pytest.approx(0.06)},
                            {"joint": "l2 - l3", "lower": 0.02, "upper": 0.06}]
    assert model.translations[0]["basis"] == "fourier" and model.translations[0]["order"] == 0
    assert [t["pieces"][0][-1] for t in model.translations[1:]] == [pytest.approx(0.05), pytest.approx(0.055)]
    # Low orders on a coarse grid: within a few mm of the exact FK (a wrong map would be cm off).
    assert small_fit.random["position_mean_mm"] < 1.0 and small_fit.random["samples"] == 50
    # Saved as format version 3 and loaded: the same tips.
    path = model.save(tmp_path / "niti6.ctrkmodel")
    loaded = load_model(path, niti6)
    assert loaded.header["version"] == 3
    q = niti6.random_joints(30, np.random.default_rng(4))
    a, b = model.evaluate(q, jacobian=True), loaded.evaluate(q, jacobian=True)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.jacobian, b.jacobian)
    # The Jacobian through the map against central differences.
    h = 1e-7
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        num = (loaded.evaluate(q + dq).position - loaded.evaluate(q - dq).position) / (2 * h)
        np.testing.assert_allclose(a.jacobian[:, :3, k], num, atol=1e-6 * max(1.0, np.abs(num).max()))


def test_l1_moves_the_tip_rigidly_in_the_model_and_in_the_exact_fk(niti6, small_fit):
    q = np.array([[0.3, -1.0, 2.0, -0.19, -0.23, -0.275], [0.3, -1.0, 2.0, -0.13, -0.17, -0.215]])
    exact = niti6.fk_batch(q)
    model = small_fit.model.evaluate(q)
    np.testing.assert_allclose(exact.position[1] - exact.position[0], [0, 0, 0.06], atol=1e-9)
    np.testing.assert_allclose(model.position[1] - model.position[0], [0, 0, 0.06], atol=1e-12)
    np.testing.assert_allclose(model.tangent[1], model.tangent[0], atol=1e-12)


def test_the_domain_is_the_coupled_limits_and_the_joint_limits(niti6, small_fit):
    model = small_fit.model
    q = niti6.random_joints(500, np.random.default_rng(8))
    assert model.in_domain(q).all()  # every feasible joint vector
    inside = np.array([0.0, 0.0, 0.0, -0.15, -0.19, -0.23])
    too_close = inside.copy()
    too_close[4] = -0.165  # l1 - l2 = 15 mm < the 20 mm carriage spacing
    too_far = inside.copy()
    too_far[4] = -0.215  # l1 - l2 = 65 mm: tube 2 less than 35 mm beyond tube 1
    l3_out = np.array([0.0, 0.0, 0.0, -0.121, -0.141, -0.161])  # in the box in u, l3 above its -180 mm limit
    assert model.in_domain(np.array([inside, too_close, too_far, l3_out])).tolist() == [True, False, False, False]
    # The model's IK keeps its answers inside (the box in u is a set of rows of its QP, not
    # joint bounds): targets of feasible joints, from seeds near them, are reached there, and
    # from cold starts too where it converges.
    from ctrkit.ik import IKSolver

    ik = IKSolver(model)
    for k in range(10):
        target = model.evaluate(q[k])
        seed = q[k] + np.array([0.2, -0.2, 0.2, 0.003, -0.003, 0.003])
        sol = ik.solve(target.position[0], target.tangent[0], seed)
        assert sol.status == "converged" and sol.position_error < 1e-6, (k, sol)
        assert model.in_domain(sol.joints).all(), (k, sol)
        cold = ik.solve(target.position[0], target.tangent[0])
        assert model.in_domain(cold.joints).all(), (k, cold)


SNAPPING_PLATE = {
    "name": "snapplate", "description": "two tubes on carriages behind a plate; 95 mm curved overlap snaps",
    "poisson_ratio": 0.3, "front_plate": True,
    "tubes": [
        {"name": "outer", "outer_diameter": 1.4e-3, "inner_diameter": 1.2e-3, "E": 60.0e9,
         "sections": [{"length": 0.1}, {"length": 0.1, "radius": 0.05}]},
        {"name": "inner", "outer_diameter": 1.1e-3, "inner_diameter": 0.97e-3, "E": 60.0e9,
         "sections": [{"length": 0.2}, {"length": 0.1, "radius": 0.05}]},
    ],
    "joints": {"translations": [{"name": "l1", "tubes": [1], "limits": [-0.1, -0.05]},
                                {"name": "l2", "tubes": [2], "limits": [-0.25, -0.05]}],
               "coupled": {"carriage_spacing": 0.01, "distal_extension": 0.005}},
}


def test_the_stability_check_still_refuses_a_box_that_snaps():
    robot = ctrkit.Robot(parse_robot(copy.deepcopy(SNAPPING_PLATE), "snapplate.yaml"))
    c = choose_coordinates(robot)
    assert c.names == ["l1", "l1 - l2"] and c.box[1] == pytest.approx((0.01, 0.095))
    with pytest.raises(FitError, match="the robot can snap"):
        fit_model(robot, FitOptions(grid=12, angle_orders=[3], translation_step=0.01, enforce_targets=False,
                                    random_samples=20, threads=1))


NO_PLATE = {
    "name": "relcarriages", "description": "tube 1 on the base translation, tubes 2 and 3 on carriages relative to it",
    "poisson_ratio": 0.3,
    "tubes": [
        {"name": "a", "outer_diameter": 1.4e-3, "inner_diameter": 1.2e-3, "E": 60.0e9,
         "sections": [{"length": 0.10}, {"length": 0.05, "radius": 0.14}]},
        {"name": "b", "outer_diameter": 1.1e-3, "inner_diameter": 0.97e-3, "E": 60.0e9,
         "sections": [{"length": 0.14}, {"length": 0.05, "radius": 0.09}]},
        {"name": "c", "outer_diameter": 0.92e-3, "inner_diameter": 0.80e-3, "E": 60.0e9,
         "sections": [{"length": 0.20}, {"length": 0.04, "radius": 0.05}]},
    ],
    "joints": {"translations": [{"name": "l1", "tubes": [1], "limits": [0.0, 0.05]},
                                {"name": "l2", "tubes": [2], "relative_to_tube1": True, "limits": [-0.08, 0.0]},
                                {"name": "l3", "tubes": [3], "relative_to_tube1": True, "limits": [-0.16, 0.0]}],
               "coupled": {"carriage_spacing": 0.01, "distal_extension": 0.01}},
}


def test_coordinates_without_a_plate_follow_the_relative_carriages():
    robot = ctrkit.Robot(parse_robot(copy.deepcopy(NO_PLATE), "relcarriages.yaml"))
    c = choose_coordinates(robot)
    # l1 moves everything rigidly (eq. 6) and is no model input; l2 is bounded alone (tube 1 is
    # the base): -l2 >= 10 mm and (l2 + 0.19) - 0.15 >= 10 mm; l2 - l3 by the two limits of tubes 2, 3.
    assert c.names == ["l2", "l2 - l3"]
    np.testing.assert_allclose(c.box, [(-0.03, -0.01), (0.01, 0.04)])
    # Tube 2's curved start (0.14 m) passes tube 1's distal end (0.15 m) at l2 = 10 mm: outside;
    # tube 3's curved start (0.2 m) passes tube 2's end (0.19 m) at l2 - l3 = 10 mm: a face, not inside;
    # tube 3's curved start passes tube 1's end (0.15 m) where l3 = -50 mm, diagonal in u (l2 - (l2 - l3)).
    assert c.knots == [[], []]
    assert any("tube 1 at 150 mm" in d and "tube 3 at 200 mm" in d for d in c.diagonal), c.diagonal
    assert c.rigid == [False, False]


def test_an_input_takes_the_linear_basis_where_linear_interpolation_meets_the_targets(niti6):
    from ctrkit.fitting.coordinates import linear_error
    from ctrkit.fitting.fit import Fitter
    from ctrkit.fitting.options import default_options

    c = choose_coordinates(niti6)
    # Along l1 - l2 the tip is nearly linear: nodes 2 mm apart interpolate it to ~0.015 mm,
    # 0.009 deg; along l2 - l3 (tube 3's 50 mm radius) ~0.1 mm, 0.26 deg.
    ep, ea = linear_error(niti6, c, 1, 0.002)
    assert 0.005 < ep < 0.025 and 0.002 < ea < 0.015
    ep, ea = linear_error(niti6, c, 2, 0.002)
    assert ep > 0.05 and ea > 0.1
    fitter = Fitter(niti6, default_options(niti6), None)
    assert [b["basis"] for b in fitter.bases] == ["fourier", "linear", "spline"]
    assert [len(v) for v in fitter.data.values] == [1, 21, 12]
    assert [p["linear"] for p in fitter.linear_probe] == [True, False]


def test_eval_and_plot_fit_take_a_mapped_model(niti6, small_fit, tmp_path):
    import json
    import subprocess
    import sys

    path = small_fit.model.save(tmp_path / "niti6.ctrkmodel")

    def run(*args):
        return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)

    q = [0.3, -1.0, 2.0, -0.15, -0.19, -0.23]
    out = run("eval", str(path), "--joints", ",".join(map(str, q)), "--json")
    assert out.returncode == 0, out.stderr
    np.testing.assert_allclose(json.loads(out.stdout)["position"], small_fit.model.evaluate(q).position[0], atol=1e-12)
    png = tmp_path / "fit.png"
    out = run("plot-fit", str(path), "-o", str(png), "--samples", "50")
    assert out.returncode == 0, out.stderr
    assert png.stat().st_size > 10000
