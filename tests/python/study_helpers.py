"""A small design study for the tests: niti6's sizes and carriages, its shipped bead scene."""

from pathlib import Path

from ctrkit.io.scene_file import builtin_scene_path

STUDY = """\
name: small
robot: niti6
catalogue:
  - {name: a, outer_diameter: 1.40e-3, inner_diameter: 1.20e-3, E: 60.0e9, cost_per_metre: 3.0}
  - {name: b, outer_diameter: 1.10e-3, inner_diameter: 0.97e-3, E: 60.0e9, cost_per_metre: 2.0}
  - {name: c, outer_diameter: 0.92e-3, inner_diameter: 0.80e-3, E: 60.0e9}
tubes:
  - {curvature: [0.0, 20.0], curved_length: [0.03, 0.07], straight_length: 0.2, sizes: [a]}
  - {curvature: [0.0, 30.0], curved_length: [0.03, 0.07], straight_length: 0.3, sizes: [b, c]}
  - {curvature: [0.0, 40.0], curved_length: [0.03, 0.07], straight_length: 0.4, sizes: [c]}
task:
  scene: SCENE
evaluation: {translation_samples: 8, angle_grid: 6, ik_evaluations: 30, seeds_per_target: 4}
search:
  population: 8
"""


#: niti6 with only tube 1's curvature free: every design is niti6-like (snap-free, reaching its beads).
NARROW = (STUDY.replace("curvature: [0.0, 20.0], curved_length: [0.03, 0.07]", "curvature: [6.5, 7.5], curved_length: 0.05")
          .replace("curvature: [0.0, 30.0], curved_length: [0.03, 0.07]", "curvature: 11.111, curved_length: 0.045")
          .replace("curvature: [0.0, 40.0], curved_length: [0.03, 0.07]", "curvature: 20.0, curved_length: 0.04")
          .replace("[b, c]", "[b]"))
assert NARROW.count("[6.5, 7.5]") == 1 and "[0.03, 0.07]" not in NARROW


def write_study(folder: Path, text: str = STUDY, name: str = "study.yaml") -> Path:
    """Writes a study file (SCENE: niti6's shipped bead scene) and returns its path."""
    path = Path(folder) / name
    path.write_text(text.replace("SCENE", str(builtin_scene_path("beads_niti6"))))
    return path
