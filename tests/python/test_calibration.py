"""Calibration from measured tips: synthetic data from a robot whose parameters
differ from its file by 5-20 %, with 0.05 mm and 0.05 degree noise."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

import ctrkit
from ctrkit.calibration import calibrate, select_parameters, synthetic_measurements
from ctrkit.io.measurement_file import Measurements, read_measurements, write_measurements
from ctrkit.io.robot_file import read_robot_file
from ctrkit.io.robot_writer import robot_file_data, write_robot_file

NOISE_P = 0.05e-3
NOISE_T = math.radians(0.05)


def perturbed_truth(robot, names, rng):
    """Each parameter off its file value by 5-20 % (either sign)."""
    truth = {}
    for p in select_parameters(robot, names):
        sec = robot.spec.description.tubes[p.tube].sections[p.section]
        if p.kind == "EI_ratio":
            v = sec.bending_stiffness / robot.spec.description.tubes[0].sections[0].bending_stiffness
        elif p.kind == "curvature":
            v = sec.curvature
        elif p.kind == "torsion_scale":
            v = 1.0
        else:
            truth[p.name] = rng.uniform(-1e-3, 1e-3)
            continue
        truth[p.name] = v * (1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.2))
    return truth


def true_robot(robot, truth, tmp_path):
    """The true robot as a file, through the same writer (for held-out checks)."""
    data = synthetic_measurements(robot, robot.home()[None, :], truth=truth)  # noqa: F841 (validates)
    from ctrkit.calibration import _Model

    params = [p for p in select_parameters(robot, list(truth))]
    model = _Model(robot, params, Measurements(robot.home()[None, :], np.zeros((1, 3)), None), 1, 1)
    vals, _, _ = model.sections(np.array([truth[p.name] for p in params]))
    sections = [[{"EI": ei, "GJ": gj, "curvature": ka} for ei, gj, ka in t] for t in vals]
    path = tmp_path / "true.yaml"
    write_robot_file(path, robot_file_data(robot.spec, sections, bool(robot.core.description.relative_stiffness)))
    return ctrkit.load_robot(path)


def test_recovers_the_truth_and_predicts_held_out_tips(dupont, tmp_path):
    rng = np.random.default_rng(2010)
    truth = perturbed_truth(dupont, None, rng)
    data = synthetic_measurements(dupont, dupont.random_joints(150, rng), truth=truth,
                                  position_noise=NOISE_P, angle_noise=NOISE_T, rng=rng)
    res = calibrate(dupont, data)
    assert res.converged and res.identifiable.all() and not res.unidentifiable_groups
    z = [(res.value(name) - v) / s for (name, v), s in zip(truth.items(), res.std)]
    print("z-scores:", np.round(z, 2))
    assert np.max(np.abs(z)) < 4.0
    # Residuals after: the noise (0.05 mm per component, rms norm about 0.087 mm).
    assert 0.06 < 1e3 * res.rms_position() < 0.11
    assert 1e3 * res.rms_position(after=False) > 1.0
    # The calibrated file loads and predicts held-out configurations (the true robot
    # without noise) within 0.1 mm.
    out = tmp_path / "calibrated.yaml"
    write_robot_file(out, robot_file_data(dupont.spec, res.sections, True))
    calibrated = ctrkit.load_robot(out)
    truth_robot = true_robot(dupont, truth, tmp_path)
    held_out = dupont.random_joints(200, np.random.default_rng(99))
    err = np.linalg.norm(calibrated.fk_batch(held_out).position - truth_robot.fk_batch(held_out).position,
                         axis=1)
    print(f"held-out tip error: mean {1e3 * err.mean():.4f} mm, max {1e3 * err.max():.4f} mm")
    assert err.max() < 0.1e-3


def test_standard_errors_cover_the_truth():
    """Over many noisy draws, |estimate - truth| < 1 std in about 68 % and < 2 std in about 95 %
    of the cases (benchmarks/bench_calibration.py runs more draws). Standard errors off by a
    factor of 1.5 either way would put the 1-std coverage near 49 % or 83 %: outside the bounds."""
    robot = ctrkit.load_robot("dupont2010")
    rng = np.random.default_rng(7)
    truth = perturbed_truth(robot, None, rng)
    inside, inside1, total = 0, 0, 0
    worst = 0.0
    for draw in range(20):
        data = synthetic_measurements(robot, robot.random_joints(60, rng), truth=truth,
                                      position_noise=NOISE_P, angle_noise=NOISE_T, rng=rng)
        res = calibrate(robot, data)
        assert res.converged
        z = np.array([(res.value(n) - v) / s for (n, v), s in zip(truth.items(), res.std)])
        inside += int(np.sum(np.abs(z) < 2.0))
        inside1 += int(np.sum(np.abs(z) < 1.0))
        total += z.size
        worst = max(worst, float(np.max(np.abs(z))))
    coverage, coverage1 = inside / total, inside1 / total
    print(f"coverage of +-1 std: {coverage1:.3f}, of +-2 std: {coverage:.3f} over {total} estimates "
          f"(worst |z| {worst:.2f})")
    # 140 estimates: binomial scatter 3.9 % (1 std) and 1.8 % (2 std); bounds at about 3 of it.
    assert 0.56 <= coverage1 <= 0.80
    assert 0.89 <= coverage <= 1.0


def test_absolute_robot_with_torsion_and_base(niti4):
    rng = np.random.default_rng(3)
    names = ["stiffness", "curvature", "torsion", "base"]
    truth = perturbed_truth(niti4, names, rng)
    data = synthetic_measurements(niti4, niti4.random_joints(120, rng), truth=truth,
                                  position_noise=NOISE_P, angle_noise=NOISE_T, rng=rng)
    res = calibrate(niti4, data, names)
    assert res.converged
    ident = {p.name: ok for p, ok in zip(res.parameters, res.identifiable)}
    z = {n: (res.value(n) - v) / s for (n, v), s in zip(truth.items(), res.std) if ident[n]}
    print("held:", res.unidentifiable_groups, "z:", {k: round(v, 2) for k, v in z.items()})
    assert max(abs(v) for v in z.values()) < 4.0
    assert all(ident[f"base_{c}"] for c in "xyz")
    assert 1e3 * res.rms_position() < 0.11


def test_what_the_data_cannot_separate_is_reported_not_fitted(dupont):
    """Ten measurements of one configuration cannot determine seven parameters."""
    rng = np.random.default_rng(1)
    truth = perturbed_truth(dupont, None, rng)
    q = np.repeat(dupont.random_joints(1, rng), 10, axis=0)
    data = synthetic_measurements(dupont, q, truth=truth, position_noise=NOISE_P,
                                  angle_noise=NOISE_T, rng=rng)
    res = calibrate(dupont, data)
    assert res.unidentifiable_groups
    held = ~res.identifiable
    assert held.any()
    assert np.all(res.after[held] == res.before[held]) and np.all(np.isnan(res.std[held]))
    js = res.to_json()
    assert js["unidentifiable"] and any(not p["identifiable"] and p["std"] is None for p in js["parameters"])


def test_measurement_files_round_trip_and_refuse_bad_input(dupont, tmp_path):
    rng = np.random.default_rng(0)
    data = synthetic_measurements(dupont, dupont.random_joints(5, rng))
    path = tmp_path / "m.csv"
    write_measurements(path, dupont.joint_names, data)
    back = read_measurements(path, dupont.joint_names)
    assert np.array_equal(back.joints, data.joints) and np.array_equal(back.position, data.position)
    # Columns in any order.
    text = path.read_text().splitlines()
    header = text[0].split(",")
    order = list(reversed(range(len(header))))
    shuffled = [",".join(line.split(",")[k] for k in order) for line in text]
    (tmp_path / "s.csv").write_text("\n".join(shuffled) + "\n")
    assert np.array_equal(read_measurements(tmp_path / "s.csv", dupont.joint_names).position, data.position)
    cases = {
        "theta1,theta2,theta3,l1,x,y,z\n0,0,0,0,0,0,0.1\n": "missing column(s) l3",
        "theta1,theta2,theta3,l1,l3,x,y,z,w\n0,0,0,0,-0.02,0,0,0.1,1\n": "unknown column(s) 'w'",
        "theta1,theta2,theta3,l1,l3,x,y,z,tx\n0,0,0,0,-0.02,0,0,0.1,1\n": "give all of tx, ty, tz",
        "theta1,theta2,theta3,l1,l3,x,y,z\n0,0,0,0,-0.02,0,abc,0.1\n": "line 2, column y: 'abc'",
        "theta1,theta2,theta3,l1,l3,x,y,z\n0,0,0,0,-0.02,0,0\n": "line 2: 7 values",
        "theta1,theta2,theta3,l1,l3,x,y,z\n0,0,0,0,-0.02,0,nan,0.1\n": "not finite",
        "theta1,theta2,theta3,l1,l3,x,y,z,tx,ty,tz\n0,0,0,0,-0.02,0,0,0.1,0,0,2\n": "unit vector",
        "theta1,theta2,theta3,l1,l3,x,y,z\n": "no measurements",
        "": "empty",
    }
    for k, (text, message) in enumerate(cases.items()):
        bad = tmp_path / f"bad{k}.csv"
        bad.write_text(text)
        with pytest.raises(ctrkit.InputError, match=re.escape(message)) as info:
            read_measurements(bad, dupont.joint_names)
        assert str(bad) in str(info.value)


LAB3 = Path(__file__).resolve().parents[2] / "examples" / "my_robot" / "lab3.yaml"
# lab3 joints that ctrkit fk solves (converged, stable) but the loaded solver's plain cold start
# (untwisted tubes, then Newton) did not: calibration called such a file "does not converge".
LAB3_ROWS = [[1.857110815419598, 0.5562771109674762, -2.3211779325769144, -0.1933007740882577, -0.2580030198962437],
             [-1.8407932656094133, 0.691838454683741, -3.0532568163497635, -0.19106017477575646, -0.2790429837761353]]


def test_a_row_that_fk_solves_is_calibrated(tmp_path):
    robot = ctrkit.load_robot(LAB3)
    joints = np.array(LAB3_ROWS + list(robot.random_joints(6, np.random.default_rng(4))))
    for q in LAB3_ROWS:
        assert robot.fk(q).status == "stable"
    tips = [robot.fk(q) for q in joints]
    data = Measurements(joints, np.array([t.position for t in tips]), np.array([t.tangent for t in tips]))
    result = calibrate(robot, data, ["curvature"])
    assert result.rows_not_converged == 0
    # The data are the robot's own tips: nothing to change, and the residual is round-off.
    assert result.rms_position(False) < 1e-9 and result.rms_position(True) < 1e-9


def test_joints_beyond_the_limits_are_refused(dupont, tmp_path):
    q = dupont.home()
    q[4] = 0.154  # l3 far beyond its limits [-0.075, -0.018]: a lying encoder, a wrong column
    data = Measurements(np.array([dupont.home(), q]), np.array([[0.0, 0.0, 0.1]] * 2), None, "m.csv")
    with pytest.raises(ctrkit.InputError, match=r"m.csv: line 3: joint l3 = 0.154 is outside its limits \[-0.075, -0.018\]"):
        calibrate(dupont, data)


def test_unknown_parameter_names_are_refused(dupont):
    with pytest.raises(ctrkit.InputError, match="unknown calibration parameter 'stifness'"):
        select_parameters(dupont, ["stifness"])
    names = [p.name for p in select_parameters(dupont, ["tube3.section2.curvature", "curvature"])]
    assert names[0] == "tube3.section2.curvature" and len(names) == 3


def test_written_file_keeps_the_robot_and_its_style(dupont, niti4, tmp_path):
    for robot in (dupont, niti4):
        secs = [[{"EI": s.bending_stiffness, "GJ": s.torsional_stiffness, "curvature": s.curvature}
                 for s in t.sections] for t in robot.spec.description.tubes]
        relative = bool(robot.core.description.relative_stiffness)
        out = write_robot_file(tmp_path / f"{robot.name}.yaml", robot_file_data(robot.spec, secs, relative),
                               "a comment")
        back = read_robot_file(out)
        assert back.hash == robot.spec.hash  # the same robot, resolved
        assert bool(back.description.relative_stiffness) == relative
