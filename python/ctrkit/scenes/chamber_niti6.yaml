# niti6's bead scene (beads_niti6.yaml) inside a chamber with 3 posts between the dice
# (tools/make_phantom.py chamber): the chamber is the box of every backbone the loop's IK
# commands on the planned visits, 8 mm to spare; the posts stand 3 mm off those backbones.
name: chamber_niti6
robot: niti6
bead_diameter: 0.002
clearance: 0.0003
anatomy:
- mesh: chamber_niti6.stl
  units: mm
  side: inside
- mesh: chamber_niti6_posts.stl
  units: mm
  side: outside
dice:
- center:
  - 0.05429043416115183
  - -0.004621821796819333
  - 0.1834894355516932
  inradius: 0.005
  rotation:
  - - -0.46049755397958125
    - 0.8742996301028495
    - 0.15343454493966913
  - - -0.4787092063837207
    - -0.39016727235710036
    - 0.7865157311235986
  - - 0.747515550675898
    - 0.28873804110896284
    - 0.5982063566314453
  post_top: 0.2184894355516932
  beads:
  - 0
  - 1
- center:
  - 0.006839230262332144
  - 0.05026125277129897
  - 0.17800820198649614
  inradius: 0.005
  rotation:
  - - -0.09539184976366055
    - -0.3800220973164263
    - 0.920045433959591
  - - 0.9466711560072205
    - 0.25111732560682043
    - 0.2018757319838892
  - - -0.30775658787850546
    - 0.890237774042027
    - 0.33580141197749147
  post_top: 0.21300820198649614
  beads:
  - 0
  - 1
- center:
  - -0.03325116969663724
  - 0.0018090359922118293
  - 0.23754040874678553
  inradius: 0.005
  rotation:
  - - -0.8372739992209739
    - -0.3165502657464951
    - 0.4458342511341402
  - - 0.5436736508216151
    - -0.39512739549915143
    - 0.7404682996106947
  - - -0.058234110543673334
    - 0.8623631894868197
    - 0.5029299332782915
  post_top: 0.27254040874678553
  beads:
  - 0
  - 1
