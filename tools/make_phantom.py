#!/usr/bin/env python3
"""Writes phantom scenes: meshes (STL, mm) and the scene file naming them (docs/scene-format.md).

    python tools/make_phantom.py lumen niti6 --joints 0,2,-1,-0.16,-0.2,-0.25 --radius 4 -o phantoms/
        a lumen of one radius (mm) around the robot's backbone at those joints (default:
        its home), from 10 mm before the backbone's start to 10 mm past its tip: the robot
        fits in it there, and other joints reaching the same tip may not (no beads)

    python tools/make_phantom.py lumen-beads niti6 -o python/ctrkit/scenes/
        the bead task inside a bent lumen: a die hangs in a sac where the lumen ends, one
        bead on its face toward the robot, touched 10 mm ahead of the home tip along its
        tangent (the approach pose is the home's); the lumen follows the touch's backbone
        and holds every backbone on the way from the home, 2 mm to spare

    python tools/make_phantom.py chamber dupont2010 -o python/ctrkit/scenes/
        the robot's shipped bead scene inside a closed chamber (the box of every backbone
        the loop's IK commands on the planned visits, 8 mm to spare) with posts (cylinders,
        2 mm radius) standing between the dice where a visit passes them closely (--gap mm,
        default 3, off the nearest tube surface of the visits planned without them), the
        demo's planner confirming that the scene can be done clear (the IK's other
        solutions may pass closer: a larger --gap then)

Every scene is checked once written: its meshes are read back through the scene reader
and, with beads, the robot's home is clear and the demo's planner plans every bead
inside the anatomy (``apps/bead_task.py:plan_visits`` with the loop's anatomy settings).
The scene is DIR/NAME.yaml with its STL files beside it (NAME: --name, default
vessel_ROBOT, lumen_ROBOT or chamber_ROBOT), its clearance --clearance mm (default 0.3).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

import ctrkit
from ctrkit import phantoms
from ctrkit.apps.bead_task import plan_visits, simulate_loop_ik
from ctrkit.clearance import Clearance, loop_anatomy
from ctrkit.control.loop import LoopSettings
from ctrkit.control.trajectory import MasterTrajectory
from ctrkit.ik import ExactIKSolver, ExactKinematics, exact_ik_settings
from ctrkit.io.scene_file import builtin_scene_path, dodecahedron_normals, load_scene

BEAD_RADIUS, INRADIUS = 0.001, 0.005


def _rotation_onto(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation turning unit vector a onto unit vector b (not antiparallel)."""
    v, c = np.cross(a, b), float(a @ b)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _write(out: Path, name: str, header: str, scene: dict, meshes: dict) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    for file, (v, t) in meshes.items():
        phantoms.write_stl(out / file, v, t)
    path = out / f"{name}.yaml"
    path.write_text(header + yaml.safe_dump(scene, sort_keys=False))
    return path


def _check(robot, path: Path) -> None:
    """Reads the scene back, checks the home is clear and plans its beads inside the anatomy."""
    scene = load_scene(path)
    settings = LoopSettings()
    started = time.perf_counter()
    settings.anatomy = loop_anatomy(scene)
    grid_s = time.perf_counter() - started
    home = Clearance(robot, scene, anatomy=settings.anatomy.anatomy)(robot.home())
    print(f"{path}: {settings.anatomy.anatomy.num_triangles} triangles, grid {grid_s:.1f} s; home clearance "
          f"{home.clearance * 1e3:.3f} mm")
    if scene.beads and not home.meets:  # the bead task starts there
        raise SystemExit(f"{path}: the robot's home is not clear: {home.clearance * 1e3:.3f} mm")
    if scene.beads:
        started = time.perf_counter()
        plan = plan_visits(scene, ExactKinematics(robot), robot.home(), settings)
        print(f"  planned {len(plan.touches)} beads inside the anatomy in {time.perf_counter() - started:.1f} s "
              f"({plan.times[-1]:.1f} s of task)")


