#!/usr/bin/env python3
"""Writes a phantom scene: a mesh (STL, mm) and the scene file naming it (docs/scene-format.md).

    python tools/make_phantom.py lumen niti6 --joints 0,2,-1,-0.16,-0.2,-0.25 --radius 4 -o phantoms/
        a bent lumen around the robot's backbone at those joints (default: its home), radius
        in mm, from 10 mm before the backbone's start to 10 mm past its tip: the robot fits
        in it there, and other joints reaching the same tip may not

The scene is written as DIR/NAME.yaml with DIR/NAME.stl (NAME: --name, default
lumen_ROBOT), its clearance --clearance mm (default 0.3).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

import ctrkit
from ctrkit import phantoms


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["lumen"])
    p.add_argument("robot")
    p.add_argument("--joints", help="joints whose backbone the lumen follows (default: the robot's home)")
    p.add_argument("--radius", type=float, default=4.0, help="lumen radius, mm (default 4)")
    p.add_argument("--clearance", type=float, default=0.3, help="the scene's clearance, mm (default 0.3)")
    p.add_argument("--name", help="scene name (default lumen_ROBOT)")
    p.add_argument("-o", "--output", required=True, help="folder for NAME.yaml and NAME.stl")
    args = p.parse_args(argv)
    robot = ctrkit.load_robot(args.robot)
    q = robot.home() if args.joints is None else np.array([float(v) for v in args.joints.split(",")])
    if q.shape != (robot.num_joints,):
        p.error(f"--joints: {robot.name} has {robot.num_joints} joints")
    name = args.name or f"lumen_{robot.name}"
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    phantoms.write_stl(out / f"{name}.stl", *phantoms.robot_lumen(robot, q, args.radius * 1e-3))
    scene = {"name": name, "robot": robot.name, "clearance": args.clearance * 1e-3,
             "anatomy": [{"mesh": f"{name}.stl", "units": "mm", "side": "inside"}]}
    header = (f"# A {args.radius:g} mm lumen around {robot.name}'s backbone at joints "
              f"[{', '.join(f'{v:g}' for v in q)}] (tools/make_phantom.py)\n")
    (out / f"{name}.yaml").write_text(header + yaml.safe_dump(scene, sort_keys=False))
    print(f"wrote {out / (name + '.yaml')} and {out / (name + '.stl')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
