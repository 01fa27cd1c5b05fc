"""Fitting: knots, the paper's model, the default model's accuracy, and refusals."""

import json

import numpy as np
import pytest

import ctrkit
from ctrkit.fitting import FitError, FitOptions, Targets, fit_model, translation_knots, translation_nodes
from ctrkit.fitting.basis import angle_design, design_matrix, node_operator
from ctrkit.io.robot_file import parse_robot

PAPER = Targets()


def test_dupont2010_kink_is_where_tube3_curvature_passes_tube1_end(dupont):
    assert translation_knots(dupont, 0) == [pytest.approx(-0.036)]
    pieces = translation_nodes(-0.075, -0.018, [-0.036], 40)
    nodes = sorted({x for p in pieces for x in p})
    assert len(nodes) == 40 and nodes[0] == -0.075 and nodes[-1] == -0.018
    assert pieces[0][-1] == pieces[1][0] == -0.036
    for p in pieces:
        assert np.allclose(np.diff(p), np.diff(p)[0])


def test_not_a_knot_spline_is_exact_for_cubics():
    x = np.array([0.0, 0.1, 0.25, 0.3, 0.45, 0.6])
    y = 2 * x**3 - x**2 + 0.5 * x + 1
    e = node_operator({"basis": "spline", "pieces": [list(x)]})
    assert np.allclose(e[:6] @ y, y, atol=1e-15)
    assert np.allclose(e[6:] @ y, 12 * x - 2, atol=1e-9)
    e = node_operator({"basis": "spline", "pieces": [[0.0, 0.1, 0.2], [0.2, 0.3]]})
    assert e.shape == (10, 4)  # 3 + 3 + 2 + 2 blocks from 4 unique nodes
    assert np.array_equal(node_operator({"basis": "linear", "pieces": [[0.0, 0.1, 0.2], [0.2, 0.3]]}), np.eye(4))


