"""An example master device driver: streams the paper's sinusoid to ctrkit's
network master input over UDP at 1 kHz and reads the force feedback.

    python examples/udp_master/stream_sinusoid.py --port PORT --center X,Y,Z --tangent TX,TY,TZ
        [--amplitude 0.01] [--frequency 10] [--seconds 30]

The protocol is in docs/teleop-protocol.md (and ctrkit.protocol.teleop). A real driver
would read its device instead of the sinusoid, and render the force.
"""

import argparse
import math
import socket
import time

from ctrkit.protocol.teleop import FEEDBACK_SIZE, decode_feedback, encode_pose, new_session


def stream(port, center, tangent, amplitude=0.01, frequency=10.0, seconds=30.0, host="127.0.0.1",
           direction=(1.0, 0.0, 0.0), corrupt=None, session=None, first_sequence=1):
    """Sends one pose packet per millisecond; returns (sent, feedback packets read, max force).
    `corrupt(k, packet)` may return a list of datagrams to send instead (for tests).
    A new random session per call (a master restarting), unless `session` is given
    (then `first_sequence` continues that session's numbering).
    Feedback of another session (not ours) is ignored."""
    session = session or new_session()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    start = time.perf_counter()
    sent = answers = 0
    max_force = 0.0
    k = 0
    while True:
        now = time.perf_counter() - start
        if now > seconds:
            break
        s = amplitude * math.sin(2 * math.pi * frequency * now)
        p = [c + s * d for c, d in zip(center, direction)]
        packet = encode_pose(first_sequence + k, p, tangent, int(now * 1e9), session=session)
        for datagram in (corrupt(k, packet) if corrupt else [packet]):
            sock.sendto(datagram, (host, port))
            sent += 1
        k += 1
        while True:  # read whatever feedback arrived
            try:
                data = sock.recv(256)
            except BlockingIOError:
                break
            if len(data) == FEEDBACK_SIZE:
                fb = decode_feedback(data)
                if fb["session"] != session:
                    continue
                answers += 1
                max_force = max(max_force, math.sqrt(sum(f * f for f in fb["force"])))
        next_time = start + k * 1e-3  # 1 kHz, on absolute deadlines
        while time.perf_counter() < next_time:
            pass
    sock.close()
    return sent, answers, max_force


def _numbers(text):
    return [float(v) for v in text.split(",")]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--center", type=_numbers, required=True)
    ap.add_argument("--tangent", type=_numbers, required=True)
    ap.add_argument("--amplitude", type=float, default=0.01)
    ap.add_argument("--frequency", type=float, default=10.0)
    ap.add_argument("--seconds", type=float, default=30.0)
    a = ap.parse_args()
    sent, answers, fmax = stream(a.port, a.center, a.tangent, a.amplitude, a.frequency, a.seconds, a.host)
    print(f"sent {sent} pose packets, read {answers} feedback packets, max force {fmax:.3f} N")
