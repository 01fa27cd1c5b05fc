"""ctrkit's forward kinematics against the independent DOP853 reference."""

import numpy as np
import pytest

import ctrkit

from reference import Reference, tangent_angle


@pytest.mark.parametrize("name", ["dupont2010", "niti4"])
def test_forward_kinematics_matches_dop853_reference(name, request):
    robot = request.getfixturevalue({"dupont2010": "dupont", "niti4": "niti4"}[name])
    ref = Reference(robot.spec.canonical)
    q = robot.random_joints(30, np.random.default_rng(2010))
    batch = robot.fk_batch(q)
    assert batch.converged.all()
    worst_p = worst_t = 0.0
    for k in range(len(q)):
        p, R = ref.forward_kinematics(q[k])
        worst_p = max(worst_p, float(np.linalg.norm(p - batch.position[k])))
        worst_t = max(worst_t, tangent_angle(R[:, 2], batch.tangent[k]))
    print(f"{name}: worst tip position error {worst_p:.2e} m, tangent {worst_t:.2e} rad")
    # docs/design.md and docs/performance.md: below 1e-8 m and 1e-7 rad.
    assert worst_p < 1e-8
    assert worst_t < 1e-7


@pytest.mark.parametrize("name", ["dupont2010", "niti4"])
def test_a_requested_tolerance_is_met_against_the_dop853_reference(name, request):
    """IntegrationSettings.for_tolerance(1e-10): the sixth order where it pays."""
    robot = request.getfixturevalue({"dupont2010": "dupont", "niti4": "niti4"}[name])
    ref = Reference(robot.spec.canonical)
    q = robot.random_joints(15, np.random.default_rng(2011))
    settings = ctrkit.FKSettings()
    settings.integration = ctrkit.IntegrationSettings.for_tolerance(1e-10)
    batch = robot.fk_batch(q, settings=settings)
    assert batch.converged.all()
    worst_p = max(float(np.linalg.norm(ref.forward_kinematics(q[k])[0] - batch.position[k]))
                  for k in range(len(q)))
    print(f"{name}: worst tip position error {worst_p:.2e} m asking 1e-10 m")
    assert worst_p < 1e-10


def test_closed_form_two_tube_robot_matches_reference(twotube):
    ref = Reference(twotube.spec.canonical)
    for q in twotube.random_joints(5, np.random.default_rng(1)):
        p, R = ref.forward_kinematics(q)
        fk = twotube.fk(q)
        # docs/performance.md: below 2e-8 m and 5e-7 rad on twotube (its strongly
        # coupled 100 mm overlap is the hardest case for the default steps).
        assert np.linalg.norm(p - fk.position) < 2e-8
        assert tangent_angle(R[:, 2], fk.tangent) < 5e-7


def test_tip_ivp_is_consistent_with_the_boundary_value_solution(dupont):
    """Distal angles from FK, fed to the tip IVP, give back the joints' input angles."""
    rng = np.random.default_rng(4)
    q = dupont.random_joints(20, rng)
    q[:, 0] = 0.0
    q[:, 3] = 0.0  # reduced frame: theta_1 = l_1 = 0
    batch = dupont.fk_batch(q)
    # psi_i - psi_1 = (theta_i - twist_i) - (theta_1 - twist_1)
    psi = (q[:, 1:3] - batch.twist[:, 1:3]) - (q[:, [0]] - batch.twist[:, [0]])
    tip = dupont.tip_ivp(psi, q[:, 4:5])
    alpha = q[:, 1:3] - q[:, [0]]
    wrapped = np.angle(np.exp(1j * (tip.alpha - alpha)))
    assert np.max(np.abs(wrapped)) < 1e-9
    # FK stops Newton at a distal-angle residual near 1e-11 rad (its cold branch search ends
    # with a Newton solve); a residual r moves the tip by about r x 0.2 m: 1e-11 m bounds it.
    assert np.max(np.linalg.norm(tip.position - batch.position, axis=1)) < 1e-11
