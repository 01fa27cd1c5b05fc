"""CSV input files (trajectories for replay, measurements for calibration) read without trusting
them: regular files only, refused at once otherwise; size and row caps checked before anything is
parsed; binary data, absurd times and joints beyond the limits refused in one line (exit 2)."""

import os
import threading

import numpy as np
import pytest

from ctrkit.cli.main import main
from ctrkit.errors import InputError, TrajectoryFileError
from ctrkit.io import measurement_file, trajectory_file
from ctrkit.io.measurement_file import read_measurements
from ctrkit.io.trajectory_file import read_trajectory_csv

HEADER = "time_s,x,y,z,tx,ty,tz\n"
READERS = [(lambda p: read_trajectory_csv(p), "trajectory file"),
           (lambda p: read_measurements(p, ["theta1", "l1"]), "measurement file")]


def one_error_line(capsys, *args):
    status = main(list(args))
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("ctrkit: error: "), (status, err)
    return err[0]


@pytest.mark.parametrize("read, kind", READERS)
def test_what_is_not_a_regular_file_is_refused_at_once(tmp_path, read, kind):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    result = []
    worker = threading.Thread(target=lambda: result.append(pytest.raises(InputError, read, fifo)), daemon=True)
    worker.start()
    worker.join(timeout=60)  # a reader that waits for a writer never returns: the join times out
    assert result, "reading a FIFO blocked"
    assert f"{fifo}: cannot read: a FIFO, not a regular file" in str(result[0].value)
    with pytest.raises(InputError, match="/dev/zero: cannot read: a character device"):
        read("/dev/zero")


@pytest.mark.parametrize("read, kind", READERS)
def test_binary_data_is_refused(tmp_path, read, kind):
    path = tmp_path / "binary.csv"
    path.write_bytes(b"time_s,x\n\x00\x01\x02")
    with pytest.raises(InputError, match=f"line 2: a NUL byte: not a {kind}"):
        read(path)
    path.write_bytes(b"time_s,x\n\xff\xfe\x00")
    with pytest.raises(InputError, match=f"not UTF-8 text \\(byte 9\\): not a {kind}"):
        read(path)


def test_caps_are_checked_before_parsing(tmp_path, monkeypatch):
    path = tmp_path / "long.csv"
    path.write_text("theta1,l1,x,y,z\n" + "0,0,0,0,0.1\n" * 11 + "\n\n")  # blank lines at the end do not count
    monkeypatch.setattr(measurement_file, "MAX_ROWS", 10)
    with pytest.raises(InputError, match="11 rows after the header, more than the 10 a measurement file"):
        read_measurements(path, ["theta1", "l1"])
    monkeypatch.setattr(measurement_file, "MAX_BYTES", 100)
    with pytest.raises(InputError, match="is 150 bytes; a measurement file is at most 100 bytes"):
        read_measurements(path, ["theta1", "l1"])
    monkeypatch.undo()
    assert measurement_file.MAX_ROWS == 10_000 and measurement_file.MAX_BYTES == 8 << 20
    rows = tmp_path / "rows.csv"
    rows.write_text("theta1,l1,x,y,z\n" + "0,0,0,0,0.1\n" * 10_001)
    with pytest.raises(InputError, match="10001 rows after the header, more than the 10000 a measurement file"):
        read_measurements(rows, ["theta1", "l1"])


def test_trajectory_caps_are_checked_before_parsing(tmp_path, monkeypatch):
    path = tmp_path / "long.csv"
    path.write_text(HEADER + "0,0,0,0,0,0,1\n" * 11 + "\n\n")
    monkeypatch.setattr(trajectory_file, "MAX_SAMPLES", 10)
    with pytest.raises(TrajectoryFileError, match="11 rows after the header, more than the 10 a trajectory file"):
        read_trajectory_csv(path)
    monkeypatch.setattr(trajectory_file, "MAX_BYTES", 100)
    with pytest.raises(TrajectoryFileError, match="is 178 bytes; a trajectory file is at most 100 bytes"):
        read_trajectory_csv(path)


def test_replay_of_absurd_times_or_binary_input_exits_2(tmp_path, capsys):
    path = tmp_path / "far.csv"
    path.write_text(HEADER + "0,0,0,0.1,0,0,1\n1e308,0,0,0.1,0,0,1\n")
    line = one_error_line(capsys, "replay", str(path), "--robot", "dupont2010", "--ik", "exact")
    assert f"{path}: line 3: time 1e+308 s is 1e+308 s after the first sample; a trajectory lasts at most 86400 s" \
        in line
    binary = tmp_path / "binary.csv"
    binary.write_bytes(os.urandom(4096).replace(b"\n", b"x"))
    line = one_error_line(capsys, "replay", str(binary), "--robot", "dupont2010", "--ik", "exact")
    assert str(binary) in line


def test_a_day_long_trajectory_is_still_read(tmp_path):
    path = tmp_path / "day.csv"
    path.write_text(HEADER + "0,0,0,0.1,0,0,1\n86400,0,0,0.1,0,0,1\n")
    times, _, _ = read_trajectory_csv(path)
    assert np.array_equal(times, [0.0, 86400.0])
