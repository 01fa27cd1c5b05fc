"""ctrkit fit / eval / plot-fit, as a user runs them."""

import json
import os
import re
import subprocess
import sys

import pytest

KEYS = {"position_mean_mm", "position_max_mm", "angle_mean_deg", "angle_max_deg"}


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_fit_paper_json_writes_its_own_file_readable_by_the_group(tmp_path):
    out = run("fit", "dupont2010", "--paper", "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["coefficients"] == 125 and isinstance(data["seconds"], float)
    assert data["translation_basis"] == "fourier" and data["translation_bases"] == ["fourier"]
    assert set(data["midpoint"]) == KEYS and set(data["random"]) == KEYS
    assert data["file"] == "dupont2010-paper.ctrkmodel"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dupont2010-paper.ctrkmodel"]  # not the default's name
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / data["file"]).stat().st_mode & 0o777 == 0o666 & ~umask  # 0644 under umask 022


def test_eval_and_plot_fit(model_file, tmp_path):
    out = run("eval", str(model_file), "--joints", "0.3,1,2.5,0.01,-0.05", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"position", "tangent"}
    human = run("eval", str(model_file), "--joints", "-0.3,1,2.5,0.01,-0.05")
    assert "exact model differs by" in human.stdout
    png = tmp_path / "fit.png"
    out = run("plot-fit", str(model_file), "-o", str(png), "--samples", "100")
    assert out.returncode == 0, out.stderr
    assert png.stat().st_size > 10000


@pytest.mark.parametrize("args, message", [
    (["fit", "dupont2010", "--order", "2"], "spline basis takes 2 angle orders"),
    (["fit", "dupont2010", "--basis", "fourier"], "needs --order"),
    (["fit", "dupont2010", "--order", "2,x"], "'x' is not a whole number"),
    (["fit", "dupont2010", "--grid", "2"], "--grid must be in [4, 400]"),
    (["fit", "dupont2010", "--wavelength", "0.1"], "applies to the fourier basis only"),
    (["fit", "dupont2010", "--grid", "10", "--order", "2,2"], "misses the accuracy targets"),
    (["eval", "missing.ctrkmodel", "--joints", "0"], "cannot read"),
])
def test_fit_errors_exit_2(args, message, tmp_path):
    out = run(*args, cwd=tmp_path)
    assert out.returncode == 2, out.stdout
    lines = out.stderr.strip().splitlines()
    # One error line, after the progress lines a fit slower than 5 s prints.
    assert all(line.startswith("ctrkit: fit dupont2010: ") for line in lines[:-1]), out.stderr
    assert message in lines[-1], out.stderr
    assert not list(tmp_path.glob("*.ctrkmodel"))  # nothing written


def test_eval_rejects_bad_joints_and_bad_files(model_file, tmp_path):
    out = run("eval", str(model_file), "--joints", "0,0,0,0,-1")
    assert out.returncode == 2 and "outside its limits" in out.stderr
    bad = tmp_path / "bad.ctrkmodel"
    bad.write_bytes(model_file.read_bytes()[:1000])
    out = run("eval", str(bad), "--joints", "0,0,0,0,-0.02")
    assert out.returncode == 2 and "truncated" in out.stderr


def test_ik_json_and_errors(model_file):
    out = run("ik", str(model_file), "--position", "0.0356,0.0426,0.1888", "--tangent", "-0.1137,0.8077,0.5786",
              "--exact", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"joints", "position", "tangent", "position_error", "angle_error", "iterations", "evaluations",
                         "status", "ik"}
    assert data["ik"] == "model"
    assert data["status"] == "converged" and data["position_error"] < 1e-6
    far = run("ik", str(model_file), "--position", "0,0,-0.1", "--tangent", "0,0,1", "--json")  # behind the base
    assert far.returncode == 1 and json.loads(far.stdout)["status"] == "unreachable"
    for args, message in [(["--position", "0,0", "--tangent", "0,0,1"], "take 3 values"),
                          (["--position", "0,0,0.1", "--tangent", "0,0,0"], "must not be zero"),
                          (["--position", "0,0,nan", "--tangent", "0,0,1"], "not a finite number"),
                          (["--position", "0,0,0.1", "--tangent", "0,0,1", "--seed", "1,2"], "has 5 joints")]:
        bad = run("ik", str(model_file), *args)
        assert bad.returncode == 2 and message in bad.stderr, bad.stderr


def test_fit_with_stderr_not_a_terminal_prints_progress_lines(tmp_path):
    # A line every millisecond: this whole fit takes a few tenths of a second (its phases
    # a few milliseconds each), and a phase shorter than the interval prints nothing.
    env = dict(os.environ, CTRKIT_PROGRESS_SECONDS="0.001")
    out = subprocess.run([sys.executable, "-m", "ctrkit.cli", "fit", "twotube", "--grid", "16", "--order", "3",
                          "--no-enforce", "-o", "t.ctrkmodel"], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr
    lines = out.stderr.splitlines()
    assert lines and all(re.fullmatch(r"ctrkit: fit twotube: [a-z ]+ +\d+ % \(\d+ s\)", line) for line in lines), lines


def test_a_robot_file_without_a_stable_domain_is_refused_with_commands_that_work_as_printed(tmp_path):
    """It snaps at every translation: refused in seconds (exit 2, nothing written), and the
    suggested command names the file as given (`ctrkit stability snap.yaml`), which runs."""
    from conftest import snapper_yaml

    (tmp_path / "snap.yaml").write_text(snapper_yaml(-0.02))
    out = run("fit", "snap.yaml", "--grid", "12", cwd=tmp_path)
    assert out.returncode == 2 and not list(tmp_path.glob("*.ctrkmodel"))
    assert "no stable domain" in out.stderr and "--ik exact" in out.stderr
    suggested = re.search(r"`ctrkit (stability \S+)`", out.stderr)
    assert suggested and suggested.group(1) == "stability snap.yaml", out.stderr
    check = run(*suggested.group(1).split(), "--samples", "10", "--json", cwd=tmp_path)
    assert check.returncode == 0, check.stderr
    assert json.loads(check.stdout)["robot"] == "snapper2"
