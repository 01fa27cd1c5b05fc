"""Phantom meshes (ctrkit.phantoms): closed, outward, accepted by the C++ checks, and a
robot's own lumen holds it."""

import numpy as np
import pytest

import ctrkit
from ctrkit import _core, phantoms
from ctrkit.clearance import Clearance
from ctrkit.io.anatomy import read_mesh


def volume(v, t):
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6


def test_shapes_are_closed_outward_and_of_their_volume():
    v, t = phantoms.box_mesh([0, 0, 0], [0.01, 0.02, 0.03])
    assert volume(v, t) == pytest.approx(6e-6)
    v, t = phantoms.cylinder_mesh([0, 0, 0], [0, 0, 0.1], 0.005, segments=64)
    assert volume(v, t) == pytest.approx(np.pi * 0.005 ** 2 * 0.1, rel=2e-3)  # the inscribed 64-gon's
    m = _core.AnatomyMesh("post", np.ascontiguousarray(v), np.ascontiguousarray(t), "outside")
    assert m.closed and m.volume == pytest.approx(volume(v, t))
    # A bent centreline: a quarter circle of radius 30 mm.
    a = np.linspace(0, np.pi / 2, 40)
    v, t = phantoms.lumen_mesh(np.c_[0.03 * (1 - np.cos(a)), 0 * a, 0.03 * np.sin(a)], 0.004)
    m = _core.AnatomyMesh("bend", np.ascontiguousarray(v), np.ascontiguousarray(t), "inside")
    assert m.closed and m.volume == pytest.approx(np.pi * 0.004 ** 2 * 0.03 * np.pi / 2, rel=0.02)


def test_a_robots_lumen_holds_it_at_its_joints_and_round_trips_through_stl(tmp_path):
    robot = ctrkit.load_robot("dupont2010")
    q = robot.home()
    v, t = phantoms.robot_lumen(robot, q, 0.005)
    phantoms.write_stl(tmp_path / "lumen.stl", v, t)
    data = read_mesh(tmp_path / "lumen.stl", "lumen")
    assert np.allclose(data.vertices[data.triangles] * 1e-3, v[t], atol=1e-9)  # mm in the file
    anatomy = _core.Anatomy()
    anatomy.add(_core.AnatomyMesh("lumen", np.ascontiguousarray(v), np.ascontiguousarray(t), "inside"))
    c = Clearance(robot, anatomy)
    outer = 0.5 * robot.spec.description.tubes[0].outer_diameter
    assert c(q).clearance == pytest.approx(0.005 * np.cos(np.pi / 48) - outer, abs=2e-5)
    other = q.copy()
    other[0] += 1.0  # turned about z: its bent tip leaves the lumen
    assert c(other).clearance < 0
