"""Model files: round trip, and a clear error for each kind of damage."""

import json
import os
import struct
import zlib

import numpy as np
import pytest

from ctrkit.model import ModelFileError, load_model


def test_round_trip_gives_identical_tips(default_fit, model_file, dupont):
    loaded = load_model(model_file, dupont)
    q = dupont.random_joints(100, np.random.default_rng(5))
    a, b = default_fit.model.evaluate(q), loaded.evaluate(q)
    assert np.array_equal(a.position, b.position) and np.array_equal(a.tangent, b.tangent)
    assert loaded.angle_orders == default_fit.model.angle_orders
    assert loaded.validation["random"]["position_max_mm"] == default_fit.random["position_max_mm"]
    assert loaded.robot.hash == dupont.hash


def _damaged(tmp_path, model_file, change):
    data = bytearray(model_file.read_bytes())
    data = change(data)
    path = tmp_path / "damaged.ctrkmodel"
    path.write_bytes(bytes(data))
    return path


def _rechecksum(data):
    body = bytes(data[:-4])
    return bytearray(body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF))


@pytest.mark.parametrize("change, message", [
    (lambda d: d[: len(d) // 2], "truncated or damaged"),
    (lambda d: d[:10], "not a ctrkit model file"),
    (lambda d: d.__setitem__(len(d) // 2, d[len(d) // 2] ^ 1) or d, "checksum mismatch"),
    (lambda d: b"PK\x03\x04" + d[4:], "not a ctrkit model file"),
    (lambda d: _rechecksum(d[:8] + struct.pack("<I", 4) + d[12:]),
     "model format version 4 is not supported (this ctrkit reads versions 1 to 3; a newer ctrkit wrote it: upgrade"),
    (lambda d: _rechecksum(d[:8] + struct.pack("<I", 1) + d[12:]), "header version does not match the file version"),
])
def test_each_damage_has_its_own_error(tmp_path, model_file, change, message):
    path = _damaged(tmp_path, model_file, change)
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert str(info.value).startswith(str(path)) and message in str(info.value), str(info.value)


def test_a_model_for_another_robot_is_refused(model_file, niti4):
    with pytest.raises(ModelFileError, match="fitted for robot 'dupont2010'.*not for 'niti4'"):
        load_model(model_file, niti4)


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match="cannot read"):
        load_model(tmp_path / "none.ctrkmodel")


def test_writes_are_atomic(tmp_path, default_fit, monkeypatch):
    path = default_fit.model.save(tmp_path / "m.ctrkmodel")
    before = path.read_bytes()

    def boom(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        default_fit.model.save(path)
    assert path.read_bytes() == before  # the old model is untouched
    assert [p.name for p in tmp_path.iterdir()] == ["m.ctrkmodel"]  # no temporary left


def test_cpp_example_gives_the_same_tip(model_file, dupont):
    """A model written by Python, loaded by the C++ example program (no Python)."""
    exe = os.environ.get("CTRKIT_CPP_EXAMPLE")
    if not exe:
        pytest.skip("set CTRKIT_CPP_EXAMPLE to the built examples/cpp_fk (tools/run_tests.sh does)")
    import subprocess

    model = load_model(model_file, dupont)
    for q in dupont.random_joints(5, np.random.default_rng(8)):
        out = subprocess.run([exe, "--model", str(model_file), *[repr(float(v)) for v in q]],
                             capture_output=True, text=True, check=True).stdout.split()
        values = np.array([float(v) for v in out[3:6] + out[7:10]])
        py = model.evaluate(q)
        assert np.max(np.abs(values[:3] - py.position[0])) <= 1e-12
        assert np.max(np.abs(values[3:] - py.tangent[0])) <= 1e-12


def test_devices_and_fifos_are_refused_not_read(tmp_path):
    # Before: /dev/zero was read until memory ran out, a FIFO waited forever.
    with pytest.raises(ModelFileError, match="/dev/zero: cannot read: a character device, not a regular file"):
        load_model("/dev/zero")
    fifo = tmp_path / "m.ctrkmodel"
    os.mkfifo(fifo)
    with pytest.raises(ModelFileError, match="a FIFO, not a regular file"):
        load_model(fifo)


def test_saved_models_are_group_readable(tmp_path, default_fit):
    old = os.umask(0o022)
    try:
        path = default_fit.model.save(tmp_path / "m.ctrkmodel")
    finally:
        os.umask(old)
    assert oct(path.stat().st_mode & 0o777) == oct(0o644)  # was 0o600


def test_numbers_do_not_depend_on_the_locale(model_file, dupont):
    """Defect 11: under a comma locale the old C++ JSON reader read 0.1234 as 0."""
    import subprocess
    import sys

    if subprocess.run(["localedef", "-i", "de_DE", "-f", "UTF-8", "de_DE.UTF-8"], capture_output=True).returncode:
        if "de_DE.utf8" not in subprocess.run(["locale", "-a"], capture_output=True, text=True).stdout:
            pytest.skip("locale de_DE.UTF-8 is missing and localedef could not make it")
    script = (
        "import locale, sys\n"
        "from ctrkit.model import load_model\n"
        "if sys.argv[2] != 'C.UTF-8':\n"
        "    locale.setlocale(locale.LC_ALL, '')\n"
        "    assert locale.localeconv()['decimal_point'] == ','\n"
        "m = load_model(sys.argv[1])\n"
        "print(m.robot.hash, repr(m.evaluate([0.1, 0.2, 0.3, 0.01, -0.03]).position.tolist()))\n")
    out = {}
    for lang in ("C.UTF-8", "de_DE.UTF-8"):
        import os as _os
        run = subprocess.run([sys.executable, "-c", script, str(model_file), lang], capture_output=True, text=True,
                             env=dict(_os.environ, LC_ALL=lang))
        assert run.returncode == 0, run.stderr
        out[lang] = run.stdout
    assert out["de_DE.UTF-8"] == out["C.UTF-8"]
    assert out["C.UTF-8"].startswith(dupont.hash)


def test_a_relative_stiffness_robot_reads_back_as_relative(model_file, dupont):
    """dupont2010 gives relative_EI (ratios to tube 1). The robot embedded in its
    model read back as absolute, so `fk --force` on the model's robot took the
    ratios for N m^2; now it reads back relative, and loads are refused alike."""
    from ctrkit.errors import InputError

    assert dupont.core.description.relative_stiffness
    embedded = load_model(model_file).robot
    assert embedded.core.description.relative_stiffness
    assert embedded.hash == dupont.hash
    q = [0.0, 0.0, 0.0, 0.0, -0.018]
    for robot in (dupont, embedded):
        with pytest.raises(InputError, match="relative stiffnesses"):
            robot.fk(q, force=[0.05, 0.0, 0.0])


def test_a_version_1_file_still_loads(tmp_path, model_file):
    # A version 1 file is a version 2 file without "domain" (its domain: the nodes' range).
    data = bytearray(model_file.read_bytes())
    hlen = struct.unpack("<Q", data[16:24])[0]
    header = json.loads(bytes(data[32:32 + hlen]))
    assert header["version"] == 2 and header["domain"][0]["joint"] == "l3"
    header["version"] = 1
    del header["domain"]
    head = json.dumps(header, sort_keys=True).encode()
    body = data[:8] + struct.pack("<IIQQ", 1, 0, len(head), struct.unpack("<Q", data[24:32])[0]) + head + \
        data[32 + hlen:-4]
    path = tmp_path / "v1.ctrkmodel"
    path.write_bytes(bytes(_rechecksum(body + b"    ")))
    old, new = load_model(path), load_model(model_file)
    assert old.domain == new.domain
    q = old.robot.random_joints(5, np.random.default_rng(0))
    assert np.array_equal(old.evaluate(q).position, new.evaluate(q).position)
