# The three-tube robot of Dupont, Lock and Itkowitz, "Real-time Position Control
# of Concentric Tube Robots" (ICRA 2010), Table 1. Stiffnesses are the paper's
# calibrated values relative to tube 1. Tubes 1 and 2 translate together (l1);
# l3 is tube 3's proximal-end offset from tube 1's.
name: dupont2010
description: Three-tube robot of Dupont, Lock and Itkowitz (ICRA 2010), Table 1
poisson_ratio: 0.3
ik_gamma: 0.05729577951308232   # m/rad = 180 mm / pi rad (paper eq. 10)
tubes:
  - name: tube1
    outer_diameter: 2.77e-3
    inner_diameter: 2.55e-3
    sections:
      - {length: 0.150, radius: 0.242, relative_EI: 1.0}
  - name: tube2
    outer_diameter: 2.41e-3
    inner_diameter: 1.97e-3
    sections:
      - {length: 0.018, relative_EI: 1.53}
      - {length: 0.150, radius: 0.260, relative_EI: 1.53}
  - name: tube3
    outer_diameter: 1.85e-3
    inner_diameter: 1.65e-3
    sections:
      - {length: 0.186, relative_EI: 0.21}
      - {length: 0.057, radius: 0.035, relative_EI: 0.07}
joints:
  translations:
    - {name: l1, tubes: [1, 2], limits: [0.0, 0.050]}
    - {name: l3, tubes: [3], relative_to_tube1: true, limits: [-0.075, -0.018]}
