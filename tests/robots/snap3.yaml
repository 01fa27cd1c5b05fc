# A three-tube NiTi lab design of issue 12 (E = 60 GPa, OD/ID 1.40/1.20,
# 1.10/0.97, 0.92/0.80 mm, radii 140, 60 and 40 mm), every tube on its own
# carriage (translations relative to tube 1's). The two inner tubes' curved
# sections overlap over up to 60 mm: lambda = 0.06 * sqrt(1.3 / (0.06 * 0.04))
# = 1.40, plus their long straight transmissions, so some translations snap.
# For the stability tests and benchmarks only: never a built-in.
name: snap3
description: Three NiTi tubes on separate carriages, radii 140/60/40 mm (snaps)
poisson_ratio: 0.3
tubes:
  - name: tube1
    outer_diameter: 1.40e-3
    inner_diameter: 1.20e-3
    E: 60.0e9
    sections:
      - {length: 0.120}
      - {length: 0.060, radius: 0.140}
  - name: tube2
    outer_diameter: 1.10e-3
    inner_diameter: 0.97e-3
    E: 60.0e9
    sections:
      - {length: 0.170}
      - {length: 0.080, radius: 0.060}
  - name: tube3
    outer_diameter: 0.92e-3
    inner_diameter: 0.80e-3
    E: 60.0e9
    sections:
      - {length: 0.230}
      - {length: 0.060, radius: 0.040}
joints:
  translations:
    - {name: l1, tubes: [1], limits: [0.0, 0.050]}
    - {name: l2, tubes: [2], relative_to_tube1: true, limits: [-0.070, -0.020]}
    - {name: l3, tubes: [3], relative_to_tube1: true, limits: [-0.110, -0.050]}
