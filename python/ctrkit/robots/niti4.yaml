# A four-tube robot of commercially sized superelastic NiTi tubes (E = 60 GPa),
# each a straight section and a curved tip section, every tube rotated and
# translated on its own carriage (translations relative to tube 1's carriage).
# Precurvatures keep the strain to straighten below 0.6 %. The curved overlaps
# and transmission lengths are chosen so that the robot cannot snap anywhere in
# its joint limits (checked in the tests: the tip-to-base angle map never folds).
name: niti4
description: Four NiTi tubes (E = 60 GPa), each with a straight and a curved section
poisson_ratio: 0.3
tubes:
  - name: tube1
    outer_diameter: 2.8e-3
    inner_diameter: 2.4e-3
    E: 60.0e9
    sections:
      - {length: 0.100}
      - {length: 0.050, radius: 0.250}
  - name: tube2
    outer_diameter: 2.2e-3
    inner_diameter: 1.9e-3
    E: 60.0e9
    sections:
      - {length: 0.150}
      - {length: 0.040, radius: 0.200}
  - name: tube3
    outer_diameter: 1.6e-3
    inner_diameter: 1.3e-3
    E: 60.0e9
    sections:
      - {length: 0.200}
      - {length: 0.040, radius: 0.150}
  - name: tube4
    outer_diameter: 1.0e-3
    inner_diameter: 0.75e-3
    E: 60.0e9
    sections:
      - {length: 0.240}
      - {length: 0.035, radius: 0.100}
joints:
  translations:
    - {name: l1, tubes: [1], limits: [0.0, 0.050]}
    - {name: l2, tubes: [2], relative_to_tube1: true, limits: [-0.040, -0.010]}
    - {name: l3, tubes: [3], relative_to_tube1: true, limits: [-0.075, -0.045]}
    - {name: l4, tubes: [4], relative_to_tube1: true, limits: [-0.100, -0.060]}
