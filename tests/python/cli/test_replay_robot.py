"""A recording says which robot made it (recording.json) and replay uses it: ``ctrkit replay
session/master.csv`` replayed a lab robot's session on dupont2010 (RMS 132 mm, exit 0). A robot given
with --robot that is not the recording's is refused, exit 2."""

import json

import numpy as np
import pytest

import ctrkit
from ctrkit.cli.main import main
from ctrkit.io.recording_file import read_recording_info, write_recording_info


def _session(tmp_path, robot, source):
    """A short recording on `robot`: its model tip held for 0.3 s."""
    out = tmp_path / "session"
    out.mkdir()
    res = robot.fk(robot.home())
    p, t = res.position, res.tangent
    rows = ["time_s,x,y,z,tx,ty,tz"] + [f"{k * 0.1:.1f},{p[0]},{p[1]},{p[2]},{t[0]},{t[1]},{t[2]}" for k in range(4)]
    (out / "master.csv").write_text("\n".join(rows) + "\n")
    write_recording_info(out, robot, source)
    return out / "master.csv"


def _status(capsys, *args):
    status = main(list(args))
    return status, capsys.readouterr()


@pytest.mark.realtime
def test_replay_takes_the_recorded_robot_and_refuses_another(tmp_path, capsys):
    twotube = ctrkit.load_robot("twotube")
    master = _session(tmp_path, twotube, "twotube")
    info = read_recording_info(master)
    assert (info.robot_name, info.robot_hash, info.builtin) == ("twotube", twotube.hash, "twotube")
    status, out = _status(capsys, "replay", str(master), "--ik", "exact", "--output", str(tmp_path / "r"), "--json")
    assert status == 0, out.err
    assert json.loads(out.out)["tracking_error_rms_mm"] < 5
    status, out = _status(capsys, "replay", str(master), "--robot", "dupont2010", "--ik", "exact",
                          "--output", str(tmp_path / "r2"))
    assert status == 2
    assert (f"{master}: recorded on robot 'twotube' (hash {twotube.hash[:12]}), not on 'dupont2010'" in out.err
            and "--robot dupont2010" in out.err), out.err
    status, out = _status(capsys, "replay", str(master), "--robot", "twotube", "--ik", "exact",
                          "--output", str(tmp_path / "r3"))
    assert status == 0, out.err


def test_a_csv_without_its_robot_needs_robot(tmp_path, capsys):
    bare = tmp_path / "bare.csv"
    bare.write_text("time_s,x,y,z,tx,ty,tz\n0,0,0,0.1,0,0,1\n0.1,0,0,0.1,0,0,1\n")
    status, out = _status(capsys, "replay", str(bare), "--ik", "exact")
    assert status == 2 and "no recording.json beside it says which robot made it: give --robot" in out.err


def test_a_robot_file_changed_since_the_recording_is_refused(tmp_path, capsys):
    from pathlib import Path

    lab3 = Path(__file__).resolve().parents[3] / "examples" / "my_robot" / "lab3.yaml"
    mine = tmp_path / "lab3.yaml"
    mine.write_text(lab3.read_text())
    robot = ctrkit.load_robot(mine)
    master = _session(tmp_path, robot, str(mine))
    assert read_recording_info(master).robot_file == str(mine.resolve())
    mine.write_text(lab3.read_text().replace("0.", "0.0", 1) if "0." in lab3.read_text() else "")
    status, out = _status(capsys, "replay", str(master), "--ik", "exact", "--output", str(tmp_path / "r"))
    assert status == 2, out.err
    assert "recorded on robot 'lab3'" in out.err or "the recording's robot" in out.err, out.err
