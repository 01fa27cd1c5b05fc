"""The workspace app's stability colour: the tip-IVP inputs it reconstructs from
exact solutions reproduce those solutions, and a robot that snaps shows folds."""

import numpy as np
import pytest

import ctrkit
from ctrkit.apps.workspace import reduced_inputs, sample_workspace
from ctrkit.io.robot_file import parse_robot


@pytest.mark.parametrize("name", ["dupont2010", "niti4", "twotube"])
def test_reconstructed_tip_ivp_inputs_give_back_the_solutions_input_angles(name):
    robot = ctrkit.load_robot(name)
    q = robot.random_joints(40, np.random.default_rng(7))
    batch = robot.fk_batch(q)
    assert batch.converged.all()
    psi, d = reduced_inputs(robot, q, batch.twist)
    tip = robot.tip_ivp(psi, d)
    alpha = q[:, 1:robot.num_tubes] - q[:, [0]]
    assert np.max(np.abs(np.angle(np.exp(1j * (tip.alpha - alpha))))) < 1e-9


SNAPPING = {"name": "snapper", "tubes": [{"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]},
                                         {"sections": [{"length": 0.10, "radius": 0.05, "EI": 1.0}]}]}


def test_the_colour_is_the_fold_determinant_and_changes_sign_on_a_robot_that_snaps():
    """lambda = 2.3 > pi/2: det(d alpha / d psi) <= 0 on part of the tip-angle circle;
    at psi_2 = pi (tubes opposed) the straight solution is unstable."""
    robot = ctrkit.Robot(parse_robot(SNAPPING, "snapper.yaml"))
    det = ctrkit._core.tip_ivp_grid(robot.core, ctrkit.IntegrationSettings(),
                                    np.array([[0.0], [np.pi]]), np.zeros((2, 0)), 1, True)["det"]
    assert det[0] > 0 and det[1] < 0
    ws = sample_workspace(robot, 200, np.random.default_rng(1))
    if ws.measure_name == "det_dalpha_dpsi":
        assert np.array_equal(ws.unstable, ws.converged & (ws.measure <= 0))
