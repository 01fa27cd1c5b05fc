"""``ctrkit teleop`` as a user runs it: a clear error for an address it cannot
listen on (issue 9 defect 10: a traceback before), and ``--record`` streamed to disk and complete
after SIGTERM (defect 8: it grew in memory and SIGTERM lost everything)."""

import csv
import signal
import subprocess
import sys
import time

import pytest

from ctrkit.control import from_csv
from ports import free_port


def test_an_unroutable_udp_address_is_a_clear_error(model_file):
    res = subprocess.run([sys.executable, "-m", "ctrkit.cli", "teleop", str(model_file), "--port", str(free_port()),
                          "--udp-port", "0", "--udp-address", "10.255.255.1", "--allow-remote"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 1, res.stderr  # the machine cannot listen there (not a malformed option): status 1
    assert "Traceback" not in res.stderr
    assert "10.255.255.1" in res.stderr and "cannot bind" in res.stderr


@pytest.mark.realtime
def test_record_streams_to_disk_and_is_complete_after_sigterm(model_file, tmp_path):
    out = tmp_path / "rec"
    proc = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", "teleop", str(model_file), "--port",
                             str(free_port()), "--record", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        before = []
        for _ in range(50):  # our line comes once the loop and the viewer run
            line = proc.stdout.readline()
            if "ctrkit teleop: open" in line or not line:
                break
            before.append(line)
        assert "open http://127.0.0.1:" in line and "token=" in line, line + proc.stderr.read()
        # No other URL: viser's own banner (http://127.0.0.1:PORT, without the token,
        # a page the viewer refuses) was printed before ours.
        assert not any("http" in b for b in before), before
        time.sleep(3.0)
        rows_running = sum(1 for _ in (out / "telemetry.csv").open()) - 1
        assert rows_running > 100  # on disk while it runs, not held in memory
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    with (out / "telemetry.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    assert len(rows) - 1 > rows_running
    assert all(len(r) == len(rows[0]) for r in rows)  # every row whole, the last too
    cycles = [float(r[0]) for r in rows[1:]]
    assert all(b > a for a, b in zip(cycles, cycles[1:]))  # nothing lost in between, in order
    traj = from_csv(out / "master.csv")  # the commands are replayable
    assert traj.duration > 1.0


@pytest.mark.realtime
def test_a_headless_run_on_a_robot_file_stops_after_duration_with_a_recording(tmp_path):
    """A new user's robot file (examples/my_robot), the exact IK, a scene file, no browser:
    ``--duration`` stops it as SIGTERM does (exit 0), the recording whole, its columns the
    robot's own joint names."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    out = tmp_path / "rec"
    res = subprocess.run([sys.executable, "-m", "ctrkit.cli", "teleop", str(root / "examples/my_robot/lab3.yaml"),
                          "--ik", "exact", "--scene", str(root / "examples/my_robot/lab3_scene.yaml"),
                          "--port", str(free_port()), "--duration", "2", "--record", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "stops after 2 s" in res.stdout and "token=" in res.stdout
    with (out / "telemetry.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    assert [c for c in rows[0] if c.startswith("q_")] == ["q_theta1", "q_theta2", "q_theta3", "q_l2", "q_l3"]
    assert len(rows) - 1 > 500 and all(len(r) == len(rows[0]) for r in rows)
    # With no browser to read, the session's summary is printed when it stops: the cycle count
    # is the recording's.
    summary = [line for line in res.stdout.splitlines() if line.startswith("ctrkit teleop: session ")]
    assert len(summary) == 1, res.stdout
    assert f" {len(rows) - 1} cycles; lateness median " in summary[0] and "safety flags: " in summary[0], summary


def test_duration_and_scene_are_checked(tmp_path):
    for extra, word in ((["--duration", "0"], "--duration"), (["--duration", "nan"], "--duration"),
                        (["--scene", str(tmp_path / "missing.yaml")], "missing.yaml")):
        res = subprocess.run([sys.executable, "-m", "ctrkit.cli", "teleop", "dupont2010", "--ik", "exact",
                              "--port", str(free_port()), *extra], capture_output=True, text=True, timeout=120)
        assert res.returncode == 2 and word in res.stderr and "Traceback" not in res.stderr, res.stderr
