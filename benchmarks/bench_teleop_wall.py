#!/usr/bin/env python3
"""Teleoperation inside a phantom with a scripted network master that pushes into the wall
(docs/performance.md, "Clearance"; the virtual fixture: docs/clearance.md, "In the loop").

    python benchmarks/bench_teleop_wall.py [--robot niti6] [--scene lumen_niti6] [--push 6] [--seconds 10]

It starts ``ctrkit teleop ROBOT --scene SCENE --udp-port ... --record DIR`` headless and
sends pose packets (docs/teleop-protocol.md) at 100 Hz: 1 s at the home tip, then for
`--seconds` the master pushed `--push` mm sideways to the tip tangent (through the lumen's
wall: the lumen is 2-3 mm wide there) while it swings 4 mm back and forth along the
tangent every 5 s. It prints, from the recording (every cycle) and the feedback packets:
the smallest clearance of the measured joints, the cycles at the wall (fixture) and held
for clearance, how far the slave tip slid along the wall and how far the master stood
beyond it, and the force fed back (the wall's share too).
"""

from __future__ import annotations

import argparse
import csv
import math
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ctrkit
from ctrkit import _core
from ctrkit.cli.common import scene_path
from ctrkit.io.scene_file import load_scene
from ctrkit.protocol.teleop import decode_feedback, encode_pose, new_session


def free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="niti6")
    p.add_argument("--scene", default="lumen_niti6")
    p.add_argument("--push", type=float, default=6.0, help="mm sideways beyond the home tip (default 6)")
    p.add_argument("--seconds", type=float, default=10.0, help="push phase, s (default 10)")
    args = p.parse_args()
    robot = ctrkit.load_robot(args.robot)
    home = robot.fk(robot.home())
    p0, t0 = np.asarray(home.position), np.asarray(home.tangent)
    side = np.cross(t0, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    udp_port = free_port(socket.SOCK_DGRAM)
    out = Path(tempfile.mkdtemp(prefix="teleop_wall_"))
    proc = subprocess.Popen([sys.executable, "-m", "ctrkit.cli", "teleop", args.robot, "--ik", "exact", "--scene",
                             args.scene, "--port", str(free_port()), "--udp-port", str(udp_port), "--record",
                             str(out / "rec"), "--duration", str(args.seconds + 4.0)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while True:
        line = proc.stdout.readline()
        if not line:
            print(proc.stderr.read(), file=sys.stderr)
            return 1
        if "ctrkit teleop: open" in line:
            break
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    session, seq, forces = new_session(), 0, []
    start = time.monotonic()
    while time.monotonic() - start < args.seconds + 1.5:
        t = time.monotonic() - start
        u = min(max(t - 1.0, 0.0) / 2.0, 1.0)  # the push ramps in over 2 s
        swing = 0.004 * math.sin(2 * math.pi * max(t - 1.0, 0.0) / 5.0) if t > 1.0 else 0.0
        master = p0 + side * (args.push * 1e-3 * u) + t0 * swing
        seq += 1
        sock.sendto(encode_pose(seq, master, t0, time.monotonic_ns(), session=session), ("127.0.0.1", udp_port))
        try:
            while True:
                fb = decode_feedback(sock.recv(256))
                forces.append(np.linalg.norm(fb["force"]))
        except (BlockingIOError, ValueError):
            pass
        time.sleep(0.01)
    proc.wait(timeout=60)
    with open(out / "rec" / "telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    time_s = np.array([float(r["time_s"]) for r in rows])
    safety = np.array([int(r["safety"]) for r in rows])
    clear = np.array([float(r["clearance_m"]) if r["clearance_m"] else math.nan for r in rows])
    slave = np.array([[float(r[f"slave_{a}"]) for a in "xyz"] for r in rows])
    master = np.array([[float(r[f"master_{a}"]) for a in "xyz"] for r in rows])
    force = np.array([[float(r[f"force_{a}"]) for a in "xyz"] for r in rows])
    wall = np.array([[float(r[f"wall_force_{a}"]) for a in "xyz"] for r in rows])
    live = (safety & _core.SAFETY_NO_COMMAND) == 0
    push = live & (time_s > 3.0)  # the master fully pushed
    margin = load_scene(scene_path(args.scene)).clearance
    fixture = np.count_nonzero(safety & _core.SAFETY_FLAGS["fixture"])
    holds = np.count_nonzero(safety & _core.SAFETY_FLAGS["clearance"])
    along = (slave[push] - p0) @ t0
    beyond = (master[push] - slave[push]) @ side
    print(f"{args.robot} in {args.scene}: {len(rows)} cycles recorded, {np.count_nonzero(live)} with the master's "
          f"commands; push phase {np.count_nonzero(push)} cycles")
    print(f"  smallest clearance of the measured joints (the loop's, every cycle): {np.nanmin(clear) * 1e3:.3f} mm "
          f"(margin {margin * 1e3:.3f} mm); cycles below it: {np.count_nonzero(clear < margin)}")
    print(f"  at the wall (fixture) {fixture} cycles; held for clearance {holds}")
    print(f"  the slave tip slid {np.ptp(along) * 1e3:.2f} mm along the tangent while the master swung 8 mm; "
          f"the master stood {np.median(beyond) * 1e3:.2f} mm (median, max {beyond.max() * 1e3:.2f} mm) beyond it")
    print(f"  force fed back while pushing: median {np.median(np.linalg.norm(force[push], axis=1)):.2f} N, max "
          f"{np.linalg.norm(force, axis=1).max():.2f} N (limit 3 N); the wall's share median "
          f"{np.median(np.linalg.norm(wall[push], axis=1)):.2f} N; pointing back against the push "
          f"{np.mean((force[push] @ side) < 0) * 100:.0f} % of those cycles")
    print(f"  feedback packets received: {len(forces)}, largest force {max(forces) if forces else 0:.2f} N")
    print(f"  recording: {out / 'rec'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
