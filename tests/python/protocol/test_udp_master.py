"""The network master input on loopback: the example master streams a sinusoid;
with 10 % of the packets dropped, reordered, corrupted or oversized the robot
tracks as well and every bad packet that arrives is counted, none applied."""

import importlib.util
import os

import numpy as np
import pytest

from ctrkit import _core
from ctrkit.control import Loop
from ctrkit.io.plant_file import load_plant
from ctrkit.protocol.teleop import decode_feedback, encode_pose, new_session

Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])
HERE = os.path.dirname(__file__)
spec = importlib.util.spec_from_file_location(
    "stream_sinusoid", os.path.join(HERE, "..", "..", "..", "examples", "udp_master", "stream_sinusoid.py"))
example = importlib.util.module_from_spec(spec)
spec.loader.exec_module(example)


def _started(model):
    """A loop started at Q0 with its UDP master listening, and the tip there (position, tangent)."""
    loop = Loop(model, load_plant())
    master = loop.udp_master()
    out = model.evaluate(Q0)
    loop.start(Q0)
    master.start()
    return loop, master, out.position[0], out.tangent[0]


def _session(model, corrupt=None, seconds=2.5):
    loop, master, p0, t0 = _started(model)
    sent, answers, fmax = example.stream(master.port, p0, t0, amplitude=0.002, frequency=2.0, seconds=seconds,
                                         corrupt=corrupt)
    master.stop()
    loop.stop()
    d = loop.drain()
    sel = (d["time"] > 1.0) & (d["time"] < seconds - 0.05)
    err = np.linalg.norm(d["slave_position"][sel] - d["master_position"][sel], axis=1)
    return master.stats(), float(np.sqrt(np.mean(err ** 2))), answers, d


@pytest.mark.realtime
def test_clean_and_damaged_streams_track_alike(default_fit):
    model = default_fit.model
    clean, rms_clean, answers, d = _session(model)
    assert clean.accepted == clean.received > 2000
    assert answers > 0.9 * clean.accepted
    assert ((d["safety"][d["time"] > 0.2] & 1) == 0).mean() > 0.99  # the watchdog stays quiet

    counts = {"drop": 0, "corrupt": 0, "reorder": 0, "oversize": 0}
    held = []

    def damage(k, packet):
        if held:
            late = held.pop()
            return [packet, late]  # the held packet arrives after a newer one: reordered
        if k % 10 != 3:
            return [packet]
        kind = ("drop", "corrupt", "reorder", "oversize")[(k // 10) % 4]
        counts[kind] += 1
        if kind == "drop":
            return []
        if kind == "corrupt":
            b = bytearray(packet)
            b[30] ^= 0x5A
            return [bytes(b)]
        if kind == "reorder":
            held.append(packet)
            return []
        return [packet + b"\0" * 16]

    bad, rms_bad, _, _ = _session(model, damage)
    assert bad.corrupted == counts["corrupt"]
    assert bad.malformed == counts["oversize"]
    assert bad.stale == counts["reorder"]
    assert bad.accepted == bad.received - counts["corrupt"] - counts["oversize"] - counts["reorder"]
    print(f"tracking RMS clean {rms_clean * 1e3:.3f} mm, with 10 % bad packets {rms_bad * 1e3:.3f} mm; {bad}")
    assert rms_bad <= 1.1 * rms_clean


@pytest.mark.realtime
def test_watchdog_holds_when_the_stream_stops(default_fit):
    model = default_fit.model
    loop = Loop(model, load_plant())
    master = loop.udp_master()
    out = model.evaluate(Q0)
    loop.start(Q0)
    master.start()
    example.stream(master.port, out.position[0], out.tangent[0], amplitude=0.001, frequency=1.0, seconds=0.3)
    import time

    time.sleep(0.2)
    master.stop()
    loop.stop()
    d = loop.drain()
    assert (d["safety"][-50:] & 1).all()  # watchdog: holding after the stream ended


def test_binding_is_loopback_only_unless_asked(default_fit):
    loop = Loop(default_fit.model)
    with pytest.raises(ValueError, match="only loopback"):
        loop.udp_master("0.0.0.0")
    with pytest.raises(ValueError, match="not an IPv4 address"):
        loop.udp_master("localhost:80")


@pytest.mark.realtime
def test_a_restarted_master_reconnects_and_a_spoofer_cannot_lock_it_out(default_fit):
    """Issue 9 defect 5: a master restarting from sequence 1 was dropped as stale
    forever; one spoofed packet with a huge sequence locked the real master out."""
    import socket
    import time

    model = default_fit.model
    loop, master, p0, t0 = _started(model)
    try:
        first = new_session()
        sent, _, _ = example.stream(master.port, p0, t0, amplitude=0.001, frequency=1.0, seconds=0.3,
                                    session=first)
        spoof = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        spoof.sendto(encode_pose(0xFFFFFFF0, [0.0, 0.0, 0.9], t0, session=new_session()), ("127.0.0.1", master.port))
        spoof.sendto(encode_pose(0x7FFFFFF0, [0.0, 0.0, 0.9], t0, session=first), ("127.0.0.1", master.port))
        spoof.close()
        time.sleep(0.05)
        before = master.stats()
        _, answers, _ = example.stream(master.port, p0, t0, amplitude=0.001, frequency=1.0, seconds=0.3,
                                       session=first, first_sequence=sent + 1)  # the same master goes on
        mid = master.stats()
        time.sleep(0.25)  # the master restarts: silent, then a new session from sequence 1
        _, answers2, _ = example.stream(master.port, p0, t0, amplitude=0.001, frequency=1.0, seconds=0.5)
        after = master.stats()
    finally:
        master.stop()
        loop.stop()
    assert before.foreign_session >= 1 and before.stale >= 1  # both spoofed packets refused
    assert mid.accepted - before.accepted > 200 and answers > 200  # not locked out
    assert after.sessions == 2  # the first master, then its restart
    assert after.accepted - mid.accepted > 400 and answers2 > 400  # the restarted master is followed


def test_python_protocol_round_trip():
    packet = encode_pose(7, [0.01, 0.02, 0.2], [0, 0, 1], session=5)
    assert len(packet) == 80
    with pytest.raises(ValueError, match="88 bytes"):
        decode_feedback(packet)