def lumen(robot, args) -> Path:
    q = robot.home() if args.joints is None else np.array([float(v) for v in args.joints.split(",")])
    name = args.name or f"vessel_{robot.name}"
    scene = {"name": name, "robot": robot.name, "clearance": args.clearance * 1e-3,
             "anatomy": [{"mesh": f"{name}.stl", "units": "mm", "side": "inside"}]}
    header = (f"# A {args.radius:g} mm lumen around {robot.name}'s backbone at joints "
              f"[{', '.join(f'{v:g}' for v in q)}] (tools/make_phantom.py)\n")
    return _write(Path(args.output), name, header, scene,
                  {f"{name}.stl": phantoms.robot_lumen(robot, q, args.radius * 1e-3)})


def lumen_beads(robot, args) -> Path:
    home = robot.home()
    tip = robot.fk(home)
    touch = ExactIKSolver(robot, exact_ik_settings(max_evaluations=400)).solve(
        tip.position + 0.010 * tip.tangent, tip.tangent, home)
    if touch.status != "converged":
        raise SystemExit(f"{robot.name}: the tip cannot advance 10 mm along its home tangent keeping it "
                         f"({touch.status}, {touch.position_error * 1e3:.3f} mm): no lumen phantom for it")
    q_touch = touch.joints
    motion = [home + u * (q_touch - home) for u in np.linspace(0.0, 1.0, 21)]
    at = robot.fk(q_touch)
    sac = (INRADIUS * 1.9, BEAD_RADIUS + INRADIUS)  # the die (circumradius 1.26 inradius) with room
    v, t, _ = phantoms.motion_lumen(robot, q_touch, motion, sac=sac, spacing=0.003, segments=32)
    centre = at.position + (BEAD_RADIUS + INRADIUS) * at.tangent
    rotation = _rotation_onto(dodecahedron_normals()[0], -at.tangent)  # face 0 toward the robot
    name = args.name or f"lumen_{robot.name}"
    scene = {"name": name, "robot": robot.name, "bead_diameter": 2 * BEAD_RADIUS, "clearance": args.clearance * 1e-3,
             "anatomy": [{"mesh": f"{name}.stl", "units": "mm", "side": "inside"}],
             "dice": [{"center": [float(x) for x in centre], "inradius": INRADIUS,
                       "rotation": [[float(x) for x in row] for row in rotation],
                       "post_top": float(centre[2] + sac[0]), "beads": [0]}]}
    header = (f"# The bead task inside a bent lumen for {robot.name} (tools/make_phantom.py lumen-beads): the\n"
              f"# lumen follows the backbone that touches the bead, 10 mm ahead of the home tip, and holds\n"
              f"# every backbone on the way from the home; it opens into a sac where the die hangs.\n")
    return _write(Path(args.output), name, header, scene, {f"{name}.stl": (v, t)})


