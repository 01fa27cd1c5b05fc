"""Scripted master inputs and plant files."""

import math
import time

import numpy as np
import pytest

from ctrkit import _core
from ctrkit.control import Loop, TrajectoryFileError, from_csv, point_to_point, sinusoid
from ctrkit.io.plant_file import PlantFileError, load_plant

Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])


def _run(model, trajectory, extra=0.1):
    loop = Loop(model, load_plant())
    loop.set_trajectory(trajectory)
    loop.start(Q0)
    time.sleep(trajectory.duration + extra)
    loop.stop()
    return loop.drain()


@pytest.mark.realtime
def test_recorded_csv_trajectory_is_followed(tmp_path, default_fit):
    model = default_fit.model
    out = model.evaluate(Q0)
    p0, t0 = out.position[0], out.tangent[0]
    t = np.arange(0, 1.5, 0.01)
    rows = ["time_s,x,y,z,tx,ty,tz"]
    for ti in t:
        p = p0 + [0.002 * math.sin(2 * math.pi * ti), 0, 0]
        rows.append(",".join(f"{v:.9f}" for v in (ti, *p, *t0)))
    path = tmp_path / "rec.csv"
    path.write_text("\n".join(rows) + "\n")
    traj = from_csv(path)
    assert traj.linear and traj.duration == pytest.approx(1.49)
    d = _run(model, traj)
    sel = (d["time"] > 0.5) & (d["time"] < 1.45)
    err = np.linalg.norm(d["slave_position"][sel] - d["master_position"][sel], axis=1)
    # 1 Hz is well inside the loop's bandwidth: the error is the plant's lag (0.49 mm),
    # plus one period since the joints are measured at the start of the cycle.
    assert err.max() < 0.6e-3


@pytest.mark.realtime
def test_point_to_point_moves_end_at_rest_on_target(default_fit):
    model = default_fit.model
    a = model.evaluate(Q0)
    b = model.evaluate(Q0 + [0.1, 0.1, -0.1, 0.002, 0.002])
    traj = point_to_point([a.position[0], b.position[0], b.position[0]], [a.tangent[0], b.tangent[0], b.tangent[0]],
                          [0.8, 0.5])
    d = _run(model, traj)
    assert np.linalg.norm(d["slave_position"][-1] - b.position[0]) < 0.1e-3


def test_sinusoid_validation():
    with pytest.raises(ValueError):
        sinusoid([0, 0, 0.1], [0, 0, 1], [0, 0, 0], 0.01, 10, 1)
    with pytest.raises(ValueError):
        point_to_point([[0, 0, 0]], [[0, 0, 1]], [1.0])


@pytest.mark.parametrize("text, message", [
    ("t,x\n", "first line must be"),
    ("time_s,x,y,z,tx,ty,tz\n0,0,0,0,0,0,1\n", "at least two samples"),
    ("time_s,x,y,z,tx,ty,tz\n0,0,0,0,0,0,1\n0,0,0,0,0,0,1\n", "does not increase"),
    ("time_s,x,y,z,tx,ty,tz\n0,0,0,0,0,0,1\n1,nan,0,0,0,0,1\n", "must be finite"),
    ("time_s,x,y,z,tx,ty,tz\n0,0,0,0,0,0,1\n1,a,0,0,0,0,1\n", "not a number"),
    ("time_s,x,y,z,tx,ty,tz\n0,0,0,0,0,0,1\n1,0,0,0,0,0,0\n", "zero tangent"),
    ("time_s,x,y,z,tx,ty,tz\n0,0,0,0,0,0\n", "expected 7 values"),
])
def test_bad_csv_files(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(TrajectoryFileError, match=message):
        from_csv(path)


def test_plant_file(tmp_path):
    p = load_plant()
    assert p.rotation.kp == pytest.approx((2 * math.pi * 6) ** 2, rel=1e-3)
    bad = tmp_path / "p.yaml"
    bad.write_text("rotation: {kp: -1}\n")
    with pytest.raises(PlantFileError, match="rotation.kp: must be a finite number >= 0"):
        load_plant(bad)
    bad.write_text("rotation: {gain: 1}\n")
    with pytest.raises(PlantFileError, match="unknown key 'gain'"):
        load_plant(bad)
    bad.write_text("motor: {}\n")
    with pytest.raises(PlantFileError, match="'rotation' and 'translation' only"):
        load_plant(bad)


def test_sample_gives_the_loops_commands_minimum_jerk_and_slerp():
    """MasterTrajectory.sample: the loop's own C++ sampler (a planner checks moves with it):
    waypoints at their times, s(u) = 10u^3 - 15u^4 + 6u^5 between them, the tangent turning
    along the great circle by the same fraction."""
    p = np.array([[0.0, 0, 0.1], [0.01, 0.02, 0.1], [0.01, 0.02, 0.1]])
    t = np.array([[0.0, 0, 1], [1.0, 0, 0], [1.0, 0, 0]])
    traj = point_to_point(p, t, [1.0, 0.5])
    at = np.array([0.0, 0.25, 0.5, 1.0, 1.2, 1.5])
    mp, mt = traj.sample(at)
    s = lambda u: 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5  # noqa: E731
    for k, u in enumerate([0.0, 0.25, 0.5, 1.0]):
        np.testing.assert_allclose(mp[k], p[0] + s(u) * (p[1] - p[0]), atol=1e-15)
        ang = s(u) * math.pi / 2
        np.testing.assert_allclose(mt[k], [math.sin(ang), 0, math.cos(ang)], atol=1e-12)
    np.testing.assert_allclose(mp[4:], p[1:][[0, 1]], atol=1e-15)
    with pytest.raises(ValueError, match="after the trajectory's end"):
        traj.sample([1.6])
    with pytest.raises(ValueError, match="waypoint"):
        sinusoid([0, 0, 0.1], [0, 0, 1], [1, 0, 0], 0.01, 10, 1).sample([0.1])
