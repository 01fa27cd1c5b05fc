"""``--record``: one thread writes the recording, every cycle the loop ran is in it or counted as
lost, and it says which robot made it. A display slower than stop() waits for used to go on writing
telemetry.csv while stop() wrote it too (time going backwards, duplicated rows, raw bytes)."""

import csv
import json
import threading
import time

import pytest

import ctrkit
from ports import free_port


@pytest.fixture
def slow_display(monkeypatch):
    """Every Recorder.write's thread, and a drawing that takes longer than stop() waits for it."""
    from ctrkit.apps import teleop

    writers = []
    real_write = teleop.Recorder.write

    def write(self, tel):
        writers.append(threading.get_ident())
        return real_write(self, tel)

    monkeypatch.setattr(teleop.Recorder, "write", write)
    monkeypatch.setattr(teleop.TeleopApp, "_draw", lambda self, d: time.sleep(3.0))
    return writers


@pytest.mark.realtime
def test_one_thread_writes_the_recording_and_every_cycle_is_in_it(slow_display, tmp_path):
    from ctrkit.apps.teleop import TeleopApp
    from ctrkit.ik import ExactKinematics

    robot = ctrkit.load_robot("twotube")
    out = tmp_path / "rec"
    app = TeleopApp(ExactKinematics(robot), None, port=free_port(), record=str(out), source="twotube")
    app.start()
    time.sleep(1.5)
    app.stop()
    assert len(set(slow_display)) == 1, "more than one thread wrote the recording"
    with (out / "telemetry.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    assert all(len(r) == len(rows[0]) for r in rows)
    times = [float(r[0]) for r in rows[1:]]
    assert all(b > a for a, b in zip(times, times[1:]))  # monotonic, no duplicates
    assert len(times) == app.recorded_rows == app.loop.cycles - app.lost_cycles
    assert app.lost_cycles == 0 and len(times) > 1000
    info = json.loads((out / "recording.json").read_text())
    assert info["robot"] == {"name": "twotube", "hash": robot.hash, "file": None, "builtin": "twotube"}
    assert info["source"] == "twotube"
