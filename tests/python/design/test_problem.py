"""A study's problem: variables, designs as robots, the base robot's layout (docs/design-format.md)."""

import numpy as np
import pytest

import ctrkit
from ctrkit.design import TubeDesign, design_key, setup_problem
from ctrkit.errors import InputError
from ctrkit.io.study_file import read_study
from study_helpers import STUDY, write_study


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    return setup_problem(read_study(write_study(tmp_path_factory.mktemp("study"))))


def test_variables_are_the_ranges_and_size_choices(problem):
    kinds = [(v.tube, v.kind) for v in problem.variables]
    assert kinds == [(0, "curvature"), (0, "curved_length"), (1, "curvature"), (1, "curved_length"), (1, "size"),
                     (2, "curvature"), (2, "curved_length")]
    lo, hi = problem.bounds()
    assert lo[4] == -0.5 and hi[4] == 1.5
    assert problem.num_targets == 6 and problem.poses.shape == (12, 7) and np.isnan(problem.poses[:, 6]).all()
    assert problem.pose_target.tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    # a bead's second pose is its approach: 10 mm out along the normal, the same tangent
    touch, approach = problem.poses[0], problem.poses[1]
    assert np.linalg.norm(approach[:3] - touch[:3]) == pytest.approx(0.010)
    assert np.allclose(approach[:3] - touch[:3], -0.010 * touch[3:6]) and np.array_equal(approach[3:6], touch[3:6])
    assert problem.target_names[0] == "bead 0 (die 0 face 0)"


def test_decode_clips_and_rounds_the_size(problem):
    d = problem.decode([25.0, 0.05, 10.0, 0.04, 1.49, -3.0, 0.06])
    assert d[0] == TubeDesign(20.0, 0.05, 0.2, "a")  # clipped to the range; the fixed straight length
    assert d[1].size == "c" and d[1].curvature == 10.0
    assert d[2].curvature == 0.0
    assert problem.decode([25.0, 0.05, 10.0, 0.04, 0.49, -3.0, 0.06])[1].size == "b"
    with pytest.raises(InputError, match="has 7 variables, got 2"):
        problem.decode([1.0, 2.0])


def test_a_design_keeps_the_base_robots_distal_travel(problem):
    """A tube made dL longer has its translation limits lowered by dL: its distal end
    travels as the base robot's (the base robot file: niti6)."""
    base = ctrkit.load_robot("niti6")
    design = problem.decode([10.0, 0.07, 20.0, 0.03, 0.0, 30.0, 0.05])
    robot = problem.robot(design)
    assert robot.num_tubes == 3 and robot.core.description.front_plate
    lengths_base = [t.length for t in base.core.description.tubes]
    lengths = [t.length for t in robot.core.description.tubes]
    assert lengths == pytest.approx([0.27, 0.33, 0.45])
    for j in range(3):
        travel = robot.joint_limits[3 + j] + lengths[j]
        assert travel == pytest.approx(base.joint_limits[3 + j] + lengths_base[j])
    t2 = robot.core.description.tubes[1]
    assert t2.outer_diameter == 1.10e-3 and t2.sections[1].curvature == 20.0 and t2.sections[0].curvature == 0.0
    assert robot.spec.canonical["joints"]["coupled"] == base.spec.canonical["joints"]["coupled"]


def test_design_key_is_exact(problem):
    a = problem.decode([10.0, 0.07, 20.0, 0.03, 0.0, 30.0, 0.05])
    b = problem.decode([10.0 + 1e-15, 0.07, 20.0, 0.03, 0.0, 30.0, 0.05])
    c = problem.decode([10.0, 0.07, 20.0, 0.03, 0.2, 30.0, 0.05])  # the same size after rounding
    assert design_key(a) != design_key(b) and design_key(a) == design_key(c)


def test_robots_a_study_cannot_vary(tmp_path):
    for robot, message in (("dupont2010", "needs front_plate: true and one translation joint per tube"),
                           ("twotube", "lists 3 tubes; the robot twotube has 2")):
        with pytest.raises(InputError, match=message):
            setup_problem(read_study(write_study(tmp_path, STUDY.replace("robot: niti6", f"robot: {robot}"))))
    with pytest.raises(InputError, match="study.yaml: robot: .*nothing.yaml"):
        setup_problem(read_study(write_study(tmp_path, STUDY.replace("robot: niti6", "robot: nothing.yaml"))))
    with pytest.raises(InputError, match="task.scene: no file"):
        setup_problem(read_study(write_study(tmp_path, STUDY.replace("scene: SCENE", "scene: none.yaml"))))
    fixed = STUDY.replace("[0.0, 20.0]", "5.0").replace("[0.0, 30.0]", "5.0").replace("[0.0, 40.0]", "5.0")
    fixed = fixed.replace("[0.03, 0.07]", "0.05").replace("[b, c]", "[b]")
    with pytest.raises(InputError, match="every value is fixed"):
        setup_problem(read_study(write_study(tmp_path, fixed)))
    big = STUDY.replace("translation_samples: 8, angle_grid: 6", "translation_samples: 100000, angle_grid: 64")
    with pytest.raises(InputError, match="more than 1000000 equilibria"):
        setup_problem(read_study(write_study(tmp_path, big)))
