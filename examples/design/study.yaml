# A tube design study (docs/design-format.md): three NiTi tubes on niti6's
# carriages and front plate, designed to touch the beads of a phantom
# (phantom.yaml, laid out by make_phantom.py) that the built-in niti6 mostly
# cannot reach.
#
#   ctrkit design examples/design/study.yaml -o design-out --budget 800
#   ctrkit demo design-out/best.yaml --scene design-out/best_scene.yaml --ik exact
name: phantom
robot: niti6
catalogue:                       # superelastic NiTi tubes of stock sizes (E = 60 GPa); price per metre
  - {name: od160, outer_diameter: 1.60e-3, inner_diameter: 1.40e-3, E: 60.0e9, cost_per_metre: 60.0}
  - {name: od140, outer_diameter: 1.40e-3, inner_diameter: 1.20e-3, E: 60.0e9, cost_per_metre: 50.0}
  - {name: od125, outer_diameter: 1.25e-3, inner_diameter: 1.10e-3, E: 60.0e9, cost_per_metre: 45.0}
  - {name: od110, outer_diameter: 1.10e-3, inner_diameter: 0.97e-3, E: 60.0e9, cost_per_metre: 40.0}
  - {name: od092, outer_diameter: 0.92e-3, inner_diameter: 0.80e-3, E: 60.0e9, cost_per_metre: 35.0}
  - {name: od076, outer_diameter: 0.76e-3, inner_diameter: 0.60e-3, E: 60.0e9, cost_per_metre: 30.0}
tubes:                           # outermost first
  - {curvature: [0.0, 25.0], curved_length: [0.02, 0.08], straight_length: [0.15, 0.25], sizes: [od160, od140]}
  - {curvature: [0.0, 35.0], curved_length: [0.02, 0.08], straight_length: [0.25, 0.35], sizes: [od125, od110]}
  - {curvature: [0.0, 50.0], curved_length: [0.02, 0.08], straight_length: [0.35, 0.45], sizes: [od092, od076]}
constraints:
  stability_margin: 0.1          # snap-free with margin over the joint space
  max_strain: 0.06
  max_length: 0.55
task:
  scene: phantom.yaml            # every bead's touch pose is a target
search:
  population: 32                 # designs a generation
