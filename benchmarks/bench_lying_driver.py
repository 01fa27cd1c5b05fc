"""How fast the loop catches a motor driver that lies (docs/actuator-protocol.md,
"Believed only within bounds"): the example driver, started with --misbehave,
lies from 1 s after its first command; the loop follows a 2 Hz, 5 mm master
sinusoid on dupont2010 with the exact-model IK. For each lie it prints when the
lie first shows in the telemetry (the measured joints and velocities the loop
received), when the named flag first holds the robot, and the difference.

    python benchmarks/bench_lying_driver.py [--runs N]

Onsets: limits, the first cycle with a joint beyond its limit; velocity, the first
with |v| > 1e6; stuck, the first cycle after which the measured joints never
change again.
"""

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import ctrkit
from ctrkit import _core
from ctrkit.control import ExternalActuators, Loop, sinusoid
from ctrkit.ik import ExactKinematics

DRIVER = Path(__file__).resolve().parents[1] / "examples" / "actuator_driver" / "emulate_motors.py"
FLAGS = {"limits": "joint_range", "stuck": "following_error", "velocity": "velocity"}


def onset(lie: str, d: np.ndarray, limits: np.ndarray) -> float:
    q, v = d["q_measured"], d["v_measured"]
    if lie == "limits":
        bad = np.any((q < limits[:, 0]) | (q > limits[:, 1]), axis=1)
    elif lie == "velocity":
        bad = np.any(np.abs(v) > 1e6, axis=1)
    else:
        changed = np.flatnonzero(np.any(q[1:] != q[:-1], axis=1))
        return float(d["time"][changed[-1] + 1]) if changed.size else float("nan")
    hit = np.flatnonzero(bad)
    return float(d["time"][hit[0]]) if hit.size else float("nan")


def run(lie: str, robot) -> tuple:
    loop = Loop(ExactKinematics(robot), actuators=ExternalActuators())
    q0 = robot.home()
    tip = robot.fk(q0)
    loop.set_trajectory(sinusoid(tip.position, tip.tangent, [1.0, 0.0, 0.0], 0.005, 2.0, 3.0))
    cmd = [sys.executable, str(DRIVER), "--port", str(loop.port), "--secret", f"{loop.secret:x}",
           "--misbehave", lie]
    driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        loop.start(q0, plant_wait_s=30.0)
        time.sleep(3.0)
        loop.stop()
    finally:
        driver.terminate()
        driver.wait(timeout=30)
    d = loop.drain()
    bit = _core.SAFETY_FLAGS[FLAGS[lie]]
    flagged = np.flatnonzero(d["safety"] & bit)
    t_flag = float(d["time"][flagged[0]]) if flagged.size else float("nan")
    others = sorted(n for n, b in _core.SAFETY_FLAGS.items() if b & _core.SAFETY_PLANT_FAULTS and b != bit
                    and np.any(d["safety"] & b))
    return onset(lie, d, robot.joint_limits), t_flag, others, shlex.join(cmd[1:2] + ["--misbehave", lie])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs per lie")
    args = ap.parse_args()
    robot = ctrkit.load_robot("dupont2010")
    print(f"{'lie':<10}{'flag':<17}{'onset s':>9}{'flagged s':>11}{'latency ms':>12}  other plant flags")
    for lie in FLAGS:
        for _ in range(args.runs):
            t0, t1, others, _cmd = run(lie, robot)
            print(f"{lie:<10}{FLAGS[lie]:<17}{t0:9.3f}{t1:11.3f}{1e3 * (t1 - t0):12.1f}  {', '.join(others) or '-'}")


if __name__ == "__main__":
    main()
