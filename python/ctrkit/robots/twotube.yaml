# Two NiTi tubes curved along their whole length (constant curvature), for
# closed-form checks: aligned they form two circular arcs; at a relative angle of
# pi their curvatures partly cancel. Overlap parameter
# lambda = 0.1 m * sqrt(1.3 / (0.15 m * 0.10 m)) = 0.93 < pi/2: it cannot snap.
name: twotube
description: Two constant-curvature NiTi tubes, for closed-form checks
poisson_ratio: 0.3
tubes:
  - name: outer
    outer_diameter: 2.0e-3
    inner_diameter: 1.6e-3
    E: 60.0e9
    sections:
      - {length: 0.100, radius: 0.150}
  - name: inner
    outer_diameter: 1.4e-3
    inner_diameter: 1.0e-3
    E: 60.0e9
    sections:
      - {length: 0.150, radius: 0.100}
joints:
  translations:
    - {name: l1, tubes: [1], limits: [0.0, 0.050]}
    - {name: l2, tubes: [2], relative_to_tube1: true, limits: [-0.040, 0.0]}