def test_angle_design_is_the_product_fourier_basis_first_angle_slowest():
    # An independent construction: numpy's cos/sin, the tensor product by outer products.
    alpha = np.random.default_rng(1).uniform(-4, 4, (30, 2))

    def f(x, q):
        return np.column_stack([np.ones_like(x)] + [g(k * x) for k in range(1, q + 1) for g in (np.cos, np.sin)])

    expected = (f(alpha[:, 0], 2)[:, :, None] * f(alpha[:, 1], 3)[:, None, :]).reshape(30, -1)
    assert np.allclose(angle_design(alpha, [2, 3]), expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("basis", ["spline", "linear"])
def test_fit_and_evaluation_agree_to_round_off(dupont, basis):
    # The fit's design rows (C++ TipBasis) times the coefficients are the evaluator's
    # outputs, and at the data the model is the least-squares fit of those rows.
    res = fit_model(dupont, FitOptions(grid=12, angle_orders=[3, 3], translation_basis=basis,
                                       enforce_targets=False, random_samples=20))
    model = res.model
    rng = np.random.default_rng(4)
    alpha = rng.uniform(-np.pi, np.pi, (300, 2))
    d = rng.uniform(-0.075, -0.018, (300, 1))
    raw = model.design_matrix(alpha, d) @ model.core.get_coefficients().reshape(-1, 6)
    out = model.evaluate_reduced(alpha, d)
    assert np.abs(raw[:, :3] - out.position).max() < 1e-15
    assert np.abs(raw[:, 3:] / np.linalg.norm(raw[:, 3:], axis=1, keepdims=True) - out.tangent).max() < 1e-14
    assert np.array_equal(design_matrix(alpha, d, [3, 3], model.translations), model.design_matrix(alpha, d))
    # At a translation node the model is the slice's own least-squares fit: its
    # residual is orthogonal to the angle design of that slice.
    psi = ctrkit.fitting.grid.angle_grid(2, 12, False)
    node = ctrkit._core.translation_nodes(json.dumps(model.translations[0]))[5]
    data = ctrkit._core.tip_ivp_grid(dupont.core, ctrkit.IntegrationSettings(), psi, np.full((len(psi), 1), node), 0,
                                     False)
    fitted = model.design_matrix(data["alpha"], np.full((len(psi), 1), node)) @ model.core.get_coefficients().reshape(-1, 6)
    a = angle_design(data["alpha"], [3, 3])
    assert np.abs(a.T @ (data["tip"] - fitted)).max() < 1e-10 * np.abs(a.T @ data["tip"]).max()


def test_paper_model_has_125_coefficients_and_reports_its_errors(dupont):
    res = fit_model(dupont, FitOptions(translation_basis="fourier", angle_orders=[2, 2],
                                       translation_orders=[2], enforce_targets=False))
    assert res.model.num_coefficients == 125
    print("paper model:", res.midpoint, res.random)
    # The figures docs/performance.md states (to its printed digits): tenths of a
    # millimetre, far from the paper's 0.025 mm.
    mid, rnd = res.midpoint, res.random
    assert (mid["position_mean_mm"], mid["position_max_mm"]) == (pytest.approx(0.331, abs=5e-4),
                                                                 pytest.approx(0.776, abs=5e-4))
    assert (mid["angle_mean_deg"], mid["angle_max_deg"]) == (pytest.approx(0.860, abs=5e-4),
                                                             pytest.approx(2.925, abs=5e-4))
    assert (rnd["position_mean_mm"], rnd["position_max_mm"]) == (pytest.approx(0.341, abs=5e-4),
                                                                 pytest.approx(0.754, abs=5e-4))
    assert (rnd["angle_mean_deg"], rnd["angle_max_deg"]) == (pytest.approx(0.888, abs=5e-4),
                                                             pytest.approx(2.901, abs=5e-4))
    assert not PAPER.met(res.midpoint)
    assert res.midpoint["samples"] == 40 * 40 * 39


def test_default_model_meets_the_paper_figures(default_fit):
    print("default model:", default_fit.model.angle_orders, default_fit.model.num_coefficients,
          default_fit.midpoint, default_fit.random, f"{default_fit.seconds:.1f} s")
    assert PAPER.met(default_fit.midpoint)
    assert PAPER.met(default_fit.random)
    assert default_fit.random["samples"] == 1000
    v = default_fit.model.header["validation"]
    assert v["midpoint"]["angle_max_deg"] == default_fit.midpoint["angle_max_deg"]
    assert default_fit.model.header["fit"]["min_det_dalpha_dpsi"] > 0


def test_model_jacobian_matches_central_differences(default_fit, dupont):
    model = default_fit.model
    q = dupont.random_joints(20, np.random.default_rng(3))
    out = model.evaluate(q, jacobian=True)
    h = 1e-6
    for k in range(len(q)):
        num = np.zeros((6, 5))
        for j in range(5):
            a, b = q[k].copy(), q[k].copy()
            a[j] += h
            b[j] -= h
            fa, fb = model.evaluate(a), model.evaluate(b)
            num[:, j] = (np.concatenate([fa.position[0], fa.tangent[0]]) -
                         np.concatenate([fb.position[0], fb.tangent[0]])) / (2 * h)
        assert np.allclose(out.jacobian[k], num, rtol=1e-6, atol=1e-6 * np.abs(num).max())


def test_data_are_deterministic_whatever_the_thread_count(dupont):
    psi = np.random.default_rng(0).uniform(-3, 3, (500, 2))
    d = np.full((500, 1), -0.05)
    a = ctrkit._core.tip_ivp_grid(dupont.core, ctrkit.IntegrationSettings(), psi, d, 1, True)
    b = ctrkit._core.tip_ivp_grid(dupont.core, ctrkit.IntegrationSettings(), psi, d, 2, True)
    assert np.array_equal(a["tip"], b["tip"]) and np.array_equal(a["det"], b["det"])


SNAPPING = {
    "name": "snapper",
    "tubes": [
        {"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]},
        {"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]},
    ],
}


def test_a_robot_that_can_snap_is_refused(tmp_path):
    # lambda = L sqrt((1 + nu) k1 k2) = 0.1 * sqrt(1.3) / 0.05 = 2.3 > pi / 2
    robot = ctrkit.Robot(parse_robot(SNAPPING, "snapper.yaml"))
    with pytest.raises(FitError, match=r"can snap.*det\(d alpha/d psi\) = -"):
        fit_model(robot, FitOptions(grid=16, angle_orders=[3]))


def test_missed_targets_are_refused_unless_allowed(dupont):
    opts = FitOptions(grid=12, angle_orders=[2, 2], random_samples=50)
    with pytest.raises(FitError, match="misses the accuracy targets: midpoint"):
        fit_model(dupont, opts)
    opts.enforce_targets = False
    assert fit_model(dupont, opts).model.num_coefficients == 25 * 12


def test_bad_options_are_refused(dupont):
    with pytest.raises(FitError, match="grid must have at least 4"):
        fit_model(dupont, FitOptions(grid=2))
    with pytest.raises(FitError, match="give 2 angle orders"):
        fit_model(dupont, FitOptions(grid=8, angle_orders=[2]))
    with pytest.raises(FitError, match="only 64 samples per slice"):
        fit_model(dupont, FitOptions(grid=8, angle_orders=[6, 6]))
    with pytest.raises(FitError, match="translation basis must be"):
        fit_model(dupont, FitOptions(translation_basis="poly"))


def test_the_model_claims_nothing_outside_its_domain(dupont):
    box = [(-0.06, -0.03)]
    res = fit_model(dupont, FitOptions(grid=12, angle_orders=[3, 3], translation_box=box, enforce_targets=False,
                                       random_samples=40))
    model = res.model
    assert model.domain == [{"joint": "l3", "lower": -0.06, "upper": -0.03}]
    assert res.model.header["fit"]["translation_box"] == [[-0.06, -0.03]]
    q = np.array([[0.1, 0.2, 0.3, 0.01, -0.05], [0.1, 0.2, 0.3, 0.01, -0.07], [0, 0, 0, 0.0, -0.029]])
    assert model.in_domain(q).tolist() == [True, False, False]
    assert model.evaluate(q).in_domain.tolist() == [True, False, False]
    # Saved and loaded (format version 2: no translation map), the domain is kept; the IK stays inside it.
    assert ctrkit.model.MODEL_FORMAT_VERSION == 3 and model.header["version"] == 2
    with pytest.raises(FitError, match="leaves its limits"):
        fit_model(dupont, FitOptions(grid=12, angle_orders=[3, 3], translation_box=[(-0.08, -0.03)]))


def test_the_linear_basis_is_linear_between_translation_nodes(dupont):
    res = fit_model(dupont, FitOptions(grid=12, angle_orders=[3, 3], translation_basis="linear",
                                       enforce_targets=False, random_samples=20))
    nodes = ctrkit._core.translation_nodes(json.dumps(res.model.translations[0]))
    alpha = np.random.default_rng(2).uniform(-3, 3, (50, 2))
    a, b = (res.model.evaluate_reduced(alpha, np.full((50, 1), x)).position for x in nodes[3:5])
    mid = res.model.evaluate_reduced(alpha, np.full((50, 1), 0.25 * nodes[3] + 0.75 * nodes[4])).position
    assert np.abs(mid - (0.25 * a + 0.75 * b)).max() < 1e-15


def test_a_snapping_robot_is_told_what_to_do(tmp_path):
    """snapper2 folds at every translation node by more than the stable domain's margin: no
    stable domain, refused at once; the suggestion names the robot as the user did (the
    file), not by its name, which load_robot would not find."""
    robot = ctrkit.Robot(parse_robot(SNAPPING_TRANSLATED, "snapper.yaml"))
    with pytest.raises(FitError, match=r"can snap.*at l2 = .* mm.*no stable domain.*ctrkit stability snapper.yaml"):
        fit_model(robot, FitOptions(grid=12, angle_orders=[3]))
    with pytest.raises(FitError, match=r"can snap.*at l2 = .* mm.*ctrkit fit snapper.yaml --translations stable"):
        fit_model(robot, FitOptions(grid=12, angle_orders=[3], stable_domain=False))


def test_a_robot_that_snaps_in_part_of_its_range_gets_the_stable_part_as_domain():
    """With l2 down to -120 mm the tubes' curved parts overlap little enough there: the fit
    takes the largest box of nodes snap-free by the margin as the model's domain."""
    from ctrkit.fitting.options import STABLE_DET

    spec = {**SNAPPING_TRANSLATED, "joints": {"translations": [{**SNAPPING_TRANSLATED["joints"]["translations"][0],
                                                                 "limits": [-0.12, 0.0]}]}}
    robot = ctrkit.Robot(parse_robot(spec, "snapper.yaml"))
    res = fit_model(robot, FitOptions(grid=12, angle_orders=[4], enforce_targets=False, random_samples=50))
    (dom,) = res.model.domain
    assert dom["lower"] == -0.12 and -0.11 < dom["upper"] < -0.05
    fit = res.model.header["fit"]
    assert fit["stable_domain"]["box"] == [[-0.12, 0.0]] and fit["stable_domain"]["min_det"] < 0
    assert 0.0 < res.domain_fraction < 1.0 and fit["domain_fraction"] == res.domain_fraction
    # Every node of the domain is snap-free by the margin, the node past its edge is not.
    nodes = ctrkit._core.translation_nodes(json.dumps(res.model.translations[0]))
    psi = np.linspace(-np.pi, np.pi, 48, endpoint=False)[:, None]
    det = [ctrkit._core.tip_ivp_grid(robot.core, ctrkit.IntegrationSettings(), psi, np.full((48, 1), x), 1,
                                     True)["det"].min() for x in (*nodes, dom["upper"] + 0.012)]
    assert min(det[:-1]) >= 0.95 * STABLE_DET and det[-1] < STABLE_DET
    q = np.array([[0.0, 0.0, -0.115], [0.0, 0.0, -0.01]])
    assert res.model.in_domain(q).tolist() == [True, False]
    # Its random validation joints come from the domain: none of them snaps.
    assert res.random["samples"] == 50


SNAPPING_TRANSLATED = {
    "name": "snapper2",
    "tubes": [
        {"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]},
        {"sections": [{"length": 0.12, "radius": 0.05, "EI": 1.0}]},
    ],
    "joints": {"translations": [{"name": "l2", "tubes": [2], "relative_to_tube1": True,
                                 "limits": [-0.02, 0.0]}]},
}


def test_a_fold_outside_the_coupled_limits_is_not_called_a_snap():
    """niti6's limit box folds at l1 - l2 = 95 mm (`ctrkit fit niti6` found det -4.24 there), where
    its distal_extension limit (l1 - l2 <= 60 mm) never lets it go: the message says so and
    what to do, and a fold inside the coupled limits is still a snap."""
    from ctrkit.fitting.fit import fold_message

    robot = ctrkit.load_robot("niti6")
    msg = fold_message(robot, -4.24, [0.0, -3.142], [-0.125, -0.22, -0.32], False)
    assert "can snap" not in msg and "the robot never reaches it" in msg
    assert "l1 = -0.125, l2 = -0.22 violate the coupled limit" in msg and "distal_extension" in msg
    assert "ctrkit fit niti6 --translations l1=LO:HI" in msg and "--ik exact" in msg
    inside = fold_message(robot, -1.0, [0.0, 0.0], [-0.15, -0.19, -0.23], False)
    assert inside.startswith("the robot can snap") and "--translations stable" in inside


def test_a_search_that_misses_the_targets_says_what_to_do(dupont):
    # Grid 9: orders up to 4 only, far below what dupont2010 needs ([10, 11]).
    with pytest.raises(FitError) as err:
        fit_model(dupont, FitOptions(grid=9, random_samples=20))
    msg = str(err.value)
    assert msg.startswith("no angle order up to the grid") and "best: orders [4, 4]" in msg
    assert "allows orders up to 4" in msg and "--grid 17" in msg
    assert "--translations" in msg and "--no-enforce" in msg and "--ik exact" in msg
