"""CLI command ``ik``: joints for a desired tip position and tangent."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .cli_common import UsageError, parse_numbers


def add_commands(sub) -> None:
    p = sub.add_parser("ik", help="inverse kinematics: joints for a tip position and tangent")
    p.add_argument("model", metavar="MODEL",
                   help="a model file, or a robot (built-in name or YAML): its cached default model, "
                        "fitted on first use")
    p.add_argument("--position", required=True, metavar="X,Y,Z", help="desired tip position, m")
    p.add_argument("--tangent", required=True, metavar="TX,TY,TZ", help="desired tip tangent")
    p.add_argument("--seed", metavar="Q1,...", help="start joints (default: the robot's home, with restarts)")
    p.add_argument("--exact", action="store_true", help="finish on the exact model (no approximation error)")
    p.add_argument("--max-iterations", type=int, default=50, metavar="N")
    p.add_argument("--json", action="store_true",
                   help="print {joints, position, tangent, position_error, angle_error, iterations, status}")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("teleop", help="live teleoperation in the browser (viser): virtual master, 1 kHz loop")
    p.add_argument("model", metavar="ROBOT|MODEL", nargs="?", default="dupont2010",
                   help="a model file, or a robot (its cached default model); default dupont2010")
    p.add_argument("--port", type=int, default=8080, help="web page port on 127.0.0.1 (default 8080)")
    p.add_argument("--udp-port", type=int, metavar="N",
                   help="also take a network master on 127.0.0.1:N (docs/teleop-protocol.md; 0: any free port)")
    p.add_argument("--udp-address", default="127.0.0.1", metavar="ADDR",
                   help="address of the network master input (default loopback; others need --allow-remote)")
    p.add_argument("--allow-remote", action="store_true", help="allow --udp-address off the loopback")
    p.add_argument("--record", metavar="DIR", help="record the session: DIR/master.csv (replayable) and "
                                                    "DIR/telemetry.csv")
    p.set_defaults(func=cmd_teleop)

    p = sub.add_parser("replay", help="replay a recorded master trajectory (CSV) through the 1 kHz loop")
    p.add_argument("trajectory", metavar="CSV", help="time_s,x,y,z,tx,ty,tz (e.g. a recorded master.csv)")
    p.add_argument("--model", default="dupont2010", metavar="ROBOT|MODEL")
    p.add_argument("--seed", metavar="Q1,...", help="start joints (default: the robot's home)")
    p.add_argument("--output", default="replay-report", metavar="DIR")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_replay)


def _model(arg: str):
    from .model import cached_model, load_model
    from .robot import load_robot

    path = Path(arg)
    if path.is_file() and path.suffix not in (".yaml", ".yml"):
        return load_model(path)
    robot = load_robot(arg)
    return cached_model(robot, on_fit=lambda p: print(
        f"ctrkit: fitting the default model of {robot.name} once (cached in {p})", file=sys.stderr))


def cmd_ik(args: argparse.Namespace) -> int:
    import numpy as np

    from .ik import IKSettings, IKSolver

    if not 1 <= args.max_iterations <= 10000:
        raise UsageError("--max-iterations must be in [1, 10000]")
    position = parse_numbers(args.position, "--position")
    tangent = parse_numbers(args.tangent, "--tangent")
    if len(position) != 3 or len(tangent) != 3:
        raise UsageError("--position and --tangent take 3 values each")
    if math.hypot(*tangent) < 1e-9:
        raise UsageError("--tangent must not be zero")
    model = _model(args.model)
    robot = model.robot
    seed = None
    if args.seed:
        seed = parse_numbers(args.seed, "--seed")
        if len(seed) != robot.num_joints:
            raise UsageError(f"--seed: {robot.name} has {robot.num_joints} joints "
                             f"({', '.join(robot.joint_names)}), got {len(seed)} values")
    settings = IKSettings()
    settings.max_iterations = args.max_iterations
    solver = IKSolver(model, settings)
    res = solver.solve(np.array(position), np.array(tangent), seed, exact=args.exact)
    if args.json:
        print(json.dumps(res.to_json()))
    else:
        on = "exact model" if args.exact else "real-time model"
        print(f"{robot.name}: {res.status} in {res.iterations} iterations ({res.microseconds:.0f} us)")
        for name, v in zip(robot.joint_names, res.joints):
            unit = "rad" if name in robot.joint_names[:robot.num_tubes] else "m"
            print(f"  {name:8s} = {v: .6f} {unit}")
        print(f"tip on the {on} (mm): {res.position[0] * 1e3:.4f} {res.position[1] * 1e3:.4f} "
              f"{res.position[2] * 1e3:.4f}")
        print(f"errors: position {res.position_error * 1e3:.6f} mm, tangent {math.degrees(res.angle_error):.6f} deg")
    return 0 if res.status == "converged" else 1


def cmd_teleop(args: argparse.Namespace) -> int:
    from .scene import builtin_scene_path, load_scene
    from .viewer import run_teleop

    if not 1 <= args.port <= 65535:
        raise UsageError("--port must be in [1, 65535]")
    if args.udp_port is not None and not 0 <= args.udp_port <= 65535:
        raise UsageError("--udp-port must be in [0, 65535]")
    model = _model(args.model)
    path = builtin_scene_path(f"beads_{model.robot.name}")
    run_teleop(model, load_scene(path) if path else None, args.port, args.udp_port, args.record,
               args.udp_address, args.allow_remote)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    import numpy as np

    from .bead_task import write_telemetry_csv
    from .master import from_csv, run_scripted

    model = _model(args.model)
    robot = model.robot
    traj = from_csv(args.trajectory)
    q0 = robot.home()
    if args.seed:
        q0 = np.array(parse_numbers(args.seed, "--seed"))
        if len(q0) != robot.num_joints:
            raise UsageError(f"--seed: {robot.name} has {robot.num_joints} joints, got {len(q0)} values")
        err = robot.core.check_joints(q0, True)
        if err:
            raise UsageError(f"--seed: {err}")
    loop, tel = run_scripted(model, traj, q0)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    write_telemetry_csv(out / "telemetry.csv", tel, robot)
    live = (tel["safety"] & (1 | 2 | 16)) == 0  # cycles that had a master command
    err = np.linalg.norm(tel["slave_position"][live] - tel["master_position"][live], axis=1)
    summary = {"cycles": int(loop.cycles), "duration_s": traj.duration,
               "tracking_error_rms_mm": float(np.sqrt(np.mean(err ** 2)) * 1e3),
               "tracking_error_max_mm": float(err.max() * 1e3),
               "lateness_median_us": float(np.median(tel["lateness_us"])),
               "lateness_p99_us": float(np.percentile(tel["lateness_us"], 99)),
               "deadline_misses": int(loop.deadline_misses), "sched_fifo": bool(loop.realtime_granted)}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"replayed {traj.duration:.2f} s ({summary['cycles']} cycles): tracking error RMS "
              f"{summary['tracking_error_rms_mm']:.3f} mm, max {summary['tracking_error_max_mm']:.3f} mm; "
              f"lateness median {summary['lateness_median_us']:.0f} us, p99 {summary['lateness_p99_us']:.0f} us; "
              f"telemetry in {out / 'telemetry.csv'}")
    return 0
