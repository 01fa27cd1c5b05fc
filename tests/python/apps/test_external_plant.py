"""The loop driving an external plant: the example actuator driver
(examples/actuator_driver/emulate_motors.py) in another process, over the
actuator protocol (docs/actuator-protocol.md). End to end with ``ctrkit demo
--plant external``; and the driver killed mid-run: the loop holds within the
plant timeout and flags plant_lost."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ctrkit import _core
from ctrkit.io.plant_file import load_plant

DRIVER = Path(__file__).parents[3] / "examples" / "actuator_driver" / "emulate_motors.py"
Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])
LOST = _core.SAFETY_FLAGS["plant_lost"]


def _free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _driver(port, *extra):
    return subprocess.Popen([sys.executable, str(DRIVER), "--port", str(port), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_demo_on_an_external_driver_touches_every_bead(model_file, tmp_path):
    port = _free_udp_port()
    demo = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", "demo", "--model", str(model_file), "--plant",
                             "external", "--actuator-port", str(port), "--output", str(tmp_path / "report")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "COLUMNS": "200"})
    time.sleep(1.0)
    driver = _driver(port)
    try:
        out, err = demo.communicate(timeout=300)
    finally:
        driver.send_signal(signal.SIGINT)
        driver.wait(timeout=30)
    assert demo.returncode == 0, out + err  # all beads within 1 mm and 5 deg, as on the simulated plant
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    worst = max(b["position_error_mm"] for b in summary["beads"])
    print(f"external plant: worst bead {worst:.3f} mm, tracking RMS {summary['tracking_error_rms_mm']:.3f} mm")
    assert len(summary["beads"]) == 9 and worst <= 1.0


def test_killing_the_driver_holds_and_flags_within_the_plant_timeout(default_fit):
    model = default_fit.model
    settings = _core.LoopSettings()
    loop = _core.ControlLoop.with_external_plant(model.core, settings, load_plant(), "127.0.0.1", 0)
    driver = _driver(loop.plant_port, "--joints", ",".join(str(v) for v in Q0))
    out = model.evaluate(Q0)
    loop.set_sinusoid(out.position[0], out.tangent[0], np.array([1.0, 0, 0]), 0.002, 1.0, 30.0)
    chunks = []
    try:
        loop.start(model.core, Q0, 30.0)
        time.sleep(1.5)
        driver.kill()  # SIGKILL: no goodbye
        driver.wait(timeout=10)
        time.sleep(0.5)
        assert loop.running  # the loop holds; it does not die
        chunks.append(loop.drain(model.core))
        stats = loop.external_stats()
    finally:
        loop.stop()
        if driver.poll() is None:
            driver.kill()
    d = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    lost = (d["safety"] & LOST) != 0
    assert lost.any() and not lost[:500].any()
    first = int(np.argmax(lost))
    assert lost[first:].all()  # latched
    age = d["plant_age_s"][first]
    print(f"driver killed: flagged plant_lost {age * 1e3:.1f} ms after its last state packet; stats {stats}")
    assert age <= settings.plant_timeout_s + 2.5e-3 <= 0.05  # held within 50 ms of the last measurement
    held = d["q_desired"][first:]
    assert np.abs(held - held[0]).max() == 0.0  # the desired joints hold
    assert np.all(d["force"][first:] == 0.0)
    assert stats["lost"] == 1 and stats["accepted"] > 500
