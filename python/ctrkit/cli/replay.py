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
    p.add_argument("--model", default="dupont2010", metavar="ROBOT|MODEL")
    add_ik_argument(p)
    p.add_argument("--seed", metavar="Q1,...", help="start joints (default: the robot's home)")
    p.add_argument("--output", default="replay-report", metavar="DIR")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit replay``; returns its exit status (docs/cli.md)."""
    import numpy as np

    from ..apps.replay import replay
    from ..control.loop import Loop
    from ..control.trajectory import from_csv

    model = kinematics_from_arg(args.model, args.ik)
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
