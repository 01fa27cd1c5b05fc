"""The command line, as a user runs it (subprocess) and in-process."""

import json
import math
import subprocess
import sys

import pytest

from ctrkit.cli.main import main


def strict_json(text):
    """json.loads that refuses NaN and Infinity (Python's accepts them; JSON has none)."""
    def refuse(name):
        raise ValueError(f"invalid JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def run(*args):
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True)


def test_fk_json_prints_the_tip():
    out = run("fk", "dupont2010", "--joints", "0,0,0,0,-0.018", "--json")
    assert out.returncode == 0, out.stderr
    data = strict_json(out.stdout)
    assert set(data) == {"position", "tangent", "rotation", "converged", "iterations", "stable", "stability",
                         "status", "stable_branches"}
    assert data["converged"] is True and isinstance(data["iterations"], int)
    # Aligned tubes: no torsional coupling, the measure is exactly 1 (docs/stability.md).
    assert data["stable"] is True and data["status"] == "stable" and data["stable_branches"] == 1
    assert data["stability"] == pytest.approx(1.0, abs=1e-12)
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
    assert names == ["dupont2010", "niti4", "niti6", "twotube"]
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
        (["ik", "dupont2010", "--ik", "exact", "--position", "88,0,0", "--tangent", "0,0,1"],
         "dupont2010 reaches at most 0.275 m (positions are in metres)"),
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


@pytest.mark.parametrize("module", ["ctrkit", "ctrkit.cli"])
def test_python_dash_m_is_the_ctrkit_command(module):
    res = subprocess.run([sys.executable, "-m", module, "robots"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "dupont2010" in res.stdout


def test_robot_file_path_works(tmp_path):
    from importlib import resources

    text = (resources.files("ctrkit") / "robots" / "twotube.yaml").read_text()
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    assert main(["fk", str(path), "--joints", "0,0,0,0", "--json"]) == 0


@pytest.mark.realtime
def test_demo_runs_the_bead_task_and_writes_its_report(tmp_path, model_file):
    """The README's main job: all nine beads within 1 mm and 5 degrees on the exact model, and
    within the issue's goal, 0.3 mm and 0.5 degrees (the operator dwells until the slave settles)."""
    out = run("demo", "--model", str(model_file), "--output", str(tmp_path / "report"))
    assert out.returncode == 0, out.stdout + out.stderr
    report = tmp_path / "report"
    assert (report / "tip_path.png").stat().st_size > 10000
    summary = json.loads((report / "summary.json").read_text())
    assert len(summary["beads"]) == 9
    for b in summary["beads"]:
        assert set(b) >= {"position_error_mm", "angle_error_deg", "time_s"}
        assert b["position_error_mm"] <= 0.3 and b["angle_error_deg"] <= 0.5, summary["beads"]
    loop = summary["loop"]
    assert set(loop) >= {"cycles", "lateness_median_us", "lateness_p99_us", "lateness_max_us", "deadline_misses",
                         "sched_fifo", "ik_budget_exceeded"}
    assert loop["cycles"] > 20000 and loop["telemetry_dropped"] == 0
    lines = (report / "telemetry.csv").read_text().splitlines()
    assert lines[0].startswith("time_s,") and len(lines) == loop["cycles"] + 1
    master = (report / "master.csv").read_text().splitlines()
    assert master[0] == "time_s,x,y,z,tx,ty,tz" and len(master) > 20000  # a replayable recording


@pytest.mark.realtime
def test_replay_plays_a_recorded_trajectory_through_the_loop(tmp_path, model_file, default_fit):
    import numpy as np

    q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])
    out = default_fit.model.evaluate(q0)
    p0, t0 = out.position[0], out.tangent[0]
    rows = ["time_s,x,y,z,tx,ty,tz"]
    for k in range(101):
        t = k * 0.01
        rows.append(",".join(f"{v:.9f}" for v in (t, p0[0] + 0.001 * math.sin(2 * math.pi * t), p0[1], p0[2], *t0)))
    path = tmp_path / "master.csv"
    path.write_text("\n".join(rows) + "\n")
    res = run("replay", str(path), "--robot", str(model_file), "--seed", "0,1.5,2.5,0.02,-0.05",
              "--output", str(tmp_path / "r"), "--json")
    assert res.returncode == 0, res.stderr
    data = strict_json(res.stdout)
    assert data["cycles"] >= 990 and data["tracking_error_max_mm"] < 0.5
    assert (tmp_path / "r" / "telemetry.csv").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("nope\n")
    res = run("replay", str(bad), "--robot", str(model_file))
    assert res.returncode == 2 and "first line must be" in res.stderr