def chamber(robot, args) -> Path:
    source = builtin_scene_path(f"beads_{robot.name}")
    if source is None:
        raise SystemExit(f"{robot.name}: no shipped bead scene to put in a chamber")
    base = load_scene(source)
    kin = ExactKinematics(robot)
    settings = LoopSettings()
    plan = plan_visits(base, kin, robot.home(), settings)
    # Every backbone the loop's IK commands on the way (one cycle in 5).
    traj = MasterTrajectory(plan.times, plan.positions, plan.tangents)
    at = np.arange(1, int(plan.times[-1] * 1000)) * 1e-3
    mp, mt = traj.sample(at)
    rec = simulate_loop_ik(kin, np.hstack([mp, mt]), robot.home(), settings=settings)
    swept, radii = [], []
    for q in rec["q_desired"][::5]:
        p, r = phantoms.backbone_points(robot, q, 0.002)
        swept.append(p)
        radii.append(r)
    swept, radii = np.vstack(swept), np.concatenate(radii)
    lo, hi = swept.min(axis=0) - 0.008, swept.max(axis=0) + 0.008
    walls = phantoms.box_mesh(lo, hi)
    # Posts between neighbouring dice, vertical, moved off the nearest swept tube surface
    # until `gap` clear of it (close to the visits, not across them).
    centres = np.array([d.center for d in base.dice])
    post_r, gap = 0.002, args.gap * 1e-3
    posts_v, posts_t = [], []
    count = 0
    for i in range(len(centres)):
        for j in range(i + 1, len(centres)):
            xy = 0.5 * (centres[i, :2] + centres[j, :2])
            z0, z1 = lo[2] + 0.002, min(centres[i, 2], centres[j, 2]) + 0.01
            for _ in range(200):
                # The tube surfaces' distance from the capped post.
                side = np.maximum(np.linalg.norm(swept[:, :2] - xy, axis=1) - post_r, 0.0)
                cap = np.maximum(np.maximum(z0 - swept[:, 2], swept[:, 2] - z1), 0.0)
                d = np.hypot(side, cap) - radii
                k = int(np.argmin(d))
                if d[k] >= gap:
                    break
                away = xy - swept[k, :2]
                xy = xy + 0.0005 * away / max(np.linalg.norm(away), 1e-9)
            if np.any(xy < lo[:2] + post_r + 0.002) or np.any(xy > hi[:2] - post_r - 0.002):
                continue  # pushed out of the chamber: no post between these two
            v, t = phantoms.cylinder_mesh([xy[0], xy[1], z0], [xy[0], xy[1], z1], post_r, segments=24)
            posts_t.append(t + sum(len(pv) for pv in posts_v))
            posts_v.append(v)
            count += 1
    name = args.name or f"chamber_{robot.name}"
    scene = {"name": name, "robot": robot.name, "bead_diameter": base.bead_diameter,
             "clearance": args.clearance * 1e-3,
             "anatomy": [{"mesh": f"{name}.stl", "units": "mm", "side": "inside"}]
             + ([{"mesh": f"{name}_posts.stl", "units": "mm", "side": "outside"}] if count else []),
             "dice": [{"center": [float(x) for x in d.center], "inradius": float(d.inradius),
                       "rotation": [[float(x) for x in row] for row in d.rotation], "post_top": float(d.post_top),
                       "beads": [int(f) for f in d.faces]} for d in base.dice]}
    meshes = {f"{name}.stl": walls}
    if count:
        meshes[f"{name}_posts.stl"] = (np.vstack(posts_v), np.vstack(posts_t))
    header = (f"# {robot.name}'s bead scene ({source.name}) inside a chamber with {count} posts between the dice\n"
              f"# (tools/make_phantom.py chamber): the chamber is the box of every backbone the loop's IK\n"
              f"# commands on the planned visits, 8 mm to spare; the posts stand 3 mm off those backbones.\n")
    return _write(Path(args.output), name, header, scene, meshes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["lumen", "lumen-beads", "chamber"])
    p.add_argument("robot")
    p.add_argument("--joints", help="lumen: joints whose backbone it follows (default: the robot's home)")
    p.add_argument("--radius", type=float, default=4.0, help="lumen: radius, mm (default 4)")
    p.add_argument("--clearance", type=float, default=0.3, help="the scene's clearance, mm (default 0.3)")
    p.add_argument("--gap", type=float, default=3.0,
                   help="chamber: how far the posts stand off the visits' tube surfaces, mm (default 3)")
    p.add_argument("--name", help="scene name (default vessel_ROBOT, lumen_ROBOT, chamber_ROBOT)")
    p.add_argument("-o", "--output", required=True, help="folder for NAME.yaml and its STL files")
    args = p.parse_args(argv)
    robot = ctrkit.load_robot(args.robot)
    if args.joints is not None and len(args.joints.split(",")) != robot.num_joints:
        p.error(f"--joints: {robot.name} has {robot.num_joints} joints")
    path = {"lumen": lumen, "lumen-beads": lumen_beads, "chamber": chamber}[args.kind](robot, args)
    print(f"wrote {path}")
    _check(robot, path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
