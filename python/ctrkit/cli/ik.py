"""``ctrkit ik``: joints for a desired tip position and tangent."""

from __future__ import annotations

import argparse
import math
import sys

from ..io import json_text
from .common import UsageError, add_ik_argument, kinematics_from_arg, parse_numbers


def add_parser(sub) -> None:
    """Adds ``ctrkit ik`` to the command parsers ``sub``."""
    p = sub.add_parser("ik", help="inverse kinematics: joints for a tip position and tangent")
    p.add_argument("model", metavar="ROBOT|MODEL",
                   help="a robot (built-in name or YAML) or a model file; with --ik model a robot's "
                        "cached default model is fitted on first use")
    p.add_argument("--position", required=True, metavar="X,Y,Z", help="desired tip position, m")
    p.add_argument("--tangent", required=True, metavar="TX,TY,TZ", help="desired tip tangent")
    p.add_argument("--seed", metavar="Q1,...", help="start joints (default: the robot's home, with restarts)")
    p.add_argument("--exact", action="store_true",
                   help="with the fitted model: finish on the exact model (no approximation error)")
    add_ik_argument(p)
    p.add_argument("--max-iterations", type=int, default=50, metavar="N",
                   help="model IK: iterations; exact IK: 8 N exact FK evaluations (default 50: 400)")
    p.add_argument("--json", action="store_true",
                   help="print {joints, position, tangent, position_error, angle_error, iterations, evaluations, status, ik}")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit ik``; returns its exit status (docs/cli.md)."""
    import numpy as np

    from ..ik import ExactIKSolver, ExactKinematics, IKSettings, IKSolver, exact_ik_settings

    if not 1 <= args.max_iterations <= 10000:
        raise UsageError("--max-iterations must be in [1, 10000]")
    position = parse_numbers(args.position, "--position")
    tangent = parse_numbers(args.tangent, "--tangent")
    if len(position) != 3 or len(tangent) != 3:
        raise UsageError("--position and --tangent take 3 values each")
    if math.hypot(*tangent) < 1e-9:
        raise UsageError("--tangent must not be zero")
    model = kinematics_from_arg(args.model, args.ik, loop=False)  # auto falls back to exact per target
    robot = model.robot
    exact_ik = isinstance(model, ExactKinematics)
    seed = None
    if args.seed:
        seed = parse_numbers(args.seed, "--seed")
        if len(seed) != robot.num_joints:
            raise UsageError(f"--seed: {robot.name} has {robot.num_joints} joints "
                             f"({', '.join(robot.joint_names)}), got {len(seed)} values")
    if exact_ik:
        solver = ExactIKSolver(robot, exact_ik_settings(max_evaluations=8 * args.max_iterations))
    else:
        settings = IKSettings()
        settings.max_iterations = args.max_iterations
        solver = IKSolver(model, settings)
    res = solver.solve(np.array(position), np.array(tangent), seed, exact=args.exact)
    if args.ik == "auto" and not exact_ik:
        # auto keeps the fitted model only where it claims validity: a converged
        # answer inside its fitted domain. Else the exact model's IK (it says why).
        inside = bool(model.in_domain(res.joints)[0])
        if not inside or res.status != "converged":
            why = ("its answer lies outside the model's fitted domain" if not inside
                   else f"the model IK ended {res.status}")
            print(f"ctrkit: --ik auto: {why}: the exact model's IK", file=sys.stderr)
            exact_ik = True
            solver = ExactIKSolver(robot, exact_ik_settings(max_evaluations=8 * args.max_iterations))
            res = solver.solve(np.array(position), np.array(tangent), seed)
    if args.json:
        out = res.to_json()
        out["ik"] = "exact" if exact_ik else "model"
        print(json_text.dumps(out))
    else:
        on = "exact model" if (args.exact or exact_ik) else "real-time model"
        how = "exact-model IK" if exact_ik else "model IK"
        cost = f"{res.iterations} iterations, {res.evaluations} {'exact FK solves' if exact_ik else 'model evaluations'}"
        print(f"{robot.name}: {res.status} after {cost} ({res.microseconds:.0f} us, {how})")
        for name, v in zip(robot.joint_names, res.joints):
            unit = "rad" if name in robot.joint_names[:robot.num_tubes] else "m"
            print(f"  {name:8s} = {v: .6f} {unit}")
        print(f"tip on the {on} (mm): {res.position[0] * 1e3:.4f} {res.position[1] * 1e3:.4f} "
              f"{res.position[2] * 1e3:.4f}")
        print(f"errors: position {res.position_error * 1e3:.6f} mm, tangent {math.degrees(res.angle_error):.6f} deg")
    return 0 if res.status == "converged" else 1