def test_an_internal_bug_exits_1_not_2_and_debug_shows_the_traceback(monkeypatch, capsys):
    from ctrkit.cli import robots

    def broken(args):
        raise ValueError("a bug, not the user's input")

    monkeypatch.setattr(robots, "run", broken)
    assert main(["robots"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("ctrkit: internal error: ValueError: a bug") and len(err.strip().split("\n")) == 1
    assert main(["robots", "--debug"]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and err.strip().split("\n")[-1].startswith("ctrkit: internal")


def test_usage_errors_exit_2():
    out = run("fk")
    assert out.returncode == 2 and out.stderr.strip().split("\n")[-1].startswith("ctrkit fk: error: ")
    out = run("nocommand")
    assert out.returncode == 2 and "invalid choice" in out.stderr


@pytest.mark.parametrize("samples", ["99999999999", "5", "-1"])
def test_plot_fit_refuses_absurd_sample_counts_before_any_work(samples, tmp_path):
    out = run("plot-fit", str(tmp_path / "missing.ctrkmodel"), "-o", str(tmp_path / "x.png"), "--samples", samples)
    assert out.returncode == 2
    assert out.stderr.strip() == f"ctrkit: error: --samples must be in [10, 100000], got {int(samples)}"


@pytest.mark.parametrize("address, message", [
    ("nonsense", "--udp-address: not an IPv4 address: 'nonsense'"),
    ("10.1.2.3", "--udp-address 10.1.2.3 is off the loopback: add --allow-remote to listen there"),
])
def test_teleop_refuses_bad_udp_addresses(address, message):
    out = run("teleop", "dupont2010", "--udp-port", "0", "--udp-address", address)
    assert out.returncode == 2 and out.stderr.strip() == f"ctrkit: error: {message}"


def test_json_output_is_always_valid_json():
    from ctrkit.io.json_text import dumps

    text = dumps({"a": float("inf"), "b": [float("nan"), 1.5], "c": __import__("numpy").float64("-inf")})
    assert strict_json(text) == {"a": None, "b": [None, 1.5], "c": None}


@pytest.mark.parametrize("command", ["demo", "teleop"])
def test_the_first_run_on_a_robot_file_shows_the_bead_scene_layouts_progress(tmp_path, command):
    """The first demo or teleop on a robot file lays out its bead scene: a minute of silence
    on lab3. With stderr not a terminal, a line every CTRKIT_PROGRESS_SECONDS names the step;
    stopped once the layout reaches its last step (the rest of the run is not this test's)."""
    import os
    import re
    from importlib import resources

    text = (resources.files("ctrkit") / "robots" / "dupont2010.yaml").read_text()
    (tmp_path / "copy.yaml").write_text(text.replace("name: dupont2010", "name: dupont_copy", 1))
    from ports import free_port

    port = free_port()
    extra = ["--output", str(tmp_path / "report")] if command == "demo" else ["--port", str(port), "--duration", "1"]
    env = dict(os.environ, CTRKIT_CACHE=str(tmp_path / "cache"), CTRKIT_PROGRESS_SECONDS="0.01")
    lines = _progress_lines([command, str(tmp_path / "copy.yaml"), "--ik", "exact", *extra], env,
                            "ctrkit: bead scene", "planning the visits")
    pattern = r"ctrkit: bead scene dupont_copy: (sampling poses|placing dice|planning the visits) +\d+ % \(\d+ s\)"
    assert lines and all(re.fullmatch(pattern, line) for line in lines), lines
    steps = [re.fullmatch(pattern, line).group(1) for line in lines]
    assert steps[0] == "sampling poses" and steps[-1] == "planning the visits", steps


def _progress_lines(args, env, prefix, last, seconds=120):
    """The progress lines starting with ``prefix`` of a CLI run, read until one holds ``last``
    (the run is then stopped: the rest of it is not the caller's)."""
    import threading

    proc = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env)
    timer = threading.Timer(seconds, proc.kill)  # a step that never reports ends the test, not the suite
    timer.start()
    lines = []
    try:
        for line in proc.stderr:
            if line.startswith(prefix):
                lines.append(line.rstrip("\n"))
                if last in line:
                    break
    finally:
        timer.cancel()
        proc.kill()
        proc.wait()
        proc.stderr.close()
    return lines


def test_the_demo_shows_the_progress_of_its_planning_and_of_its_run(tmp_path):
    """After any layout the demo plans the visits (about a second a bead) and then runs the loop:
    both report, the planning first."""
    import os
    import re

    env = dict(os.environ, CTRKIT_CACHE=str(tmp_path / "cache"), CTRKIT_PROGRESS_SECONDS="0.01")
    lines = _progress_lines(["demo", "dupont2010", "--ik", "exact", "--output", str(tmp_path / "report")], env,
                            "ctrkit: demo dupont2010:", "bead task")
    pattern = r"ctrkit: demo dupont2010: (planning the visits|bead task, 1 kHz loop) +\d+ % \(\d+ s\)"
    assert lines and all(re.fullmatch(pattern, line) for line in lines), lines
    steps = [re.fullmatch(pattern, line).group(1) for line in lines]
    assert steps[0] == "planning the visits" and steps[-1] == "bead task, 1 kHz loop", steps
