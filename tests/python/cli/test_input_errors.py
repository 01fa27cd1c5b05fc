"""Bad input found anywhere (an option, a data file, a check in the C++ core) exits 2 with one
line naming it, never 1 'internal error'."""

import dataclasses

import numpy as np
import pytest

from ctrkit.calibration import synthetic_measurements
from ctrkit.cli.main import main
from ctrkit.io.measurement_file import write_measurements


def one_error_line(capsys, *args):
    status = main(list(args))
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("ctrkit: error: "), (status, err)
    return err[0]


@pytest.mark.parametrize("command", ["stability", "workspace"])
def test_a_negative_seed_is_bad_input(capsys, command, tmp_path):
    line = one_error_line(capsys, command, "twotube", "--seed=-1", "-o", str(tmp_path / "out.png"))
    assert "--seed must be a whole number in [0, 2^64), got -1" in line


def test_calibration_positions_beyond_the_robot_are_bad_input(capsys, tmp_path, dupont):
    rng = np.random.default_rng(2)
    m = synthetic_measurements(dupont, dupont.random_joints(6, rng), truth={}, rng=rng)
    position = m.position.copy()
    position[3, 0] = 1e308
    path = tmp_path / "far.csv"
    write_measurements(path, dupont.joint_names, dataclasses.replace(m, position=position))
    line = one_error_line(capsys, "calibrate", "dupont2010", str(path), "-o", str(tmp_path / "c.yaml"))
    assert f"{path}: line 5: the measured tip (x, y, z) is 1e+308 m from the base" in line



@pytest.mark.parametrize("text, message", [
    ("load: {force: [1e300, 0, 0]}\n", "robot 'niti4': the tip force 1e+300 N is"),
    ("rotation: {kp: 1e300}\n", "rotation.kp must be at most 1e+06 1/s^2 (the loop samples it at 1 kHz), got 1e+300"),
])
def test_plant_magnitudes_no_robot_can_use_are_bad_input(capsys, tmp_path, text, message):
    plant = tmp_path / "plant.yaml"
    plant.write_text(text)
    line = one_error_line(capsys, "demo", "niti4", "--ik", "exact", "--plant", str(plant),
                          "--output", str(tmp_path / "report"))
    assert str(plant) in line and message in line
    assert not (tmp_path / "report").exists()  # refused before the run


def test_eval_of_a_model_that_can_only_give_nan_exits_2(capsys, tmp_path, twotube):
    """Coefficients of 1e308 pass every structural check; eval printed [null, null, null], exit 0."""
    import struct
    import zlib

    from ctrkit.fitting import fit_model

    good = fit_model(twotube).model.save(tmp_path / "good.ctrkmodel")
    data = bytearray(good.read_bytes())
    header, payload = struct.unpack_from("<QQ", data, 16)
    data[32 + header:32 + header + payload] = struct.pack(f"<{payload // 8}d", *([1e308] * (payload // 8)))
    data[-4:] = struct.pack("<I", zlib.crc32(bytes(data[:-4])) & 0xFFFFFFFF)
    bad = tmp_path / "huge.ctrkmodel"
    bad.write_bytes(bytes(data))
    joints = ",".join(str(float(v)) for v in twotube.home())
    assert main(["eval", str(good), "--joints", joints, "--json"]) == 0
    capsys.readouterr()
    line = one_error_line(capsys, "eval", str(bad), "--joints", joints, "--json")
    assert f"{bad}: unusable model: it evaluates to a non-finite tip or Jacobian" in line


@pytest.mark.parametrize("args, message", [
    (["--driver-timeout", "0.5"], "--driver-timeout needs --plant external"),
    (["--plant", "external", "--driver-timeout", "0"], "--driver-timeout must be in (0, 10] s, got 0.0"),
    (["--plant", "external", "--driver-timeout", "nan"], "--driver-timeout must be in (0, 10] s, got nan"),
])
def test_a_driver_timeout_out_of_range_or_without_a_driver_is_bad_input(capsys, tmp_path, args, message):
    line = one_error_line(capsys, "demo", "twotube", "--ik", "exact", *args, "--output", str(tmp_path / "report"))
    assert message in line
    assert not (tmp_path / "report").exists()  # refused before anything runs
