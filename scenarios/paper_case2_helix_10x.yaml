# yaml-language-server: $schema=rodplan.schema.json
#
# Case 2 of the seed paper scaled 10x in space (design notes, section 6: this was feasible
# where the paper-scale helix was not): a 2.4 m rod, a helix of radius 0.1 m and pitch
# 0.2 pi m, the sphere at 10x its position and radius.  The bounds are the paper's.  The
# helix is placed as in paper_case2_helix.yaml, scaled: center [1.2, 1.0, 0.4].
name: paper_case2_helix_10x
description: "Seed paper Case 2 scaled 10x in space"
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 2.4]}
  final:
    helix:
      center: [1.2, 1.0, 0.4]
      axis: [0, 0, 1]
      radius: 0.1
      pitch: 0.2*pi
obstacles:
  - sphere: {center: [0.6, 0.5, 0.8], radius: 0.4}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
