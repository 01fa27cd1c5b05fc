"""``ctrkit calibrate ROBOT DATA.csv -o CALIBRATED.yaml``, as a user runs it."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import ctrkit
from ctrkit.calibration import synthetic_measurements
from ctrkit.io.measurement_file import write_measurements


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True,
                          cwd=cwd)


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    robot = ctrkit.load_robot("dupont2010")
    rng = np.random.default_rng(5)
    truth = {"tube3.section2.curvature": 30.0, "tube2.section2.EI_ratio": 1.7}
    data = synthetic_measurements(robot, robot.random_joints(80, rng), truth=truth,
                                  position_noise=0.05e-3, angle_noise=math.radians(0.05), rng=rng)
    path = tmp_path_factory.mktemp("cal") / "measured.csv"
    write_measurements(path, robot.joint_names, data)
    return path


def test_calibrate_json_file_and_plot(measured, tmp_path):
    out, plot = tmp_path / "calibrated.yaml", tmp_path / "residuals.png"
    res = run("calibrate", "dupont2010", str(measured), "-o", str(out), "--json", "--plot", str(plot))
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert {"parameters", "rms_position_before_mm", "rms_position_after_mm"} <= set(data)
    names = [p["name"] for p in data["parameters"]]
    assert "tube3.section2.curvature" in names and "tube2.section1.EI_ratio" in names
    for p in data["parameters"]:
        assert {"name", "before", "after", "std"} <= set(p)
    est = {p["name"]: p for p in data["parameters"]}
    assert abs(est["tube3.section2.curvature"]["after"] - 30.0) < 4 * est["tube3.section2.curvature"]["std"]
    assert data["rms_position_after_mm"] < 0.11 < data["rms_position_before_mm"]
    robot = ctrkit.load_robot(out)  # it loads everywhere robots load
    assert robot.name == "dupont2010" and robot.core.description.relative_stiffness
    assert robot.fk(robot.home()).converged
    assert plot.stat().st_size > 10_000 and plot.read_bytes()[:4] == b"\x89PNG"


def test_calibrate_human_readable_with_chosen_parameters(measured, tmp_path):
    res = run("calibrate", "dupont2010", str(measured), "-o", str(tmp_path / "c.yaml"),
              "--parameters", "curvature,torsion")
    assert res.returncode == 0, res.stderr
    assert "torsion_scale" in res.stdout and "EI_ratio" not in res.stdout
    assert "rms tip position" in res.stdout


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--parameters", "stifness"], "unknown calibration parameter 'stifness'"),
        (["--position-sigma", "0"], "--position-sigma must be"),
        (["-o", "out.txt"], "YAML file"),
    ],
)
def test_bad_options_exit_2(measured, tmp_path, extra, message):
    args = ["calibrate", "dupont2010", str(measured), "-o", str(tmp_path / "c.yaml"), *extra]
    res = run(*args, cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr


def test_bad_data_exits_2_naming_the_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("theta1,theta2,theta3,l1,x,y,z\n0,0,0,0,0,0,0.1\n")
    res = run("calibrate", "dupont2010", str(bad), "-o", str(tmp_path / "c.yaml"))
    assert res.returncode == 2
    assert str(bad) in res.stderr and "missing column(s) l3" in res.stderr
    assert not (tmp_path / "c.yaml").exists()
