"""``ctrkit clearance`` and ``ctrkit ik --scene`` / without ``--tangent`` (docs/cli.md)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

import ctrkit
from ctrkit import phantoms

LUMEN_JOINTS = [0.0, 2.0, -1.0, -0.16, -0.2, -0.25]


def run(*args, cache):
    env = dict(os.environ, CTRKIT_CACHE=str(cache))
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True, env=env)


def csv(v):
    return ",".join(f"{x:.12g}" for x in v)


def lumen_scene(tmp_path, robot, margin=3e-4):
    v, t = phantoms.robot_lumen(robot, np.array(LUMEN_JOINTS), 0.004)
    phantoms.write_stl(tmp_path / "lumen.stl", v, t)
    path = tmp_path / "lumen.yaml"
    path.write_text(yaml.safe_dump({"name": "lumen", "clearance": margin,
                                    "anatomy": [{"mesh": "lumen.stl", "units": "mm", "side": "inside"}]}))
    return path


def test_clearance_reports_where_and_whether_it_meets_the_scene(tmp_path):
    robot = ctrkit.load_robot("niti6")
    scene = lumen_scene(tmp_path, robot)
    inside = run("clearance", "niti6", "--joints", csv(LUMEN_JOINTS), "--scene", str(scene), "--json", cache=tmp_path)
    assert inside.returncode == 0, inside.stderr
    d = json.loads(inside.stdout)
    assert d["meets"] and d["converged"] and 3e-3 < d["clearance"] < 3.3e-3 and d["margin"] == 3e-4
    assert d["tube"] in robot.tube_names and d["mesh"] == "lumen.stl" and len(d["anatomy_point"]) == 3
    home = run("clearance", "niti6", "--joints", csv(robot.home()), "--scene", str(scene), cache=tmp_path)
    assert home.returncode == 1
    assert "through the wall" in home.stdout and "does NOT meet" in home.stdout and "lumen.stl" in home.stdout


def test_clearance_refuses_bad_scenes_and_joints_in_one_line(tmp_path):
    robot = ctrkit.load_robot("niti6")
    scene = lumen_scene(tmp_path, robot)
    q = csv(LUMEN_JOINTS)
    beads = tmp_path / "beads.yaml"
    beads.write_text("dice:\n  - {center: [0, 0, 0.2], beads: [0]}\n")
    missing = tmp_path / "missing.yaml"
    missing.write_text("anatomy:\n  - {mesh: nowhere.stl, units: mm, side: inside}\n")
    bad_q = csv([0.0, 0.0, 0.0, 0.5, -0.2, -0.25])
    for args, needle in [(("--joints", q, "--scene", str(beads)), "no anatomy"),
                         (("--joints", q, "--scene", str(missing)), "no such file 'nowhere.stl'"),
                         (("--joints", bad_q, "--scene", str(scene)), "l1"),
                         (("--joints", "1,2", "--scene", str(scene)), "6 joints")]:
        out = run("clearance", "niti6", *args, cache=tmp_path)
        assert out.returncode == 2, (args, out.stderr)
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("ctrkit: error:") and needle in lines[0], out.stderr


def test_ik_with_the_scene_keeps_the_clearance_the_plain_ik_breaks(tmp_path):
    robot = ctrkit.load_robot("niti6")
    scene = lumen_scene(tmp_path, robot)
    tip = robot.fk(np.array(LUMEN_JOINTS))
    target = ("--position", csv(tip.position), "--tangent", csv(tip.tangent))
    plain = run("ik", "niti6", "--ik", "exact", *target, "--json", cache=tmp_path)
    assert plain.returncode == 0
    q_plain = json.loads(plain.stdout)["joints"]
    check = run("clearance", "niti6", "--joints", csv(q_plain), "--scene", str(scene), "--json", cache=tmp_path)
    assert json.loads(check.stdout)["clearance"] < -1e-3  # through the wall
    clear = run("ik", "niti6", "--ik", "exact", *target, "--scene", str(scene), "--json", cache=tmp_path)
    assert clear.returncode == 0, clear.stdout + clear.stderr
    d = json.loads(clear.stdout)
    assert d["status"] == "converged" and d["position_error"] < 1e-7 and d["angle_error"] < 1e-7
    assert d["clearance"] >= 3e-4 and d["margin"] == 3e-4 and d["clearance_at"]["mesh"] == "lumen.stl"
    assert d["null_space"]["steps"] >= 0
    check = run("clearance", "niti6", "--joints", csv(d["joints"]), "--scene", str(scene), "--json", cache=tmp_path)
    assert json.loads(check.stdout)["clearance"] == pytest.approx(d["clearance"], abs=1e-9)  # joints printed to 12 digits


def test_ik_without_a_tangent_reaches_the_position_alone(tmp_path):
    robot = ctrkit.load_robot("niti6")
    tip = robot.fk(np.array(LUMEN_JOINTS))
    out = run("ik", "niti6", "--ik", "exact", "--position", csv(tip.position), "--json", cache=tmp_path)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["status"] == "converged" and d["position_error"] < 1e-7
    assert d["angle_error"] is None and d["tangent_free"] is True
    text = run("ik", "niti6", "--ik", "exact", "--position", csv(tip.position), cache=tmp_path)
    assert "tangent free (position only)" in text.stdout


def test_a_target_no_clear_backbone_reaches_is_no_clear_solution(tmp_path):
    robot = ctrkit.load_robot("niti6")
    scene = lumen_scene(tmp_path, robot)
    turned = np.array(LUMEN_JOINTS) + np.array([0.5, 0.5, 0.5, 0, 0, 0])  # the tip 14 mm beside the lumen
    tip = robot.fk(turned)
    out = run("ik", "niti6", "--ik", "exact", "--position", csv(tip.position), "--tangent", csv(tip.tangent),
              "--scene", str(scene), "--max-iterations", "10", "--json", cache=tmp_path)
    assert out.returncode == 1
    d = json.loads(out.stdout)
    assert d["status"] == "no_clear_solution" and d["clearance"] >= 3e-4 and d["position_error"] > 4e-3


def test_the_bead_task_refuses_a_scene_without_beads_or_whose_start_is_not_clear(tmp_path):
    robot = ctrkit.load_robot("niti6")
    lumen = lumen_scene(tmp_path, robot)
    out = run("demo", "niti6", "--ik", "exact", "--scene", str(lumen), "--output", str(tmp_path / "d"), cache=tmp_path)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "no beads for ctrkit demo" in out.stderr
    both = tmp_path / "both.yaml"  # the lumen of other joints: the home's backbone leaves it
    both.write_text(lumen.read_text() + "dice:\n  - {center: [0.03, 0, 0.18], beads: [0]}\n")
    out = run("demo", "niti6", "--ik", "exact", "--scene", str(both), "--output", str(tmp_path / "d"), cache=tmp_path)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "start joints (its home) are not clear of the anatomy" in out.stderr
