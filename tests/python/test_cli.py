"""The command line, as a user runs it (subprocess) and in-process."""

import json
import math
import subprocess
import sys

import pytest

from ctrkit.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)


def test_fk_json_prints_the_tip():
    out = run("fk", "dupont2010", "--joints", "0,0,0,0,-0.018", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"position", "tangent", "rotation", "converged", "iterations"}
    assert data["converged"] is True and isinstance(data["iterations"], int)
    assert len(data["rotation"]) == 3 and all(len(r) == 3 for r in data["rotation"])
    assert abs(data["position"][1]) < 1e-15
    assert math.degrees(math.acos(data["tangent"][2])) == pytest.approx(126, abs=0.5)
    # The tangent is the rotation's third column.
    assert [r[2] for r in data["rotation"]] == data["tangent"]


def test_fk_human_readable_and_negative_first_joint():
    out = run("fk", "dupont2010", "--joints", "-0.5,1,2,0.01,-0.05")
    assert out.returncode == 0, out.stderr
    assert "tip position (mm)" in out.stdout and "converged" in out.stdout


def test_robots_lists_the_builtins():
    out = run("robots", "--json")
    names = [r["name"] for r in json.loads(out.stdout)]
    assert names == ["dupont2010", "niti4", "twotube"]
    assert "dupont2010" in run("robots").stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["fk", "nope", "--joints", "0"], "unknown robot 'nope'"),
        (["fk", "dupont2010", "--joints", "0,0,0"], "dupont2010 has 5 joints"),
        (["fk", "dupont2010", "--joints", "0,0,x,0,-0.02"], "'x' is not a number"),
        (["fk", "dupont2010", "--joints", "0,0,nan,0,-0.02"], "not a finite number"),
        (["fk", "dupont2010", "--joints", "0,0,0,0,-0.5"], "outside its limits"),
        (["fk", "dupont2010", "--joints", "0,0,0,0,1e400"], "not a finite number"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, message):
    out = run(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ctrkit: error: ") and message in lines[0], out.stderr
    assert out.stdout == ""


def test_bad_robot_file_exits_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tubes:\n  - sections:\n      - {length: -1, EI: 1}\n")
    out = run("fk", str(bad), "--joints", "0")
    assert out.returncode == 2
    assert out.stderr.strip() == f"ctrkit: error: {bad}: tube 1, section 1 length: must be > 0, got -1"


def test_robot_file_path_works(tmp_path):
    from importlib import resources

    text = (resources.files("ctrkit") / "robots" / "twotube.yaml").read_text()
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    assert main(["fk", str(path), "--joints", "0,0,0,0", "--json"]) == 0


def test_demo_writes_its_report(tmp_path, capsys):
    assert main(["demo", "--output", str(tmp_path / "report")]) == 0
    assert (tmp_path / "report" / "shapes.png").stat().st_size > 1000
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert summary["all_converged"] is True
