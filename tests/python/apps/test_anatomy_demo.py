"""The bead task inside anatomy (``ctrkit demo ROBOT --scene SCENE`` with ``anatomy:``): the
shipped lumen phantom done clear, a bead it cannot touch clear named, the fitted model
refused; tools/make_phantom.py writes a scene the planner can do."""

import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ctrkit.io.scene_file import builtin_scene_path

ROOT = Path(__file__).resolve().parents[3]


def run(*args, cache, cwd=None):
    env = dict(os.environ, CTRKIT_CACHE=str(cache), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "ctrkit.cli", *args], capture_output=True, text=True, env=env, cwd=cwd)


@pytest.mark.realtime
def test_the_demo_inside_the_lumen_touches_its_bead_and_keeps_the_clearance(tmp_path):
    out = run("demo", "niti6", "--scene", "lumen_niti6", "--output", str(tmp_path / "report"), cache=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "the exact model's IK" in out.stdout  # --ik auto chose it for the anatomy
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    bead = summary["beads"][0]
    assert bead["position_error_mm"] < 0.3 and bead["angle_error_deg"] < 0.5
    an = summary["anatomy"]
    assert an["min_clearance_m"] >= an["margin_m"] == 3e-4 and an["clearance_holds"] == 0
    assert an["cycles_checked"] >= 200 and an["min_clearance_grid_m"] >= 3e-4
    # Every cycle's measured clearance is in telemetry.csv: none below the margin.
    with open(tmp_path / "report" / "telemetry.csv") as f:
        rows = list(csv.DictReader(f))
    values = [float(r["clearance_m"]) for r in rows if r["clearance_m"]]
    assert len(values) > 0.9 * len(rows) and min(values) >= 3e-4
    assert all(float(r["wall_force_x"]) == 0.0 for r in rows)  # never at the wall


def test_a_bead_no_clear_backbone_touches_is_named_and_the_fitted_model_refused(tmp_path):
    shipped = builtin_scene_path("lumen_niti6")
    shutil.copy(shipped.with_suffix(".stl"), tmp_path / "lumen_niti6.stl")
    scene = yaml.safe_load(shipped.read_text())
    far = dict(scene["dice"][0], center=[c + d for c, d in zip(scene["dice"][0]["center"], (0.03, 0.0, 0.0))])
    scene["dice"].append(far)  # 30 mm beside the lumen's end
    path = tmp_path / "two.yaml"
    path.write_text(yaml.safe_dump(scene))
    out = run("demo", "niti6", "--ik", "exact", "--scene", str(path), "--output", str(tmp_path / "r"), cache=tmp_path)
    # One error line; the planning before it may report its progress (every 5 s on a loaded machine).
    lines = [line for line in out.stderr.splitlines() if not re.match(r"ctrkit: .*\d+ % \(\d+ s\)$", line)]
    assert out.returncode == 2 and len(lines) == 1 and "bead 2" in lines[0], out.stderr
    out = run("demo", "niti6", "--ik", "model", "--scene", "lumen_niti6", "--output", str(tmp_path / "r"),
              cache=tmp_path)
    assert out.returncode == 2 and "needs the exact model's IK" in out.stderr
    assert not (tmp_path / "models").exists() and not any(tmp_path.glob("*.ctrkmodel"))  # no fit started


def test_make_phantom_writes_a_lumen_scene_the_planner_does(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "make_phantom.py"), "lumen-beads", "niti6", "-o",
                          str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "planned 1 beads inside the anatomy" in out.stdout
    scene = yaml.safe_load((tmp_path / "lumen_niti6.yaml").read_text())
    assert scene["anatomy"][0]["side"] == "inside" and (tmp_path / "lumen_niti6.stl").stat().st_size > 1000
    assert math.isclose(scene["clearance"], 3e-4)
    assert len(scene["dice"]) == 1 and scene["dice"][0]["beads"] == [0]
    # The shipped one is this generator's output for the same robot.
    shipped = yaml.safe_load(builtin_scene_path("lumen_niti6").read_text())
    assert np.allclose(shipped["dice"][0]["center"], scene["dice"][0]["center"], atol=1e-9)


@pytest.mark.realtime
def test_teleop_inside_the_lumen_pushed_into_the_wall_keeps_the_clearance_and_pushes_back(tmp_path):
    """A scripted network master pushes 6 mm sideways through the lumen's wall for 3 s:
    the recording's clearance (every cycle) stays above the margin, the tip is held at
    the wall (fixture) and the force fed back points against the push."""
    import socket
    import time

    from ports import free_port

    import ctrkit
    from ctrkit import _core
    from ctrkit.protocol.teleop import encode_pose, new_session

    robot = ctrkit.load_robot("niti6")
    home = robot.fk(robot.home())
    p0, t0 = np.asarray(home.position), np.asarray(home.tangent)
    side = np.cross(t0, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    udp = free_port(socket.SOCK_DGRAM)
    env = dict(os.environ, CTRKIT_CACHE=str(tmp_path), MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", "teleop", "niti6", "--scene", "lumen_niti6",
                             "--port", str(free_port()), "--udp-port", str(udp), "--record",
                             str(tmp_path / "rec"), "--duration", "6"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = ""
        while "ctrkit teleop: open" not in line:
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        session, start, seq = new_session(), time.monotonic(), 0
        while time.monotonic() - start < 4.5:
            t = time.monotonic() - start
            master = p0 + side * 0.006 * min(max(t - 0.5, 0.0), 1.0)
            seq += 1
            sock.sendto(encode_pose(seq, master, t0, session=session), ("127.0.0.1", udp))
            time.sleep(0.01)
        assert proc.wait(timeout=60) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "the exact model's IK" in proc.stderr.read()
    with open(tmp_path / "rec" / "telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    safety = np.array([int(r["safety"]) for r in rows])
    clear = np.array([float(r["clearance_m"]) for r in rows if r["clearance_m"]])
    assert len(clear) > 0.9 * len(rows) and clear.min() >= 3e-4
    assert np.count_nonzero(safety & _core.SAFETY_FLAGS["clearance"]) == 0
    pushed = np.array([float(r["time_s"]) > 2.0 and int(r["safety"]) & _core.SAFETY_FLAGS["fixture"] != 0
                       for r in rows])
    assert np.count_nonzero(pushed) > 500
    force = np.array([[float(r[f"force_{a}"]) for a in "xyz"] for r in rows])[pushed]
    wall = np.array([[float(r[f"wall_force_{a}"]) for a in "xyz"] for r in rows])[pushed]
    assert np.all(force @ side < 0) and np.median(np.linalg.norm(wall, axis=1)) > 0.2
    assert np.linalg.norm(force, axis=1).max() <= 3.0 + 1e-9
