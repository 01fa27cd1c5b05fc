"""Two-writer soak of the command mailbox (issue 9 defect 1): a UDP flood into
the network master input, command() from a Python thread, and a display thread
draining telemetry and reading feedback at 30 Hz, all at once, for SECONDS in
runs of RUN seconds (a fresh loop each run, stopped at the end of it).

Counts hangs (a second without new cycles, or a stop() that does not return
within 5 s) and torn commands: each writer writes p = tip + a (1, 1000, 1) with
its own sign of a, so a record whose master position breaks that pattern was
read half from one write and half from another.

    python benchmarks/soak_two_writers.py ROBOT|MODEL [--seconds 600] [--run 60]
"""

import argparse
import socket
import threading
import time

import numpy as np

from ctrkit import _core
from ctrkit.control import Loop
from ctrkit.cli.common import model_from_arg
from ctrkit.io.plant_file import load_plant
from ctrkit.protocol.teleop import encode_pose, new_session

Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])


def one_run(model, seconds, tip, tangent):
    loop = Loop(model, load_plant())
    master = loop.udp_master()
    loop.start(Q0)
    master.start()
    stop = threading.Event()
    counts = {"udp": 0, "command": 0, "records": 0, "torn": 0, "feedback": 0}

    def flood():  # as fast as it goes: the UDP receiver writes the mailbox
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        session, k = new_session(), 0
        while not stop.is_set():
            k += 1
            a = 1e-6 * (k % 1000)
            sock.sendto(encode_pose(k, tip + a * np.array([1, 1000, 1]), tangent, session=session),
                        ("127.0.0.1", master.port))
            counts["udp"] += 1
        sock.close()

    def commander():  # command() from Python: the second writer
        k = 0
        while not stop.is_set():
            k += 1
            a = -1e-6 * (k % 1000)
            loop.command(tip + a * np.array([1, 1000, 1]), tangent)
            counts["command"] += 1

    def display():  # GUI updates: drain, check, read feedback at 30 Hz
        while not stop.is_set():
            d = loop.drain()
            live = (d["safety"] & _core.SAFETY_FLAGS["stopped"]) == 0
            a = d["master_position"][live, 0] - tip[0]
            err_y = np.abs(d["master_position"][live, 1] - tip[1] - 1000 * a)
            err_z = np.abs(d["master_position"][live, 2] - tip[2] - a)
            counts["torn"] += int(np.sum((err_y > 1e-9) | (err_z > 1e-12)))
            counts["records"] += len(d["time"])
            loop.feedback()
            counts["feedback"] += 1
            time.sleep(1 / 30)

    threads = [threading.Thread(target=f, daemon=True) for f in (flood, commander, display)]
    for t in threads:
        t.start()
    hangs, last, end = 0, loop.cycles, time.time() + seconds
    while time.time() < end:
        time.sleep(1.0)
        if loop.cycles == last:
            hangs += 1
        last = loop.cycles
    stop.set()
    for t in threads:
        t.join(timeout=5)
    master.stop()
    done = threading.Event()
    threading.Thread(target=lambda: (loop.stop(), done.set()), daemon=True).start()
    if not done.wait(5.0):
        hangs += 1
    counts.update(hangs=hangs, cycles=int(loop.cycles), busy=int(loop.mailbox_busy), udp_accepted=int(
        master.stats().accepted))
    return counts


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--run", type=float, default=60.0)
    a = ap.parse_args()
    model = model_from_arg(a.model)  # a model file, or a robot's cached default model
    out = model.evaluate(Q0)
    tip, tangent = out.position[0], out.tangent[0]
    total = {}
    runs = max(1, int(round(a.seconds / a.run)))
    for r in range(runs):
        c = one_run(model, a.run, tip, tangent)
        print(f"run {r + 1}/{runs} ({a.run:.0f} s): {c}", flush=True)
        for k, v in c.items():
            total[k] = total.get(k, 0) + v
    print(f"total {runs * a.run:.0f} s: hangs {total['hangs']}, torn commands {total['torn']} of "
          f"{total['records']} records; UDP packets sent {total['udp']} (accepted {total['udp_accepted']}), "
          f"command() calls {total['command']}, feedback reads {total['feedback']}, cycles {total['cycles']}, "
          f"mailbox reads given up {total['busy']}")


if __name__ == "__main__":
    main()
