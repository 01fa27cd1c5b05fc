"""Lays out a built-in bead scene (python/ctrkit/scenes/beads_ROBOT.yaml) for a robot.

    python tools/make_bead_scene.py [--robot dupont2010] [--seed N] [--ik exact|model]

Three dodecahedral dice with beads (three a die where the robot's tangents span
the faces around a vertex, else two or one), every bead touchable along its face
normal and approachable from 10 mm back, in the robot's stable workspace, checked
on the exact model, and the whole scene planned as ``ctrkit demo`` plans it (the
loop's IK stage simulated over every move with every budget the loop may get; a die
with a bead the loop would lose is laid out again: ctrkit.apps.bead_scene.make_scene). ``--ik exact`` (default)
solves the beads with the exact-model IK (no fit); ``--ik model`` with the robot's
cached real-time model (fitted once), so every bead is also inside its domain.
Robots without a shipped scene get one laid out the same way on first use
(``default_scene``).
"""

import argparse
from pathlib import Path

import numpy as np

import ctrkit
from ctrkit.apps.bead_scene import make_scene
from ctrkit.fitting import cached_model
from ctrkit.ik import ExactKinematics, IKSolver, ik_solver_for

ap = argparse.ArgumentParser()
ap.add_argument("--robot", default="dupont2010")
ap.add_argument("--seed", type=int, default=7)
ap.add_argument("--ik", choices=("exact", "model"), default="exact")
args = ap.parse_args()
robot = ctrkit.load_robot(args.robot)
solver = ik_solver_for(ExactKinematics(robot)) if args.ik == "exact" else IKSolver(cached_model(robot))
scene = make_scene(robot, solver, np.random.default_rng(args.seed))
out = Path(__file__).resolve().parents[1] / "python" / "ctrkit" / "scenes" / f"beads_{robot.name}.yaml"
title = ("The bead task of Dupont et al. (ICRA 2010), Fig. 7, laid out for" if robot.name == "dupont2010"
         else "The bead task (Dupont et al., ICRA 2010, Fig. 7) laid out for")
out.write_text(f"# {title} {robot.name} by\n"
               f"# tools/make_bead_scene.py --robot {robot.name} --seed {args.seed} --ik {args.ik}. "
               "Format: docs/scene-format.md.\n" + scene.to_yaml())
print(f"wrote {out}: {len(scene.beads)} beads")
for b in scene.beads:
    print(f"  die {b.die} face {b.face:2d}: centre {np.round(b.center * 1e3, 2)} mm, normal {np.round(b.normal, 3)}")
