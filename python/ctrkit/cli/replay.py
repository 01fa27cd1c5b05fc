"""``ctrkit replay``: a recorded master trajectory (CSV) through the 1 kHz loop."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io import json_text
from .common import UsageError, add_ik_argument, kinematics_from_arg, parse_numbers


def add_parser(sub) -> None:
    """Adds ``ctrkit replay`` to the command parsers ``sub``."""
    p = sub.add_parser("replay", help="replay a recorded master trajectory (CSV) through the 1 kHz loop")
    p.add_argument("trajectory", metavar="CSV", help="time_s,x,y,z,tx,ty,tz (e.g. a recorded master.csv)")
    p.add_argument("--robot", metavar="ROBOT|MODEL",
                   help="the robot (built-in name or YAML file) or model file to replay on; default: the one the "
                        "recording names (recording.json beside the CSV), which a given one must match")
    add_ik_argument(p)
    p.add_argument("--seed", metavar="Q1,...", help="start joints (default: the robot's home)")
    p.add_argument("--output", default="replay-report", metavar="DIR")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def _kinematics(args):
    """What the replay runs on: --robot, else the robot the recording names; a robot that is not the
    recording's (another hash) is refused."""
    from ..errors import InputError
    from ..io.recording_file import read_recording_info

    info = read_recording_info(args.trajectory)
    if args.robot is None and info is None:
        raise UsageError(f"{args.trajectory}: no recording.json beside it says which robot made it: give --robot")
    try:
        model = kinematics_from_arg(args.robot if args.robot is not None else info.source, args.ik)
    except InputError as exc:
        if args.robot is not None:
            raise
        raise InputError(f"{info.path}: the recording's robot {info.source}: {exc} (give --robot)") from None
    if info is not None and model.robot.hash != info.robot_hash:
        given = f"--robot {args.robot}" if args.robot is not None else f"{info.source} as it is now"
        raise InputError(f"{args.trajectory}: recorded on robot {info.robot_name!r} (hash {info.robot_hash[:12]}), "
                         f"not on {model.robot.name!r} (hash {model.robot.hash[:12]}, {given}): replay it on the "
                         "robot it was recorded on")
    return model


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit replay``; returns its exit status (docs/cli.md)."""
    import numpy as np

    from ..apps.replay import replay
    from ..control.loop import Loop
    from ..control.trajectory import from_csv

    traj = from_csv(args.trajectory)  # read first: a broken file is refused before any model is fitted
    model = _kinematics(args)
    robot = model.robot
    q0 = robot.home()
    if args.seed:
        q0 = np.array(parse_numbers(args.seed, "--seed"))
        if len(q0) != robot.num_joints:
            raise UsageError(f"--seed: {robot.name} has {robot.num_joints} joints, got {len(q0)} values")
        err = robot.core.check_joints(q0, True)
        if err:
            raise UsageError(f"--seed: {err}")
    out = Path(args.output)
    summary = replay(Loop(model), traj, q0, out)
    if args.json:
        print(json_text.dumps(summary))
    else:
        if summary["tracking_error_rms_mm"] is None:
            tracking = "no cycle had a master command (all refused)"
        else:
            tracking = (f"tracking error RMS {summary['tracking_error_rms_mm']:.3f} mm, "
                        f"max {summary['tracking_error_max_mm']:.3f} mm")
        print(f"replayed {traj.duration:.2f} s ({summary['cycles']} cycles): {tracking}; "
              f"lateness median {summary['lateness_median_us']:.0f} us, p99 {summary['lateness_p99_us']:.0f} us; "
              f"telemetry in {out / 'telemetry.csv'}")
    return 0
