"""Lays out the phantom of the example design study (phantom.yaml beside this file).

    python examples/design/make_phantom.py [--seed 7] [--dice 10] [--keep-reachable 1]

The beads are placed where a design from the study's own space can touch them:
tubes of curvature 19, 33 and 13 1/m over curved lengths of 40, 32 and 34 mm on
sizes od160, od110 and od076 (straight lengths 225, 300 and 450 mm), snap-free with
a margin of 0.1, whose tip reaches further out to the side than niti6's.
``ctrkit.apps.bead_scene.make_scene`` lays out `--dice` dice for that design (every
bead touched and approached on the exact model); the study's own evaluation then
says which beads niti6 reaches, and the phantom keeps the dice niti6 does not reach
and `--keep-reachable` of those it does; the demo's planner is run over it for the
layout design (a die it would lose is dropped). So the study's space holds a design
that reaches every bead and niti6 reaches few; which design the study finds is its own.
"""

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from ctrkit.apps.bead_scene import make_scene
from ctrkit.apps.bead_task import PlanError, plan_visits
from ctrkit.design import TubeDesign, design_robot_data, evaluate_robot, setup_problem
from ctrkit.ik import ExactKinematics, ik_solver_for
from ctrkit.io.robot_file import json_safe, parse_robot
from ctrkit.io.scene_file import Scene
from ctrkit.io.study_file import read_study
from ctrkit.robot import Robot, load_robot

HERE = Path(__file__).resolve().parent
LAYOUT = (TubeDesign(19.0, 0.040, 0.225, "od160"), TubeDesign(33.0, 0.032, 0.300, "od110"),
          TubeDesign(13.0, 0.034, 0.450, "od076"))

ap = argparse.ArgumentParser()
ap.add_argument("--seed", type=int, default=7)
ap.add_argument("--dice", type=int, default=10)
ap.add_argument("--keep-reachable", type=int, default=1)
args = ap.parse_args()
study = read_study(HERE / "study.yaml")
base = load_robot(study.robot)
robot = Robot(parse_robot(json_safe(design_robot_data(base.spec.canonical, study.catalogue, LAYOUT, "phantom-layout")),
                          "the phantom's layout design"))
scene = make_scene(robot, ik_solver_for(ExactKinematics(robot)), np.random.default_rng(args.seed), dice=args.dice,
                   plan=False)


def reached_by(r, sc):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.yaml"
        path.write_text(sc.to_yaml())
        problem = setup_problem(dataclasses.replace(study, scene=str(path)))
        return np.array([c == "1" for c in evaluate_robot(problem, r)["reached_mask"]])


by_base = reached_by(base, scene)
dice_of = np.array([b.die for b in scene.beads])
unreached = [k for k in range(len(scene.dice)) if not by_base[dice_of == k].any()]
reached = [k for k in range(len(scene.dice)) if by_base[dice_of == k].any()][:args.keep_reachable]
keep = sorted(unreached + reached)
print(f"{len(scene.beads)} beads on {len(scene.dice)} dice laid out; niti6 reaches {int(by_base.sum())}; keeping "
      f"dice {keep}")
dice = [scene.dice[k] for k in keep]
while True:  # the demo's planner for the layout design: drop a die it would lose
    try:
        plan_visits(Scene("beads", "phantom", scene.bead_diameter, tuple(dice)), ExactKinematics(robot), robot.home())
        break
    except PlanError as exc:
        lost = Scene("beads", "phantom", scene.bead_diameter, tuple(dice)).beads[exc.bead].die
        print(f"  the demo's planner loses die {lost}: dropped ({exc})")
        dice.pop(lost)
phantom = Scene("beads", "phantom", scene.bead_diameter, tuple(dice))
out = HERE / "phantom.yaml"
out.write_text("# The phantom of examples/design/study.yaml, laid out by examples/design/make_phantom.py "
               f"--seed {args.seed} --dice {args.dice} --keep-reachable {args.keep_reachable}.\n"
               "# Format: docs/scene-format.md.\n" + phantom.to_yaml())
print(f"wrote {out}: {len(phantom.beads)} beads; niti6 reaches {int(reached_by(base, phantom).sum())}, the layout "
      f"design {int(reached_by(robot, phantom).sum())}")
for b in phantom.beads:
    print(f"  die {b.die} face {b.face:2d}: centre {np.round(b.center * 1e3, 2)} mm, normal {np.round(b.normal, 3)}")
