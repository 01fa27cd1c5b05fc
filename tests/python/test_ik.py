"""Inverse kinematics on the default model: tracking, continuity, exact
refinement, unreachable targets, bad input."""

import math

import numpy as np
import pytest

from ctrkit.ik import IKSettings, IKSolver


@pytest.fixture(scope="module")
def solver(default_fit):
    return IKSolver(default_fit.model)


def _model_tip(model, q):
    out = model.evaluate(q)
    return out.position[0], out.tangent[0]


def test_tracking_a_10mm_10hz_sinusoid_converges_every_cycle_in_3_iterations(solver, default_fit):
    model = default_fit.model
    q0 = np.array([0.3, 1.0, 2.0, 0.025, -0.05])
    p0, t0 = _model_tip(model, q0)
    t = np.arange(300) / 1000.0
    targets = np.column_stack([p0[None, :] + 0.010 * np.sin(2 * math.pi * 10 * t)[:, None] * [0, 0, 1],
                               np.tile(t0, (len(t), 1))])
    b = solver.solve_batch(targets, q0)
    assert (b.status == "converged").all()
    assert b.iterations.max() <= 3
    assert b.position_error.max() <= 1e-6 and b.angle_error.max() <= 1e-5


def test_solution_stays_continuous_while_the_tip_winds_around_the_axis(solver, default_fit):
    """The tip circles the base axis three times (theta_1 sweeps three turns while
    the tubes flex): the joints follow the path without 2 pi jumps or branch changes."""
    model = default_fit.model
    s = np.linspace(0, 1, 3000)
    theta1 = 3 * 2 * math.pi * s
    q_path = np.column_stack([theta1, theta1 + 0.3 + 0.2 * np.sin(4 * math.pi * s),
                              theta1 + 2.0 + 0.3 * np.sin(2 * math.pi * s),
                              0.02 + 0.01 * np.sin(2 * math.pi * s), -0.05 + 0.01 * np.cos(2 * math.pi * s)])
    out = model.evaluate(q_path)
    assert np.hypot(out.position[:, 0], out.position[:, 1]).min() > 0.01  # away from the axis
    targets = np.column_stack([out.position, out.tangent])
    b = solver.solve_batch(targets, q_path[0])
    assert (b.status == "converged").all()
    jumps = np.abs(np.diff(b.joints, axis=0))
    assert jumps[:, :3].max() < 0.05 and jumps[:, 3:].max() < 1e-3
    assert np.abs(b.joints - q_path).max() < 1e-3  # the same branch all along
    assert b.joints[-1, 0] - b.joints[0, 0] == pytest.approx(6 * math.pi, abs=1e-3)  # wound up, not wrapped


def test_cold_start_from_home(solver, default_fit):
    model = default_fit.model
    q = model.robot.random_joints(200, np.random.default_rng(11))
    out = model.evaluate(q)
    solved = sum(
        (r.position_error <= 0.05e-3 and r.angle_error <= math.radians(0.05))
        for r in (solver.solve(out.position[k], out.tangent[k]) for k in range(len(q))))
    assert solved >= 195


def test_exact_refinement_reaches_the_exact_model(solver, dupont):
    q = dupont.random_joints(20, np.random.default_rng(4))
    fk = dupont.fk_batch(q)
    for k in range(len(q)):
        r = solver.solve(fk.position[k], fk.tangent[k], q[k] + 0.05, exact=True)
        assert r.status == "converged"
        check = dupont.fk(r.joints)
        assert np.linalg.norm(check.position - fk.position[k]) <= 1e-6
        angle = math.atan2(np.linalg.norm(np.cross(check.tangent, fk.tangent[k])), check.tangent @ fk.tangent[k])
        assert angle <= 1e-6


@pytest.mark.parametrize("p, t", [([0.3, 0.0, 0.0], [0, 0, 1]), ([0.0, 0.0, 0.5], [0, 0, 1]),
                                  ([0.0, 0.0, 0.22], [0, 0, -1])])
