# dupont2010's bead scene (beads_dupont2010.yaml) inside a chamber with 3 posts between the dice
# (tools/make_phantom.py chamber): the chamber is the box of every backbone the loop's IK
# commands on the planned visits, 8 mm to spare; the posts stand 3 mm off those backbones.
name: chamber_dupont2010
robot: dupont2010
bead_diameter: 0.002
clearance: 0.0003
anatomy:
- mesh: chamber_dupont2010.stl
  units: mm
  side: inside
- mesh: chamber_dupont2010_posts.stl
  units: mm
  side: outside
dice:
- center:
  - -0.03959536997750547
  - 0.006405045593764518
  - 0.2090981886257484
  inradius: 0.005
  rotation:
  - - 0.4513328886252962
    - -0.40136187242493426
    - -0.7969989153121206
  - - -0.2143481677461802
    - 0.8182297734520254
    - -0.5334368761348455
  - - 0.8662294653433358
    - 0.41159286339804024
    - 0.2832628252538636
  post_top: 0.2440981886257484
  beads:
  - 0
  - 1
  - 2
- center:
  - 0.028095516075160983
  - 0.013048917076583783
  - 0.2234466364645703
  inradius: 0.005
  rotation:
  - - 0.877070450610932
    - -0.05543066021244396
    - -0.47715287547446394
  - - -0.19579302728849676
    - 0.8658107795214597
    - -0.4604745210428569
  - - 0.43864850977786607
    - 0.497291801634468
    - 0.7485241137710944
  post_top: 0.25844663646457033
  beads:
  - 0
  - 1
  - 2
- center:
  - 0.007831426133285364
  - 0.0463415228725734
  - 0.2145123075247611
  inradius: 0.005
  rotation:
  - - -0.6457079431266899
    - 0.7608345021810098
    - 0.06474652480306307
  - - 0.09516225611530237
    - -0.003949818863304765
    - 0.9954539386340245
  - - 0.7576314388897444
    - 0.6489339405686233
    - -0.06985229834396003
  post_top: 0.2495123075247611
  beads:
  - 0
  - 1
  - 2
