# A six-joint three-tube robot as many labs build it: superelastic NiTi tubes
# (E = 60 GPa) of commercial sizes, each rotated and translated by its own
# carriage, all pushed through a fixed front plate (the clamp) at s = 0.
#
# Conventions (docs/robot-format.md): tube 1 is the outermost; s = 0 is the
# plate; a translation l_i is tube i's proximal-end position measured from the
# plate (negative: the carriage is behind it); behind the plate the tubes are held
# straight and only twist; the tip is the distal end of the tube reaching furthest.
#
# Each tube: a straight transmission and a curved tip section (radii 140, 90,
# 50 mm; bending strain OD / (2 r) at most 0.92 %). Snap-free by design: the
# coupled limit distal_extension keeps every inner tube at least 35 mm beyond the
# tube around it, so curved sections overlap by at most 10 mm (tubes 1-2) and
# 5 mm (tubes 2-3), and tubes 1 and 3 never overlap curved. With the
# transmission lengths here (0.2-0.4 m) the two-tube bifurcation parameter
# lambda^2 = L_c^2 (1 + nu) kappa_i kappa_j stays below L_c / L_s by a factor of
# 2 or more (lambda tan lambda < L_c / L_s is the no-snap condition with a
# transmission L_s); the tests check the stability measure over the joint space.
name: niti6
description: Three NiTi tubes on their own carriages behind a front plate (6 joints)
poisson_ratio: 0.3
front_plate: true
tubes:
  - name: tube1
    outer_diameter: 1.40e-3
    inner_diameter: 1.20e-3
    E: 60.0e9
    sections:
      - {length: 0.200}
      - {length: 0.050, radius: 0.140}
  - name: tube2
    outer_diameter: 1.10e-3
    inner_diameter: 0.97e-3
    E: 60.0e9
    sections:
      - {length: 0.300}
      - {length: 0.045, radius: 0.090}
  - name: tube3
    outer_diameter: 0.92e-3
    inner_diameter: 0.80e-3
    E: 60.0e9
    sections:
      - {length: 0.400}
      - {length: 0.040, radius: 0.050}
joints:
  translations:
    - {name: l1, tubes: [1], limits: [-0.200, -0.120]}
    - {name: l2, tubes: [2], limits: [-0.260, -0.140]}
    - {name: l3, tubes: [3], limits: [-0.320, -0.180]}
  coupled:
    carriage_spacing: 0.020    # l1 - l2 >= 20 mm, l2 - l3 >= 20 mm (carriages in order, never touching)
    distal_extension: 0.035    # each inner tube's distal end >= 35 mm beyond the one around it
