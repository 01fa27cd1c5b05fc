"""An example actuator driver: a separate process that emulates a motor
controller and plugs into ctrkit's loop as its plant, over the actuator
protocol (docs/actuator-protocol.md).

    python examples/actuator_driver/emulate_motors.py --port PORT --secret HEX [--robot dupont2010]
        [--plant FILE] [--joints Q1,...] [--seconds N] [--misbehave limits|stuck|velocity]

Run `ctrkit demo --plant external` (or any ctrkit.control.Loop with
ExternalActuators) first: it prints the line that starts this driver, with the
port and the run's secret, which every state packet must carry. The driver
then announces itself with state packets every 10 ms until commands arrive, and
from then on answers each command packet with the new state. The "motors" are
ctrkit's own simulated joints (the same dynamics as the simulated plant),
stepped by each command's acceleration for its dt; each state packet is stamped
with the motors' own (simulated) time. A real driver would send its encoders and
velocities instead and servo its amplifiers on q_desired or the acceleration;
like this one it should brake when the loop holds or falls silent.

--misbehave makes the driver lie, from 1 s after its first command, so that
the loop's checks can be seen at work (docs/actuator-protocol.md):
  limits    reports the last translation joint 0.2 m beyond its upper limit;
  stuck     ignores every command: the motors stop where they are (velocity 0);
  velocity  reports velocities of 1e12.
"""

import argparse
import os
import socket
import sys
import time

import numpy as np

from ctrkit import _core, load_robot
from ctrkit.io.plant_file import load_plant
from ctrkit.protocol.actuator import PACKET_SIZE, decode_command, encode_state
from ctrkit.protocol.teleop import new_session

SILENCE_S = 0.05  # no command for this long: brake


def _realtime_if_permitted():
    """A motor driver runs at real-time priority when it may (below the loop's)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
        return True
    except (AttributeError, PermissionError, OSError):
        return False


MISBEHAVIOURS = ("limits", "stuck", "velocity")
MISBEHAVE_AFTER_S = 1.0  # after the first command


def run(port, secret, robot_name="dupont2010", plant_file=None, joints=None, seconds=None, host="127.0.0.1",
        log=None, misbehave=None):
    if misbehave is not None and misbehave not in MISBEHAVIOURS:
        raise ValueError(f"misbehave must be one of {', '.join(MISBEHAVIOURS)}, got {misbehave!r}")
    realtime = _realtime_if_permitted()
    robot = load_robot(robot_name)
    motors = _core.SimulatedJoints(robot.core, load_plant(plant_file))
    q0 = np.asarray(joints if joints is not None else robot.home(), dtype=float)
    motors.reset(q0)
    n = robot.num_joints
    session, sequence, last_command = new_session(), 0, 0
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.01)
    loop_addr = (host, port)
    start = time.monotonic()
    last_rx = first_command = None
    commands = bad = 0
    sim_time = 0.0  # the motors' clock: the state packets' timestamps
    upper = float(robot.joint_limits[-1, 1])  # the last joint's upper limit

    def lying() -> bool:
        return misbehave is not None and first_command is not None and sim_time - first_command >= MISBEHAVE_AFTER_S

    def send_state():
        nonlocal sequence
        sequence += 1
        q, v = motors.measured(), motors.velocity()
        if lying() and misbehave == "limits":
            q[-1] = upper + 0.2
        elif lying() and misbehave == "velocity":
            v = np.full(n, 1e12)
        elif lying() and misbehave == "stuck":
            v = np.zeros(n)
        sock.sendto(encode_state(session, sequence, q, v, int(sim_time * 1e9), command_sequence=last_command,
                                 key=secret), loop_addr)

    def step(acceleration, dt):
        nonlocal sim_time
        sim_time += dt
        if not (lying() and misbehave == "stuck"):
            motors.step(acceleration, dt)

    send_state()
    while seconds is None or time.monotonic() - start < seconds:
        try:
            data, _ = sock.recvfrom(PACKET_SIZE + 64)
        except socket.timeout:
            if last_rx is None or time.monotonic() - last_rx > SILENCE_S:
                step(np.zeros(n), 0.01)  # not commanded: brake (coast under friction)
                send_state()  # and keep announcing ourselves
            continue
        try:
            cmd = decode_command(data, n)
        except ValueError:
            bad += 1
            continue
        if cmd["session"] != session or cmd["sequence"] <= last_command:
            bad += 1
            continue
        last_command, last_rx = cmd["sequence"], time.monotonic()
        if first_command is None:
            first_command = sim_time
        step(np.array(cmd["acceleration"]), cmd["dt"])  # the loop's PID output (0 when it lost us)
        commands += 1
        send_state()
    sock.close()
    if log:
        print(f"emulate_motors: {commands} commands applied, {bad} refused; SCHED_FIFO {realtime}", file=log)
    return commands, bad


def _numbers(text):
    return [float(v) for v in text.split(",")]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, required=True, help="the loop's actuator port")
    ap.add_argument("--secret", type=lambda text: int(text, 16), required=True,
                    help="the run's secret (hex) that ctrkit printed: the loop takes no state packet without it")
    ap.add_argument("--misbehave", choices=MISBEHAVIOURS,
                    help="lie from 1 s after the first command (limits, stuck, velocity), to see the loop's checks")
    ap.add_argument("--robot", default="dupont2010")
    ap.add_argument("--plant", help="plant file of the emulated motors (default: the built-in one)")
    ap.add_argument("--joints", type=_numbers, help="start joints (default: the robot's home)")
    ap.add_argument("--seconds", type=float, help="stop after this long (default: run until killed)")
    a = ap.parse_args()
    try:
        run(a.port, a.secret, a.robot, a.plant, a.joints, a.seconds, a.host, log=sys.stderr, misbehave=a.misbehave)
    except KeyboardInterrupt:
        pass
