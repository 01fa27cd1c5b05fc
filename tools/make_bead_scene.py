"""Lays out the built-in bead scene for dupont2010 (python/ctrkit/scenes/).

    python tools/make_bead_scene.py [--seed N]

Three dodecahedral dice with three beads each, every bead touchable along its
face normal and approachable from 10 mm back, checked on the exact model.
"""

import argparse
from pathlib import Path

import numpy as np

import ctrkit
from ctrkit.apps.bead_scene import make_scene
from ctrkit.fitting import cached_model
from ctrkit.ik import IKSolver

ap = argparse.ArgumentParser()
ap.add_argument("--seed", type=int, default=7)
args = ap.parse_args()
robot = ctrkit.load_robot("dupont2010")
solver = IKSolver(cached_model(robot))
scene = make_scene(robot, solver, np.random.default_rng(args.seed))
out = Path(__file__).resolve().parents[1] / "python" / "ctrkit" / "scenes" / "beads_dupont2010.yaml"
out.write_text("# The bead task of Dupont et al. (ICRA 2010), Fig. 7, laid out for dupont2010 by\n"
               f"# tools/make_bead_scene.py --seed {args.seed}. Format: docs/scene-format.md.\n" + scene.to_yaml())
print(f"wrote {out}: {len(scene.beads)} beads")
for b in scene.beads:
    print(f"  die {b.die} face {b.face:2d}: centre {np.round(b.center * 1e3, 2)} mm, normal {np.round(b.normal, 3)}")
