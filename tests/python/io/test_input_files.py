"""CSV input files (measurements for calibration) read without trusting them: regular files only,
refused at once otherwise; size and row caps checked before anything is parsed; binary data refused
in one line (exit 2)."""

import os
import threading

import pytest

from ctrkit.errors import InputError
from ctrkit.io import measurement_file
from ctrkit.io.measurement_file import read_measurements

READERS = [(lambda p: read_measurements(p, ["theta1", "l1"]), "measurement file")]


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
