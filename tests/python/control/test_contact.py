"""A tip load on the simulated plant (docs/plant-format.md, "Tip load"): the plant
file's load section, the contact force as a fixed point checked against the
loaded FK binding, the loop under contact (slave tip deflected, the modelled force
recorded and fed back), and refusals naming why."""

import time
from pathlib import Path

import numpy as np
import pytest

import ctrkit
from ctrkit import _core
from ctrkit.control import Loop
from ctrkit.errors import PlantFileError
from ctrkit.io.plant_file import load_plant

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "plants" / "contact_wall.yaml"
Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])


def test_the_example_plant_file_carries_a_contact_plane():
    p = load_plant(EXAMPLE)
    assert p.load.active and p.load.contact
    assert p.load.plane_normal == (0.0, 0.0, -1.0) and p.load.stiffness == 500.0
    assert p.load.stiffness_unit == 0.049 and p.load.feedback == "both"
    assert not load_plant().load.active  # the built-in plant has no load


def test_bad_load_sections_name_the_file_and_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("load:\n  contact: {point: [0, 0, 0.2], normal: [0, 0, -1], stiffness: -5}\n")
    with pytest.raises(PlantFileError, match=r"bad.yaml: load.contact.stiffness: .*-5"):
        load_plant(bad)
    bad.write_text("load: {feedback: loud}\n")
    with pytest.raises(PlantFileError, match="load.feedback: must be position_error, tip_load or both"):
        load_plant(bad)


def test_contact_force_is_the_fixed_point_of_the_loaded_model(niti4):
    q = np.array([0.3, 1.0, -2.0, 0.5, 0.02, -0.02, -0.06, -0.08])
    free = niti4.fk(q)
    load = _core.TipLoadSettings()
    load.contact = True
    n = -np.asarray(free.tangent) + [0.3, -0.2, 0.0]
    n /= np.linalg.norm(n)
    load.plane_normal = n
    load.plane_point = np.asarray(free.position) + 2e-3 * n  # the unloaded tip 2 mm inside
    load.stiffness = 1500.0
    model = _core.TipLoadModel(niti4.core, load)
    r = model.solve(q)
    assert r["converged"] and r["contact_force"] > 0.1
    assert abs(r["contact_force"] - 1500.0 * r["penetration"]) < 1e-6
    # The same force through the loaded FK binding gives the same tip.
    tip = niti4.fk(q, force=r["force"])
    assert np.linalg.norm(np.asarray(tip.position) - r["position"]) < 1e-11
    assert np.linalg.norm(np.asarray(tip.position) - free.position) > 1e-3  # deflected
    assert np.allclose(r["force"], r["contact_force"] * n, atol=1e-15)
    warm = model.solve(q, warm=True)
    assert warm["solves"] == 1 and np.linalg.norm(warm["position"] - r["position"]) < 1e-12


def test_a_relative_stiffness_robot_needs_the_stiffness_unit(dupont):
    load = _core.TipLoadSettings()
    load.force = [0.01, 0.0, 0.0]
    with pytest.raises(ValueError, match="needs load.stiffness_unit"):
        _core.TipLoadModel(dupont.core, load)
    with pytest.raises(ValueError, match="feedback must be"):
        load.feedback = "loud"


@pytest.mark.realtime
def test_the_loop_under_contact_deflects_the_tip_and_feeds_the_force_back(default_fit):
    """The master pushes the tip 3 mm into a wall the load-free IK knows nothing of."""
    dupont = default_fit.model.robot
    model = default_fit.model
    out = model.evaluate(Q0)
    p0, t0 = out.position[0], out.tangent[0]
    plant = load_plant()
    plant.load.contact = True
    plant.load.plane_normal = -t0
    plant.load.plane_point = p0 + 1e-3 * t0  # 1 mm beyond the tip along its tangent
    plant.load.stiffness = 500.0
    plant.load.stiffness_unit = 0.049
    plant.load.feedback = "tip_load"
    loop = Loop(model, plant)
    try:
        loop.start(Q0)
        target = p0 + 4e-3 * t0  # 3 mm behind the wall
        for _ in range(800):  # about 0.8 s of a streaming master
            loop.command(target, t0)
            time.sleep(0.001)
    finally:
        loop.stop()
    d = loop.drain()
    followed = (d["safety"] & _core.SAFETY_HOLDS) == 0
    assert followed.sum() > 100
    assert not (d["safety"] & _core.SAFETY_FLAGS["load_not_converged"]).any()
    f = np.linalg.norm(d["tip_force"], axis=1)
    last = followed.nonzero()[0][-1]
    assert f[last] > 0.05  # N: in contact at the end
    # The slave (exact model under the contact) stops short of the target, near the wall.
    slave = d["slave_position"][last]
    depth = float((slave - (p0 + 1e-3 * t0)) @ t0)
    assert 0.0 < depth < 2.5e-3 and np.linalg.norm(slave - target) > 0.5e-3
    assert abs(f[last] - 500.0 * depth) < 0.05 * f[last]
    # tip_load feedback: the modelled contact force itself, pointing out of the wall.
    assert np.allclose(d["force"][last], d["tip_force"][last], atol=1e-12)
    assert d["force"][last] @ -t0 > 0


def test_the_loop_takes_the_file_robots_stiffness_kind(default_fit, dupont):
    """The loop's exact model is the kinematics' robot, the robot as its file gives it: a model's
    embedded robot need not say that dupont2010's stiffness is relative."""
    plant = load_plant()
    plant.load.force = [0.0, 0.01, 0.0]
    with pytest.raises(ValueError, match="needs load.stiffness_unit"):
        Loop(default_fit.model, plant)
    plant.load.stiffness_unit = 0.049
    loop = Loop(default_fit.model, plant)
    assert loop.robot.spec.hash == dupont.spec.hash
    loop.stop()
