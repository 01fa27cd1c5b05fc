"""The clearance of a robot from a scene's anatomy (ctrkit.clearance): against a brute
force over every triangle, and the IK that keeps it (ctrkit.ik.ExactIKSolver)."""

import math

import numpy as np
import pytest
import yaml

import ctrkit
from ctrkit import _core, phantoms
from ctrkit.clearance import Clearance
from ctrkit.errors import InputError
from ctrkit.ik import ExactIKSolver, exact_ik_settings
from ctrkit.io.anatomy import load_anatomy
from ctrkit.io.scene_file import load_scene

# niti6 with its tubes turned against each other: a 4 mm lumen around that backbone.
LUMEN_JOINTS = np.array([0.0, 2.0, -1.0, -0.16, -0.2, -0.25])


def lumen_scene(tmp_path, robot, q=LUMEN_JOINTS, radius=0.004, margin=3e-4):
    v, t = phantoms.robot_lumen(robot, q, radius)
    phantoms.write_stl(tmp_path / "lumen.stl", v, t)
    path = tmp_path / "lumen.yaml"
    path.write_text(yaml.safe_dump({"name": "lumen", "robot": robot.name, "clearance": margin,
                                    "anatomy": [{"mesh": "lumen.stl", "units": "mm", "side": "inside"}]}))
    return path


def outer_radii(robot):
    return np.array([0.5 * t.outer_diameter for t in robot.spec.description.tubes])


@pytest.fixture(scope="module")
def niti6():
    return ctrkit.load_robot("niti6")


def test_the_clearance_is_the_brute_force_minimum_over_the_backbone(tmp_path, niti6):
    scene = load_scene(lumen_scene(tmp_path, niti6))
    c = Clearance(niti6, scene)
    mesh = _core.AnatomyMesh("lumen", *phantoms.robot_lumen(niti6, LUMEN_JOINTS, 0.004), "inside")
    rng = np.random.default_rng(3)
    for q in [LUMEN_JOINTS, *niti6.random_joints(4, rng)]:
        report = c(q)
        shape = niti6.shape(q, num=1200)
        radii = outer_radii(niti6)
        r = np.array([radii[row].max() for row in np.asarray(shape.present)])
        d = mesh.closest_brute_force(np.ascontiguousarray(shape.position))["distance"] - r
        assert report.clearance == pytest.approx(float(d.min()), abs=2e-5)
        assert report.converged and report.tube in niti6.tube_names
        assert np.linalg.norm(report.surface_point - report.point) == pytest.approx(report.radius, abs=1e-12)
    assert c(LUMEN_JOINTS).meets and c(LUMEN_JOINTS).clearance > 3e-3  # 4 mm less the 0.7 mm tube
    assert c.batch(np.vstack([LUMEN_JOINTS, niti6.home()]))[1] < 0  # the home is through the wall


def test_bad_joints_and_a_robot_without_diameters_are_input_errors(tmp_path, niti6):
    scene = load_scene(lumen_scene(tmp_path, niti6))
    c = Clearance(niti6, scene)
    with pytest.raises(InputError, match="6 joints"):
        c([0.0, 1.0])
    with pytest.raises(InputError, match="l1"):
        c([0.0, 0.0, 0.0, 0.5, -0.2, -0.25])
    no_od = tmp_path / "bare.yaml"
    no_od.write_text("name: bare\ntubes:\n  - sections: [{length: 0.1, radius: 0.1, EI: 1.0}]\n    GJ: 1.0\n"
                     "joints:\n  translations:\n    - {tubes: [1], limits: [0.0, 0.01]}\n")
    with pytest.raises(InputError, match="outer_diameter"):
        Clearance(ctrkit.load_robot(str(no_od)), scene)


def test_the_ik_keeps_the_clearance_where_the_plain_ik_goes_through_the_wall(tmp_path, niti6):
    scene = load_scene(lumen_scene(tmp_path, niti6))
    anatomy = load_anatomy(scene)
    c = Clearance(niti6, scene, anatomy=anatomy)
    tip = niti6.fk(LUMEN_JOINTS)
    plain = ExactIKSolver(niti6, exact_ik_settings(max_evaluations=400)).solve(tip.position, tip.tangent)
    assert plain.status == "converged" and c(plain.joints).clearance < -1e-3
    solver = ExactIKSolver(niti6, exact_ik_settings(max_evaluations=2000, clearance=scene.clearance),
                           anatomy=anatomy)
    res = solver.solve(tip.position, tip.tangent)
    assert res.status == "converged" and res.position_error < 1e-7 and res.angle_error < 1e-7
    assert c(res.joints).clearance >= scene.clearance - 1e-6
    assert res.clearance == pytest.approx(c(res.joints).clearance, abs=2e-5)
    # A position alone: the tangent is free (NaN), the null space takes the backbone off the wall.
    s = exact_ik_settings(max_evaluations=2000, clearance=scene.clearance)
    s.null_space.max_steps = 20
    free = ExactIKSolver(niti6, s, anatomy=anatomy).solve(tip.position, None, plain.joints)
    assert free.status == "converged" and free.position_error < 1e-7 and math.isnan(free.angle_error)
    assert c(free.joints).clearance > scene.clearance + 1e-3
    assert free.null_space["steps"] > 0
    assert free.null_space["clearance_term_after"] < free.null_space["clearance_term_before"]
