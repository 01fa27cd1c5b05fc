# A three-tube NiTi robot written from docs/robot-format.md alone (examples/my_robot/README.md).
name: lab3
description: >-
  Our lab's three-tube NiTi robot: outer tube clamped in the front plate
  (rotates, does not translate), middle and inner tubes each on their own
  carriage behind the plate.
poisson_ratio: 0.33
tubes:
  - name: outer
    outer_diameter: 2.40e-3
    inner_diameter: 2.10e-3
    E: 70.0e9
    sections:
      - {length: 0.050}               # straight, from the plate
      - {length: 0.050, radius: 0.180}
  - name: middle
    outer_diameter: 1.80e-3
    inner_diameter: 1.50e-3
    E: 70.0e9
    sections:
      - {length: 0.240}
      - {length: 0.060, radius: 0.100}
  - name: inner
    outer_diameter: 1.20e-3
    inner_diameter: 0.90e-3
    E: 70.0e9
    sections:
      - {length: 0.340}
      - {length: 0.060, radius: 0.060}
front_plate: true
joints:
  rotations:
    - {name: theta1}
    - {name: theta2}
    - {name: theta3}
  translations:
    - {name: l2, tubes: [2], limits: [-0.200, -0.120]}
    - {name: l3, tubes: [3], limits: [-0.300, -0.170]}
  coupled:
    carriage_spacing: 0.020
    distal_extension: 0.0