def test_unreachable_targets_stay_within_limits_and_finite(solver, dupont, p, t):
    r = solver.solve(np.array(p), np.array(t), dupont.home())
    assert r.status == "unreachable"
    lim = dupont.joint_limits
    assert np.all(r.joints >= lim[:, 0] - 1e-12) and np.all(r.joints <= lim[:, 1] + 1e-12)
    assert np.all(np.isfinite(r.joints)) and np.isfinite(r.position_error)
    # The closest point (in the solver's metric |d|, eq. 9): no neighbouring joint
    # vector within the limits is closer, beyond the stall tolerance.
    base = math.hypot(r.position_error, solver.gamma * r.angle_error)
    rng = np.random.default_rng(0)
    for _ in range(30):
        q = np.clip(r.joints + rng.normal(0, [0.05, 0.05, 0.05, 0.002, 0.002]), lim[:, 0], lim[:, 1])
        pp, tt = _model_tip(solver.model, q)
        other = math.hypot(np.linalg.norm(pp - p), solver.gamma * math.atan2(np.linalg.norm(np.cross(tt, t)), tt @ t))
        assert other >= base * (1 - 1e-4)


def test_error_never_increases_between_iterations(solver, default_fit, dupont):
    p, t = _model_tip(default_fit.model, np.array([1.0, -2.0, 2.5, 0.04, -0.06]))
    errors = []
    for budget in range(1, 15):
        s = IKSettings()
        s.max_iterations = budget
        r = IKSolver(default_fit.model, s).solve(p, t, dupont.home())
        errors.append(r.position_error + solver.gamma * r.angle_error)
    assert all(b <= a + 1e-15 for a, b in zip(errors, errors[1:]))


def test_time_budget_stops_the_solve_and_says_so(default_fit, dupont):
    """A budget every solve exceeds (1 ps) stops before the first step: status
    'budget', no iteration, the seed returned. (How long a solve takes is a
    benchmark figure, benchmarks/bench_ik.py, not asserted here.)"""
    target = np.array([0.05, 0.05, 0.15]), np.array([1.0, 0.0, 0.0])
    s = IKSettings()
    s.max_microseconds = 1e-6
    r = IKSolver(default_fit.model, s).solve(*target, dupont.home())
    assert r.status == "budget" and r.iterations == 0
    assert np.array_equal(r.joints, np.clip(dupont.home(), *dupont.joint_limits.T))
    free = IKSolver(default_fit.model).solve(*target, dupont.home())
    assert free.iterations > 0 and free.position_error < r.position_error


def test_bad_input(solver):
    with pytest.raises(ValueError, match="position must be finite"):
        solver.solve([np.nan, 0, 0], [0, 0, 1])
    with pytest.raises(ValueError, match="tangent must not be zero"):
        solver.solve([0, 0, 0.1], [0, 0, 0])
    with pytest.raises(ValueError, match="seed must have 5 joint values"):
        solver.solve([0, 0, 0.1], [0, 0, 1], [0, 0])
    with pytest.raises(ValueError, match="seed: joint theta2 must be finite"):
        solver.solve([0, 0, 0.1], [0, 0, 1], [0, np.inf, 0, 0, 0])
    with pytest.raises(ValueError, match=r"shape \(N, 6\)"):
        solver.solve_batch(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="target row 1 is not finite"):
        solver.solve_batch([[0, 0, 0.1, 0, 0, 1], [0, 0, np.nan, 0, 0, 1]])


def test_auto_passes_over_a_cached_model_of_the_snap_free_part_for_the_loop(tmp_path, monkeypatch):
    """A robot that snaps in part of its range: its default model's domain is the snap-free
    part. ``ctrkit ik`` (per target: model inside, exact outside) uses it; the 1 kHz loop, which
    would hold outside it, takes the exact IK and says why."""
    import ctrkit
    from ctrkit.fitting import FitOptions, fit_model
    from ctrkit.cli.common import kinematics_from_arg
    from ctrkit.ik import ExactKinematics
    from ctrkit.io.model_file import cached_model_path

    monkeypatch.setenv("CTRKIT_CACHE", str(tmp_path / "cache"))
    from conftest import snapper_yaml

    (tmp_path / "halfsnap.yaml").write_text(snapper_yaml(-0.12))  # snap-free below l2 = -95 mm
    robot = ctrkit.load_robot(tmp_path / "halfsnap.yaml")
    res = fit_model(robot, FitOptions(grid=12, angle_orders=[4], enforce_targets=False, random_samples=50))
    assert res.model.header["fit"]["stable_domain"]
    res.model.save(cached_model_path(robot))
    said = []
    kin = kinematics_from_arg(str(tmp_path / "halfsnap.yaml"), "auto", say=said.append)
    assert isinstance(kin, ExactKinematics)
    assert "covers only" in said[-1] and "the exact model's IK" in said[-1]
    kin = kinematics_from_arg(str(tmp_path / "halfsnap.yaml"), "auto", say=said.append, loop=False)
    assert not isinstance(kin, ExactKinematics) and kin.header["fit"]["stable_domain"]
