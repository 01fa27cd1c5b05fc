"""The loop driving an external plant: the example actuator driver
(examples/actuator_driver/emulate_motors.py) in another process, over the
actuator protocol (docs/actuator-protocol.md). End to end with ``ctrkit demo
--plant external``; and the driver killed mid-run: the loop holds within the
plant timeout and flags plant_lost."""

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ctrkit import _core
from ctrkit.control import ExternalActuators, Loop, sinusoid

pytestmark = pytest.mark.realtime  # every test here runs the loop on a driver over UDP, in real time

DRIVER = Path(__file__).parents[3] / "examples" / "actuator_driver" / "emulate_motors.py"
Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])
LOST = _core.SAFETY_FLAGS["plant_lost"]


def _driver(loop, *extra):
    return subprocess.Popen([sys.executable, str(DRIVER), "--port", str(loop.port), "--secret", f"{loop.secret:x}",
                             *extra], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _demo(model_file, tmp_path, *extra, scene=None):
    """`ctrkit demo --plant external` (on `scene`, default the shipped one), and the driver
    started as its `driver: ` line says, with `extra` arguments."""
    # A longer silence than the default before the driver counts as lost: a loaded test machine
    # can stall a process for tens of ms, and these tests are about the other checks (the loss
    # itself: test_killing_the_driver_holds_and_flags_within_the_plant_timeout).
    demo = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", "demo", "--model", str(model_file), "--plant",
                             "external", "--driver-timeout", "0.5", "--output", str(tmp_path / "report"),
                             *(["--scene", str(scene)] if scene else [])],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "COLUMNS": "400"})
    lines = []
    for line in demo.stdout:
        lines.append(line)
        if line.startswith("driver: "):
            break
    else:
        raise AssertionError("no 'driver: ' line: " + "".join(lines) + demo.stderr.read())
    driver = subprocess.Popen(shlex.split(line[len("driver: "):]) + list(extra), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    try:
        out, err = demo.communicate(timeout=300)
    finally:
        driver.send_signal(signal.SIGINT)
        driver.wait(timeout=30)
    return demo.returncode, "".join(lines) + out, err


def test_demo_on_an_external_driver_touches_every_bead(model_file, tmp_path):
    # The shipped scene's first die (three beads): the whole task runs in real time, and the
    # nine beads on the simulated plant are the CLI test's.
    import yaml
    from importlib import resources

    scene = yaml.safe_load((resources.files("ctrkit") / "scenes" / "beads_dupont2010.yaml").read_text())
    scene["dice"] = scene["dice"][:1]
    path = tmp_path / "one_die.yaml"
    path.write_text(yaml.safe_dump(scene))
    code, out, err = _demo(model_file, tmp_path, scene=path)
    assert code == 0, out + err  # all beads within 1 mm and 5 deg, as on the simulated plant
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    worst = max(b["position_error_mm"] for b in summary["beads"])
    print(f"external plant: worst bead {worst:.3f} mm, tracking RMS {summary['tracking_error_rms_mm']:.3f} mm")
    assert len(summary["beads"]) == 3 and worst <= 1.0 and summary["faults"] == []


@pytest.mark.parametrize("lie, flag", [("limits", "joint_range"), ("stuck", "following_error"),
                                       ("velocity", "velocity")])
def test_a_lying_driver_stops_the_demo_naming_the_flag(model_file, tmp_path, lie, flag):
    code, out, err = _demo(model_file, tmp_path, "--misbehave", lie)
    assert code == 1, out + err
    # One fault line a flag, the first fault first: a driver that jumps out of its limits
    # may contradict its own velocities in the same cycle, so a second flag can follow.
    faults = [line for line in out.splitlines() if line.startswith("fault: ")]
    assert faults and faults[0].startswith(f"fault: {flag} "), out
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert summary["faults"][0]["flag"] == flag
    assert summary["faults"][0]["first_time_s"] > 0.9  # the driver lies from 1 s after its first command


def test_a_stranger_cannot_take_the_session(default_fit):
    """Without the run's secret a process is refused at start; the loop starts where the real driver is."""
    model = default_fit.model
    loop = Loop(model, actuators=ExternalActuators(lost_after_s=0.02))
    q_stranger = Q0 + np.array([0.5, 0, 0, 0, 0])
    stranger = subprocess.Popen([sys.executable, str(DRIVER), "--port", str(loop.port), "--secret",
                                 f"{loop.secret ^ 1:x}", "--joints", ",".join(str(v) for v in q_stranger)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    driver = _driver(loop, "--joints", ",".join(str(v) for v in Q0))
    try:
        loop.start(Q0, 30.0)
        time.sleep(0.2)
    finally:
        loop.stop()
        for p in (stranger, driver):
            p.kill()
            p.wait(timeout=10)
    d = loop.drain()
    assert np.abs(d["q_measured"][0] - Q0).max() < 1e-3
    assert loop.driver_stats().unauthenticated > 0


def test_killing_the_driver_holds_and_flags_within_the_plant_timeout(default_fit):
    model = default_fit.model
    loop = Loop(model, actuators=ExternalActuators(lost_after_s=0.02))
    driver = _driver(loop, "--joints", ",".join(str(v) for v in Q0))
    out = model.evaluate(Q0)
    loop.set_trajectory(sinusoid(out.position[0], out.tangent[0], [1.0, 0, 0], 0.002, 1.0, 30.0))
    chunks = []
    try:
        loop.start(Q0, 30.0)
        time.sleep(1.5)
        driver.kill()  # SIGKILL: no goodbye
        driver.wait(timeout=10)
        time.sleep(0.5)
        assert loop.running  # the loop holds; it does not die
        chunks.append(loop.drain())
        stats = loop.driver_stats()
    finally:
        loop.stop()
        if driver.poll() is None:
            driver.kill()
    d = np.concatenate(chunks)
    lost = (d["safety"] & LOST) != 0
    assert lost.any() and not lost[:500].any()
    first = int(np.argmax(lost))
    assert lost[first:].all()  # latched
    age = d["plant_age_s"][first]
    print(f"driver killed: flagged plant_lost {age * 1e3:.1f} ms after its last state packet; "
          f"accepted {stats.accepted}")
    assert age <= 0.02 + 2.5e-3 <= 0.05  # held within 50 ms of the last measurement
    held = d["q_desired"][first:]
    assert np.abs(held - held[0]).max() == 0.0  # the desired joints hold
    assert np.all(d["force"][first:] == 0.0)
    assert stats.lost == 1 and stats.accepted > 500
