"""``ctrkit clearance``: how far the robot's tubes are from a scene's anatomy."""

from __future__ import annotations

import argparse

from ..io import json_text
from .common import UsageError, parse_numbers, scene_path


def add_parser(sub) -> None:
    """Adds ``ctrkit clearance`` to the command parsers ``sub``."""
    p = sub.add_parser("clearance", help="the signed clearance of every tube from a scene's anatomy")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("--joints", required=True, metavar="V1,V2,...", help="joint values, comma separated, SI units")
    p.add_argument("--scene", required=True, metavar="SCENE", help="a scene file with anatomy (docs/scene-format.md)")
    p.add_argument("--json", action="store_true",
                   help="print {clearance, arc_length, tube, radius, point, surface_point, anatomy_point, mesh, "
                        "margin, meets, converged}")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit clearance``; returns its exit status (docs/cli.md)."""
    from pathlib import Path

    from ..clearance import Clearance
    from ..errors import SceneError
    from ..io.scene_file import load_scene
    from ..robot import load_robot

    robot = load_robot(args.robot)
    q = parse_numbers(args.joints, "--joints")
    if len(q) != robot.num_joints:
        raise UsageError(f"--joints: {robot.name} has {robot.num_joints} joints "
                         f"({', '.join(robot.joint_names)}), got {len(q)} values")
    scene = load_scene(scene_path(args.scene))
    if not scene.anatomy:
        raise SceneError(f"{args.scene}: the scene has no anatomy (an 'anatomy:' list of meshes)")
    measure = Clearance(robot, scene)  # reads and checks the meshes: a SceneError names the mesh
    report = measure(q)  # joints outside the limits: an InputError naming them
    if args.json:
        print(json_text.dumps(report.to_json()))
    elif not report.converged:
        print(f"{robot.name}: the exact model did not converge at these joints: no backbone, no clearance")
    else:
        def mm(v):
            return "(" + ", ".join(f"{x * 1e3:.3f}" for x in v) + ") mm"

        verdict = "meets" if report.meets else "does NOT meet"
        print(f"{robot.name} in {scene.name}: clearance {report.clearance * 1e3:.4f} mm "
              f"({'through the wall' if report.clearance < 0 else 'clear'}); {verdict} the scene's "
              f"{report.margin * 1e3:.3f} mm")
        print(f"  at s = {report.arc_length * 1e3:.2f} mm on {report.tube} (outer radius {report.radius * 1e3:.3f} mm)")
        print(f"  backbone point {mm(report.point)}, tube surface {mm(report.surface_point)}")
        print(f"  nearest anatomy point {mm(report.anatomy_point)} on {report.mesh}")
    return 0 if report.meets else 1
