# dupont2010 meeting a wall during the bead task (docs/plant-format.md, "Tip load";
# docs/loads.md, "Contact in the simulated loop"):
#   ctrkit demo --plant examples/plants/contact_wall.yaml
# The actuators are the built-in plant's (keys left out keep their defaults). A
# stiff membrane at z = 217.5 mm, normal toward the base, lies just in front of
# the beads of die 2 (beads 4-6, z = 218-219.5 mm): the load-free real-time IK
# drives the tip through it, the exact model under the contact force stops short
# and deflects. The master feels the modelled contact force on top of the
# paper's position-error law.
load:
  contact:
    point: [0.0, 0.0, 0.2175]   # m, base frame
    normal: [0.0, 0.0, -1.0]    # out of the membrane, toward free space (the base)
    stiffness: 500.0            # N/m
  # dupont2010's file gives relative stiffness; tube 1 of NiTi (E = 60 GPa,
  # OD/ID 2.77/2.55 mm) has E I = 0.049 N m^2.
  stiffness_unit: 0.049         # N m^2 per unit of relative_EI
  feedback: both                # position_error | tip_load | both
  feedback_scale: 1.0
