# A two-tube NiTi robot that snaps (issue 12): 0.2 m tubes, each with a curved
# tip section of radius 50 mm, each tube on its own carriage. Fully overlapped
# curved sections (l2 = 0) give lambda = 0.1 m * sqrt(1.3) / 0.05 m = 2.28 > pi/2:
# turning the inner tube through a half turn relative to the outer one snaps.
# Retracting the inner tube (l2 -> -0.1 m) shrinks the curved overlap to nothing
# (its curve then lies in the outer tube's straight part), so some translations
# are snap-free. For the stability tests and benchmarks only: never a built-in.
name: snap2
description: Two NiTi tubes, 0.2 m, curved tips of radius 50 mm (snaps)
poisson_ratio: 0.3
tubes:
  - name: outer
    outer_diameter: 1.40e-3
    inner_diameter: 1.20e-3
    E: 60.0e9
    sections:
      - {length: 0.100}
      - {length: 0.100, radius: 0.050}
  - name: inner
    outer_diameter: 1.10e-3
    inner_diameter: 0.97e-3
    E: 60.0e9
    sections:
      - {length: 0.100}
      - {length: 0.100, radius: 0.050}
joints:
  translations:
    - {name: l1, tubes: [1], limits: [0.0, 0.050]}
    - {name: l2, tubes: [2], relative_to_tube1: true, limits: [-0.100, 0.0]}
