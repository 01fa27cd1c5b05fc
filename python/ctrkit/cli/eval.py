"""``ctrkit eval``: a saved model at one joint vector, against the exact model."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ..io import json_text
from .common import UsageError, parse_numbers


def add_parser(sub) -> None:
    """Adds ``ctrkit eval`` to the command parsers ``sub``."""
    p = sub.add_parser("eval", help="evaluate a saved model at one joint vector")
    p.add_argument("model", metavar="FILE")
    p.add_argument("--joints", required=True, metavar="V1,V2,...")
    p.add_argument("--json", action="store_true", help="print {position, tangent}")
    p.set_defaults(func=run)


def _model_and_joints(args):
    from ..model import load_model

    model = load_model(args.model)
    q = parse_numbers(args.joints, "--joints")
    robot = model.robot
    if len(q) != robot.num_joints:
        raise UsageError(f"--joints: {robot.name} has {robot.num_joints} joints "
                         f"({', '.join(robot.joint_names)}), got {len(q)} values")
    err = robot.core.check_joints(np.array(q), True)
    if err:
        raise UsageError(f"--joints: {err}")
    return model, np.array(q)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit eval``; returns its exit status (docs/cli.md)."""
    model, q = _model_and_joints(args)
    out = model.evaluate(q)
    p, t = out.position[0], out.tangent[0]
    if args.json:
        print(json_text.dumps({"position": [float(v) for v in p], "tangent": [float(v) for v in t]}))
        return 0
    exact = model.robot.fk(q)
    ep = np.linalg.norm(p - exact.position) * 1e3
    ea = math.degrees(math.atan2(np.linalg.norm(np.cross(t, exact.tangent)), float(np.dot(t, exact.tangent))))
    print(f"model tip position (mm): {p[0] * 1e3:10.4f} {p[1] * 1e3:10.4f} {p[2] * 1e3:10.4f}")
    print(f"model tip tangent      : {t[0]:10.6f} {t[1]:10.6f} {t[2]:10.6f}")
    print(f"exact model differs by : {ep:.4f} mm, {ea:.4f} deg")
    return 0
