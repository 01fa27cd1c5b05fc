"""``--ik exact|model|auto`` (issue 12 item 3): the exact IK needs no model file and no fit."""

import json
import os
import subprocess
import sys

import numpy as np

import ctrkit


def run(*args, cache):
    env = dict(os.environ, CTRKIT_CACHE=str(cache))
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True, env=env)


def _target(robot):
    q = robot.random_joints(1, np.random.default_rng(4))[0]
    res = robot.fk(q)
    return ",".join(f"{v:.12g}" for v in res.position), ",".join(f"{v:.12g}" for v in res.tangent)


def test_ik_exact_on_niti6_needs_no_model_and_no_fit(tmp_path):
    robot = ctrkit.load_robot("niti6")
    p, t = _target(robot)
    out = run("ik", "niti6", "--ik", "exact", "--position", p, "--tangent", t, "--json", cache=tmp_path)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["ik"] == "exact" and data["status"] == "converged"
    assert data["position_error"] < 1e-6 and data["angle_error"] < 1e-6
    q = np.array(data["joints"])
    assert robot.core.check_joints(q, True) == ""  # inside the limits and the coupled limits
    check = robot.fk(q)
    assert np.linalg.norm(check.position - np.array([float(v) for v in p.split(",")])) < 1e-6
    assert list(tmp_path.iterdir()) == []  # nothing fitted, nothing cached


def test_ik_auto_without_a_cached_model_says_it_uses_the_exact_ik(tmp_path):
    robot = ctrkit.load_robot("dupont2010")
    p, t = _target(robot)
    out = run("ik", "dupont2010", "--position", p, "--tangent", t, cache=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "--ik auto: no fitted model of dupont2010" in out.stderr and "exact model's IK" in out.stderr
    assert "exact-model IK" in out.stdout
    assert list(tmp_path.iterdir()) == []


def test_ik_auto_with_a_model_file_uses_it(model_file, tmp_path):
    out = run("ik", str(model_file), "--position", "0.0356,0.0426,0.1888", "--tangent", "-0.1137,0.8077,0.5786",
              "--json", cache=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["ik"] == "model" and "--ik auto: the fitted model" in out.stderr


def test_bad_ik_choice_is_a_usage_error(tmp_path):
    out = run("ik", "niti6", "--ik", "magic", "--position", "0,0,0.1", "--tangent", "0,0,1", cache=tmp_path)
    assert out.returncode == 2 and "invalid choice: 'magic'" in out.stderr


def test_ik_auto_leaves_a_fitted_model_outside_its_domain(tmp_path):
    """auto keeps a fitted model only where it claims validity: the paper's model
    fitted for l3 in [-50, -30] mm, a target whose joints have l3 = -65 mm: the
    model IK (kept inside its domain) cannot reach it, so auto says so and answers
    with the exact IK; ``--ik model`` keeps the model and its answer in the domain."""
    model = tmp_path / "narrow.ctrkmodel"
    fit = run("fit", "dupont2010", "--paper", "--translations", "l3=-50:-30", "-o", str(model),
              cache=tmp_path / "cache")
    assert fit.returncode == 0, fit.stderr
    robot = ctrkit.load_robot("dupont2010")
    tip = robot.fk([0.3, 1.0, 2.0, 0.02, -0.065])
    p = ",".join(f"{v:.12g}" for v in tip.position)
    t = ",".join(f"{v:.12g}" for v in tip.tangent)
    out = run("ik", str(model), "--position", p, "--tangent", t, "--json", cache=tmp_path / "cache")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["ik"] == "exact" and data["status"] == "converged"
    assert "--ik auto:" in out.stderr and "the exact model's IK" in out.stderr
    check = robot.fk(np.array(data["joints"]))
    assert np.linalg.norm(check.position - tip.position) < 1e-6
    forced = run("ik", str(model), "--ik", "model", "--position", p, "--tangent", t, "--json",
                 cache=tmp_path / "cache")
    kept = json.loads(forced.stdout)
    assert kept["ik"] == "model"
    assert -0.050 - 1e-9 <= kept["joints"][4] <= -0.030 + 1e-9  # never outside the fitted domain


def test_ik_exact_out_of_reach_counts_every_restart(tmp_path):
    # 0.1 m behind the base is out of niti6's reach (though within Robot.max_reach, so it is
    # searched): the solve tries start after start
    # until its budget (8 x 5 = 40 exact FK solves) is spent. What it reports must be
    # that whole search, not the steps of the best start alone (which may be 0).
    out = run("ik", "niti6", "--ik", "exact", "--position", "0,0,-0.1", "--tangent", "0,0,1",
              "--max-iterations", "5", "--json", cache=tmp_path)
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] in ("unreachable", "budget")
    assert data["evaluations"] >= 40 - 1  # the budget, spent (a start's last solve may be the one refused)
    assert data["iterations"] > 0
    text = run("ik", "niti6", "--ik", "exact", "--position", "0,0,-0.1", "--tangent", "0,0,1",
               "--max-iterations", "5", cache=tmp_path)
    assert f"after {data['iterations']} iterations, {data['evaluations']} exact FK solves" in text.stdout
