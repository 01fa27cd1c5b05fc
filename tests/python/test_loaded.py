"""The exact model under a tip wrench (robot.fk(q, force=..., moment=...)):
against an independent slow reference and the elastica in closed form."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import ctrkit
from reference import LoadedReference, tangent_angle


def straight_rod(length=0.2, ei=0.01):
    return ctrkit.Robot(ctrkit.parse_robot({
        "name": "rod",
        "tubes": [{"sections": [{"length": length, "EI": ei, "GJ": ei / 1.3}]}],
    }))


def elastica_cantilever(length, ei, force):
    """Tip (x, z) of a straight cantilever along z under a perpendicular dead force
    along x, by elliptic integrals: with lambda = F / EI, the tip slope alpha and
    k^2 = (1 + sin alpha) / 2, sin psi0 = 1 / (k sqrt 2):
    L sqrt(lambda) = K(k) - F(psi0, k),
    x sqrt(lambda) = L sqrt(lambda) - 2 (E(k) - E(psi0, k)),
    z sqrt(lambda) = sqrt(2 sin alpha)."""
    lam = force / ei
    target = length * math.sqrt(lam)

    def arc(m):  # m = k^2 in (1/2, 1)
        psi0 = math.asin(1.0 / math.sqrt(2.0 * m))
        return ellipk(m) - ellipkinc(psi0, m) - target

    m = brentq(arc, 0.5 + 1e-15, 1.0 - 1e-15, xtol=1e-16, rtol=1e-15)
    psi0 = math.asin(1.0 / math.sqrt(2.0 * m))
    x = (target - 2.0 * (ellipe(m) - ellipeinc(psi0, m))) / math.sqrt(lam)
    sin_alpha = 2.0 * m - 1.0
    z = math.sqrt(2.0 * sin_alpha / lam)
    return np.array([x, 0.0, z]), math.asin(sin_alpha)


@pytest.mark.parametrize("strength", [0.01, 1.0, 4.0, 10.0])
def test_straight_rod_under_a_tip_force_is_the_elastica(strength):
    """F L^2 / EI from 0.01 (Euler-Bernoulli) to 10 (tip slope 82 degrees)."""
    L, ei = 0.2, 0.01
    rod = straight_rod(L, ei)
    F = strength * ei / L**2
    tip = rod.fk([0.0], force=[F, 0.0, 0.0])
    assert tip.converged
    expected, alpha = elastica_cantilever(L, ei, F)
    err = np.linalg.norm(tip.position - expected)
    print(f"F L^2/EI = {strength}: tip {expected} (slope {math.degrees(alpha):.2f} deg), "
          f"error {err:.2e} m")
    assert err < 1e-8
    assert abs(math.atan2(tip.tangent[0], tip.tangent[2]) - alpha) < 1e-7
    if strength <= 0.01:  # and the linear cantilever, F L^3 / (3 EI)
        assert abs(tip.position[0] / (F * L**3 / (3 * ei)) - 1.0) < 1e-4


@pytest.mark.parametrize("name", ["niti4", "twotube"])
def test_loaded_model_matches_an_independent_reference(name, request):
    """12 random configurations and loads: tip within 1e-6 m of a forward-shooting
    DOP853 solution (reference.py), which shares no code or method with ctrkit's (each
    reference solve is a shooting search over many DOP853 runs: seconds)."""
    robot = request.getfixturevalue(name)
    ref = LoadedReference(robot.spec.canonical)
    rng = np.random.default_rng(10)
    rows = 12
    q = robot.random_joints(rows, rng)
    forces = rng.uniform(-0.2, 0.2, (rows, 3))
    moments = rng.uniform(-2e-3, 2e-3, (rows, 3))
    batch = robot.fk_batch(q, force=forces, moment=moments)
    assert batch.converged.all()
    worst_p = worst_t = 0.0
    for k in range(len(q)):
        p, R = ref.loaded_forward_kinematics(q[k], forces[k], moments[k], levels=(0.5, 1.0))
        worst_p = max(worst_p, float(np.linalg.norm(p - batch.position[k])))
        worst_t = max(worst_t, tangent_angle(R[:, 2], batch.tangent[k]))
    print(f"{name}: worst tip position error {worst_p:.2e} m, tangent {worst_t:.2e} rad")
    assert worst_p < 1e-6
    assert worst_t < 1e-6


def test_zero_load_is_the_unloaded_solution(niti4):
    q = niti4.random_joints(50, np.random.default_rng(3))
    unloaded = niti4.fk_batch(q)
    loaded = niti4.fk_batch(q, force=[0.0, 0.0, 0.0])
    assert np.max(np.abs(unloaded.position - loaded.position)) < 1e-12


def test_relative_stiffness_robot_refuses_loads(dupont):
    with pytest.raises(ctrkit.InputError, match="relative"):
        dupont.fk([0, 0, 0, 0, -0.02], force=[0.01, 0, 0])
    with pytest.raises(ctrkit.InputError, match="relative"):
        dupont.fk_batch(dupont.random_joints(2), moment=[0, 0, 1e-3])


def test_bad_loads_are_refused(niti4):
    q = niti4.home()
    for bad in ([1.0, 2.0], [np.nan, 0, 0], [0, np.inf, 0], "abc"):
        with pytest.raises(ValueError):
            niti4.fk(q, force=bad)
    with pytest.raises(ValueError, match="shape"):
        niti4.fk_batch(niti4.random_joints(3), force=np.zeros((2, 3)))


def test_results_derivatives_and_warm_start(niti4):
    q = niti4.home()
    res = niti4.fk(q, force=[0.05, 0.0, 0.0], moment=[0.0, 0.0, 1e-3], compliance=True,
                   joint_jacobian=True, stability=True)
    assert isinstance(res, ctrkit.LoadedFKResult) and res.converged
    assert res.compliance.shape == (6, 6) and res.joint_jacobian.shape == (6, niti4.num_joints)
    assert res.stable and 0.0 < res.stability <= 1.0
    # The base holds the tip force's moment, p_tip x F + M (to the integration's accuracy:
    # the moment state and the backbone are integrated by different fourth-order rules).
    held = np.cross(res.position - [0, 0, q[4]], res.force) + res.moment
    assert np.linalg.norm(res.base_moment - held) < 1e-7 * np.linalg.norm(held)
    # The compliance predicts a small change of the load to first order.
    dF = np.array([1e-4, -2e-4, 5e-5])
    moved = niti4.fk(q, force=res.force + dF, moment=res.moment, start=res)
    assert moved.iterations <= 2
    predicted = res.position + res.compliance[:3, :3] @ dF
    assert np.linalg.norm(moved.position - predicted) < 1e-3 * np.linalg.norm(moved.position - res.position)
    js = res.to_json()
    assert len(js["compliance"]) == 6 and js["stable"] is True
    batch = niti4.fk_batch(niti4.random_joints(5, np.random.default_rng(0)), force=[0.02, 0, 0],
                           compliance=True, stability=True, warm_start=True)
    assert batch.compliance.shape == (5, 6, 6) and batch.stability.shape == (5,)


def test_a_warm_start_carries_the_newton_jacobian(niti4):
    """A result keeps the shooting's Newton Jacobian; a warm start steps with it and
    finds the solution a start without it finds. A malformed one is refused by name."""
    import dataclasses
    rng = np.random.default_rng(4)
    q = niti4.random_joints(1, rng)[0]
    res = niti4.fk(q, force=[0.05, 0.0, 0.0])
    u = niti4.num_tubes + 3
    assert res.newton_jacobian.shape == (u, u) and np.isfinite(res.newton_jacobian).all()
    near = q.copy()
    near[:niti4.num_tubes] += 1e-3
    with_jac = niti4.fk(near, force=[0.05, 0.0, 0.0], start=res)
    without = niti4.fk(near, force=[0.05, 0.0, 0.0], start=dataclasses.replace(res, newton_jacobian=None))
    assert with_jac.converged and without.converged
    assert np.linalg.norm(with_jac.position - without.position) < 1e-9
    with pytest.raises(ValueError, match="Newton Jacobian must be"):
        niti4.fk(near, force=[0.05, 0.0, 0.0],
                 start=dataclasses.replace(res, newton_jacobian=np.zeros((u - 1, u - 1))))


def test_compliance_is_symmetric_where_the_load_is_conservative(niti4):
    """A dead force has a potential (-F . p_tip), so d p / d F is symmetric at any
    force (Maxwell-Betti); with no load the whole 6 x 6 is (moment and rotation are
    conjugate to first order). A dead moment is not conservative: no symmetry."""
    rng = np.random.default_rng(7)
    for q in niti4.random_joints(5, rng):
        c0 = niti4.fk(q, force=[0, 0, 0], compliance=True).compliance
        assert np.abs(c0 - c0.T).max() < 1e-6 * np.abs(c0).max()
        cf = niti4.fk(q, force=rng.uniform(-0.3, 0.3, 3), compliance=True).compliance
        t = cf[:3, :3]
        assert np.abs(t - t.T).max() < 1e-6 * np.abs(t).max()
        cm = niti4.fk(q, force=[0.05, 0, 0], moment=[0, 0, 1e-3], compliance=True).compliance
        assert np.abs(cm[:3, :3] - cm[:3, :3].T).max() > 1e-5 * np.abs(cm[:3, :3]).max()


def test_shape_under_load_ends_at_the_tip(niti4):
    q = niti4.home()
    shape = niti4.shape(q, force=[0.1, 0.0, 0.0], num=50)
    assert np.linalg.norm(shape.position[-1] - shape.fk.position) < 1e-9
    unloaded = niti4.shape(q, num=50)
    # Pushed toward +x: every sample moves toward +x.
    assert np.all(shape.position[1:, 0] > unloaded.position[1:, 0])
