# The bead task inside a bent lumen for niti6 (tools/make_phantom.py lumen-beads): the
# lumen follows the backbone that touches the bead, 10 mm ahead of the home tip, and holds
# every backbone on the way from the home; it opens into a sac where the die hangs.
name: lumen_niti6
robot: niti6
bead_diameter: 0.002
clearance: 0.0003
anatomy:
- mesh: lumen_niti6.stl
  units: mm
  side: inside
dice:
- center:
  - 0.07612318196000073
  - 0.0
  - 0.1701675231128233
  inradius: 0.005
  rotation:
  - - 0.18389949962933705
    - 0.5908969488482178
    - 0.7855073327970568
  - - -0.4383219681191414
    - 0.7645802843539782
    - -0.4725366028588178
  - - -0.8798038567204862
    - -0.25740587526134007
    - 0.3996090452938993
  post_top: 0.1796675231128233
  beads:
  - 0
