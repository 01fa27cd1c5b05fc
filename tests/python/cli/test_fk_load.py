"""``ctrkit fk ... --force ... --moment ...``: the tip under a wrench, with its compliance."""

import json
import subprocess
import sys

import numpy as np
import pytest

import ctrkit

JOINTS = "0.3,1.0,-2.0,0.5,0.02,-0.02,-0.06,-0.08"


def run(*args):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)


def test_fk_under_load_json_adds_compliance():
    out = run("fk", "niti4", "--joints", JOINTS, "--force", "0.05,-0.02,0.01",
              "--moment", "0,0,1e-3", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"position", "tangent", "rotation", "converged", "iterations", "stable",
            "compliance"} <= set(data)
    assert data["converged"] is True and data["stable"] is True
    c = np.array(data["compliance"])
    assert c.shape == (6, 6)
    robot = ctrkit.load_robot("niti4")
    q = [float(v) for v in JOINTS.split(",")]
    api = robot.fk(q, force=[0.05, -0.02, 0.01], moment=[0, 0, 1e-3], compliance=True)
    assert np.allclose(data["position"], api.position, atol=1e-15)
    assert np.allclose(c, api.compliance, rtol=1e-10, atol=1e-12 * np.abs(c).max())


def test_negative_first_components_work_as_written():
    out = run("fk", "niti4", "--joints", JOINTS, "--force", "-0.05,0,0", "--moment", "-1e-3,0,0", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["force"] == [-0.05, 0.0, 0.0]


def test_fk_under_load_human_readable():
    out = run("fk", "niti4", "--joints", JOINTS, "--force", "0.05,0,0")
    assert out.returncode == 0, out.stderr
    assert "compliance" in out.stdout and "stable" in out.stdout and "tip force (N)" in out.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["fk", "dupont2010", "--joints", "0,0,0,0,-0.02", "--force", "0.01,0,0"], "relative stiffnesses"),
        (["fk", "niti4", "--joints", JOINTS, "--force", "0.01,0"], "give 3 components"),
        (["fk", "niti4", "--joints", JOINTS, "--moment", "0,nan,0"], "not a finite number"),
        (["fk", "niti4", "--joints", JOINTS, "--force", "a,0,0"], "'a' is not a number"),
    ],
)
def test_bad_loads_exit_2_with_one_line(args, message):
    out = run(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ctrkit: error: ") and message in lines[0], out.stderr


def test_a_unit_mistake_under_load_is_refused_at_once(tmp_path):
    # E in GPa written as 70 (Pa): 1e9 times too soft. This ran over 10 minutes,
    # immune to Ctrl-C, before the loaded solver checked the load's scale.
    robot = tmp_path / "soft.yaml"
    robot.write_text(SOFT_ROBOT)
    out = run("fk", str(robot), "--joints", "0,0,-0.05", "--force", "0.05,0,0")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    # The file's implausible E is warned about when it is read; the load is then
    # refused in one error line that says what to check.
    errors = [line for line in lines if line.startswith("ctrkit: error: ")]
    warnings = [line for line in lines if line.startswith("ctrkit: warning: ")]
    assert len(errors) == 1 and len(errors) + len(warnings) == len(lines), out.stderr
    assert "check the robot file's units" in errors[0] and "E in Pa" in errors[0], out.stderr
    assert warnings and all("GPa given for Pa?" in w for w in warnings), out.stderr
    # The same robot with E in Pa carries the load.
    robot.write_text(SOFT_ROBOT.replace("E: 70\n", "E: 70.0e9\n"))
    out = run("fk", str(robot), "--joints", "0,0,-0.05", "--force", "0.05,0,0", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["converged"] is True


SOFT_ROBOT = """\
name: soft
poisson_ratio: 0.33
tubes:
  - name: outer
    outer_diameter: 2.40e-3
    inner_diameter: 2.10e-3
    E: 70
    sections: [{length: 0.10, radius: 0.180}]
  - name: inner
    outer_diameter: 1.80e-3
    inner_diameter: 1.50e-3
    E: 70
    sections: [{length: 0.20}, {length: 0.06, radius: 0.100}]
joints:
  rotations: [{name: theta1}, {name: theta2}]
  translations: [{name: l2, tubes: [2], limits: [-0.15, 0.0]}]
"""


def test_every_loaded_solution_reports_its_strain():
    out = run("fk", "niti4", "--joints", JOINTS, "--force", "0.05,-0.02,0.01", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert 0 < data["max_strain"] < 0.08 and data["overstrained"] is False and data["load_fraction"] == 1.0
    assert data["strain_tube"] in [t.name for t in ctrkit.load_robot("niti4").core.description.tubes]
    text = run("fk", "niti4", "--joints", JOINTS, "--force", "0.05,-0.02,0.01")
    assert f"max strain        : {100 * data['max_strain']:.3g} %" in text.stdout


def test_a_load_beyond_the_recoverable_strain_is_flagged_and_exits_1():
    """100 N across twotube's bending plane strains its outer tube beyond NiTi's 8 %."""
    args = ("fk", "twotube", "--joints", "0,0,0.025,-0.02", "--force", "0,100,0")
    out = run(*args, "--json")
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert data["status"] == "overstrained" and data["overstrained"] is True and data["max_strain"] > 0.08
    assert data["load_fraction"] < 1.0 and data["converged"] is False  # the continuation stopped there
    text = run(*args)
    assert text.returncode == 1 and "OVERSTRAINED: the load strains outer beyond the 8 %" in text.stdout


def test_an_absurd_load_ends_within_the_step_budget():
    """fk --force 50,50,50 on niti6 ran 124 s: the solve's steps are bounded, not only its passes."""
    out = run("fk", "niti6", "--joints", "0,0,0,-0.16,-0.2,-0.25", "--force", "50,50,50", "--json")
    assert out.returncode == 1, out.stderr
    data = json.loads(out.stdout)
    assert data["converged"] is False and data["load_fraction"] < 1.0
    robot = ctrkit.load_robot("niti6")
    from ctrkit import _core

    solver = _core.LoadedForwardKinematics(robot.core, _core.LoadedFKSettings())
    res = solver.solve(robot.home(), np.array([50.0, 50.0, 50.0]), np.zeros(3))
    assert res["steps"] <= _core.LoadedFKSettings().max_steps + 1e6  # the budget and the last pass
