"""The 1 kHz control loop on the simulated robot: safety, watchdog, telemetry,
start/stop. (Timing figures are reported by the benchmarks, not asserted.)"""

import time

import numpy as np
import pytest

from ctrkit import _core
from ctrkit.control import Loop, loop_settings, sinusoid

F = _core.SAFETY_FLAGS  # the one definition (control/safety_flags.hpp)
WATCHDOG, NOT_FINITE, RATE_LIMITED, WORKSPACE, STOPPED = (F[n] for n in ("watchdog", "bad_command", "rate_limited",
                                                                         "workspace", "stopped"))
Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])  # mid-workspace: +-5 mm moves reachable


@pytest.fixture()
def loop(default_fit):
    lp = Loop(default_fit.model)
    yield lp
    lp.stop()


def _tip(model, q):
    out = model.evaluate(q)
    return out.position[0], out.tangent[0]


@pytest.mark.realtime
def test_holding_without_commands_then_following_them(loop, default_fit):
    model = default_fit.model
    p0, t0 = _tip(model, Q0)
    loop.start(Q0)
    time.sleep(0.1)
    d = loop.drain()
    assert (d["safety"] & STOPPED).all()  # nothing commanded yet: holding
    assert np.abs(d["q_measured"] - Q0).max() < 1e-3
    for _ in range(600):  # a master streaming 1 mm away, about 1 kHz for 0.6 s
        loop.command(p0 + [0.001, 0, 0], t0)
        time.sleep(0.001)
    loop.stop()
    d = loop.drain()
    followed = d["safety"] == 0
    assert followed.sum() > 100
    assert np.linalg.norm(d["slave_position"][-1] - (p0 + [0.001, 0, 0])) < 1e-4  # from 1 mm
    assert np.all(np.isfinite(d["force"])) and np.linalg.norm(d["force"], axis=1).max() <= 3.0 + 1e-12


@pytest.mark.realtime
def test_watchdog_trips_and_holds(loop, default_fit):
    model = default_fit.model
    p0, t0 = _tip(model, Q0)
    loop.start(Q0)
    loop.command(p0, t0)
    time.sleep(0.2)  # no fresh command for 200 ms > 50 ms
    d = loop.drain()
    tripped = (d["safety"] & WATCHDOG) != 0
    assert tripped.any()
    first = int(np.argmax(tripped))
    assert 0.04 <= d["time"][first] - d["time"][0] <= 0.07  # trips after the 50 ms watchdog
    held = d["q_desired"][tripped]
    assert np.abs(held - held[0]).max() == 0.0  # the target is held


@pytest.mark.realtime
def test_nan_and_out_of_workspace_commands_never_reach_the_actuators(loop, default_fit):
    model = default_fit.model
    p0, t0 = _tip(model, Q0)
    loop.start(Q0)
    for _ in range(50):
        loop.command(p0, t0)
        time.sleep(0.001)
    for bad in ([np.nan, 0, 0], [0.0, 0.0, 1.0]):
        for _ in range(100):
            loop.command(np.array(bad), t0)
            time.sleep(0.001)
    loop.stop()
    d = loop.drain()
    nan = (d["safety"] & NOT_FINITE) != 0
    assert nan.sum() > 50
    assert np.all(np.isfinite(d["q_desired"])) and np.all(np.isfinite(d["q_measured"]))
    lim = model.robot.joint_limits
    assert np.all(d["q_desired"][:, 3:] >= lim[3:, 0] - 1e-12) and np.all(d["q_desired"][:, 3:] <= lim[3:, 1] + 1e-12)
    # The far target (1 m away) is approached at bounded speed and then refused as out of reach.
    # (From the first command on: before it the loop holds with no target, and a loaded
    # machine may run cycles before the first command arrives.)
    commanded = d[np.argmax((d["safety"] & STOPPED) == 0):]
    speed = np.linalg.norm(np.diff(commanded["target_position"], axis=0), axis=1) * 1000
    assert speed.max() <= 0.2 + 1e-9
    assert ((d["safety"] & (WORKSPACE | RATE_LIMITED)) != 0).any()


def test_starts_and_stops_cleanly_100_times(default_fit):
    model = default_fit.model
    lp = Loop(model)
    for _ in range(100):
        lp.start(Q0)
        assert lp.running
        time.sleep(0.002)
        lp.stop()
        assert not lp.running
        lp.drain()
    lp.stop()  # a second stop is harmless


@pytest.mark.realtime
def test_telemetry_loses_nothing_when_drained_at_30_hz(loop, default_fit):
    model = default_fit.model
    p0, t0 = _tip(model, Q0)
    loop.set_trajectory(sinusoid(p0, t0, [1.0, 0, 0], 0.002, 2.0, 1.0))
    loop.start(Q0)
    cycles = []
    t_end = time.time() + 1.0
    while time.time() < t_end:
        time.sleep(1 / 30)
        cycles.append(loop.drain()["cycle"])
    loop.stop()
    cycles.append(loop.drain()["cycle"])
    allc = np.concatenate(cycles)
    assert loop.dropped == 0
    assert np.array_equal(allc, np.arange(len(allc)))  # every cycle, once, in order
    assert len(allc) == loop.cycles


def test_bad_setup_is_refused(default_fit):
    model = default_fit.model
    with pytest.raises(ValueError, match="rate"):
        loop_settings(rate_hz=1.0)
    s = _core.LoopSettings()
    s.rate_hz = 1.0
    with pytest.raises(ValueError, match="rate"):
        Loop(model, settings=s)
    lp = Loop(model)
    with pytest.raises(ValueError, match="outside its limits"):
        lp.start(np.array([0, 0, 0, 0.5, -0.05]))
