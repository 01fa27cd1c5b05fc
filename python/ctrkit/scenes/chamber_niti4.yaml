# niti4's bead scene (beads_niti4.yaml) inside a chamber with 3 posts between the dice
# (tools/make_phantom.py chamber): the chamber is the box of every backbone the loop's IK
# commands on the planned visits, 8 mm to spare; the posts stand 3 mm off those backbones.
name: chamber_niti4
robot: niti4
bead_diameter: 0.002
clearance: 0.0003
anatomy:
- mesh: chamber_niti4.stl
  units: mm
  side: inside
- mesh: chamber_niti4_posts.stl
  units: mm
  side: outside
dice:
- center:
  - -0.014890963884793981
  - 0.0037377708789869935
  - 0.19634150234491893
  inradius: 0.005
  rotation:
  - - -0.8859985492360847
    - -0.4634972968061962
    - -0.013297616512075089
  - - 0.37437937689339795
    - -0.7319768774826296
    - 0.5692538387992572
  - - -0.27358116329247606
    - 0.4993797219392558
    - 0.8220542806940471
  post_top: 0.23134150234491893
  beads:
  - 0
- center:
  - 0.010907227162030443
  - 0.005458758378188183
  - 0.22981601739252025
  inradius: 0.005
  rotation:
  - - -0.4632529404749888
    - -0.6219925195371474
    - 0.6312860039483754
  - - 0.8857491660072188
    - -0.3015895916514313
    - 0.3528344273523205
  - - -0.029071086302262183
    - 0.7226126374810744
    - 0.6906416205919332
  post_top: 0.26481601739252025
  beads:
  - 0
- center:
  - -0.009419342875841608
  - -0.0016076860246288546
  - 0.24292373496776828
  inradius: 0.005
  rotation:
  - - -0.7148929436467888
    - -0.6603185588443972
    - 0.23001626022889607
  - - 0.6859474902796976
    - -0.5984560190740078
    - 0.4139159743390854
  - - -0.1356617842393831
    - 0.45368468574523063
    - 0.8807758433433778
  post_top: 0.2779237349677683
  beads:
  - 0
