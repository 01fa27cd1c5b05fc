"""One design's evaluation: the survey, the targets reached (checked by an independent FK), the constraints."""

import dataclasses
import math

import numpy as np
import pytest

import ctrkit
from ctrkit.design import evaluate_design, evaluate_robot, evaluate_start, setup_problem
from ctrkit.design.evaluate import angle_grid, translation_samples
from ctrkit.io.study_file import read_study
from study_helpers import STUDY, write_study


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    return setup_problem(read_study(write_study(tmp_path_factory.mktemp("study"))))


def test_niti6_reaches_its_own_beads_checked_by_the_fk(problem):
    """The shipped niti6 scene was laid out for niti6: every bead is reached, and each
    answer is a stable configuration at the bead by the robot's own FK (cold start)."""
    robot = ctrkit.load_robot("niti6")
    out = evaluate_robot(problem, robot)
    assert out["reached"] == 6 and out["reached_mask"] == "111111"
    assert 0.5 < out["min_stability"] < 1.0  # docs/robot-format.md: >= 0.61 over random joints
    assert out["equilibria"] == len(translation_samples(robot, 8)) * 36 == 288
    assert out["ik_evaluations"] > 0 and out["seeds"] > 0
    assert out["poses"] == 12 and len(out["joints"]) == 12
    for q, target in zip(out["joints"], problem.poses):
        assert robot.core.check_joints(q, True) == ""
        fk = robot.fk(q)
        assert fk.stable and fk.stability >= problem.study.stability_margin
        assert np.linalg.norm(fk.position - target[:3]) <= problem.study.position_tolerance
        assert math.acos(min(1.0, float(fk.tangent @ target[3:6]))) <= problem.study.angle_tolerance + 1e-9


def test_the_start_row_is_the_base_robot(problem):
    row = evaluate_start(problem)
    assert row["reached"] == 6 and row["feasible"]
    assert row["max_strain"] == pytest.approx(0.92e-3 / 2 / 0.05)  # tube 3: OD 0.92 mm, radius 50 mm
    assert row["tube3_curvature"] == pytest.approx(20.0) and row["tube1_size"] == "a"
    assert row["cost"] == pytest.approx(3.0 * 0.25 + 2.0 * 0.345 + 1.0 * 0.44)
    assert row["violation_nesting"] == pytest.approx(max(1.10e-3 - 1.20e-3, 0.92e-3 - 0.97e-3))


def test_clearance_plugs_in(problem):
    """A clearance below the margin makes a reached target not count."""
    robot = ctrkit.load_robot("niti6")
    calls = []

    def clearance(r, joints):
        calls.append(joints.shape)
        return np.where(np.arange(len(joints)) % 2 == 0, 0.001, -0.001)

    out = evaluate_robot(problem, robot, clearance=clearance, clearance_margin=0.0)
    assert calls == [(12, 6)] and out["reached_mask"] == "000000"  # every bead has a pose "too close"

    def approach_too_close(r, joints):
        return np.where(np.arange(len(joints)) == 3, -0.001, 0.001)  # bead 1's approach pose

    out = evaluate_robot(problem, robot, clearance=approach_too_close, clearance_margin=0.0)
    assert out["reached_mask"] == "101111"


def test_cheap_constraints_skip_the_survey(problem):
    x = np.array([20.0, 0.05, 30.0, 0.05, 0.0, 40.0, 0.05])
    row = evaluate_design(problem, x)
    assert row["violation_strain"] < 0 and row["violation_nesting"] < 0
    tight = dataclasses.replace(problem, study=dataclasses.replace(problem.study, max_strain=0.01))
    row = evaluate_design(tight, x)
    assert row["violation_strain"] == pytest.approx(0.92e-3 / 2 * 40 - 0.01)
    assert row["equilibria"] == 0 and not row["feasible"] and row["error"] == "not evaluated: strain"
    nested = evaluate_design(problem, np.array([20.0, 0.05, 30.0, 0.05, 1.0, 40.0, 0.05]))  # tube 2 size c
    assert nested["violation_nesting"] == pytest.approx(0.92e-3 - 0.80e-3 - 0.0) and not nested["feasible"]


def test_a_snapping_design_is_not_tried_on_the_targets(problem):
    """Strong curvatures over long overlaps snap: the survey says how far below the margin,
    and no target is tried (the design fails the constraint)."""
    row = evaluate_design(problem, np.array([20.0, 0.07, 30.0, 0.07, 0.0, 40.0, 0.07]))
    assert row["min_stability"] < 0.1 and row["violation_stability"] > 0
    assert row["ik_tries"] == 0 and row["reached"] == 0 and not row["feasible"]


def test_samples_and_grid(problem):
    robot = ctrkit.load_robot("niti6")
    s = translation_samples(robot, 50)
    assert s.shape == (50, 3)
    q = np.hstack([np.zeros((50, 3)), s])
    assert robot.within_coupled_limits(q).all()
    lim = robot.joint_limits[3:]
    assert np.all(s >= lim[:, 0]) and np.all(s <= lim[:, 1])
    assert np.array_equal(s, translation_samples(robot, 50))  # the same stream every time
    g = angle_grid(3, 4)
    assert g.shape == (16, 2) and not np.any(np.isclose(g, 0.0))
