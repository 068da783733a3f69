# yaml-language-server: $schema=rodplan.schema.json
#
# Case 2 of the seed paper with the helix scaled 10x (design notes, section 6): radius 0.1 m
# and pitch 0.2 pi m (slope still pi/4), everything else as in Table I: the 0.24 m line, the
# sphere, the bounds.  At the rod's length the helix makes 0.27 turns (1.70 rad), a curve a
# degree-6 edge can hold: its projection's strain stays within bounds, unlike the
# paper-scale helix's 2.7 turns (see paper_case2_helix.yaml and `rodplan check` on it).
# Placement (the paper gives none): vertical axis through [0.22, 0.10, 0.04], phase 0, so
# the helix starts at [0.32, 0.10, 0.04], rises 0.17 m and keeps clear of the sphere.
name: paper_case2_helix_10x
description: "Seed paper Case 2 with the helix scaled 10x (feasible at degree 6)"
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    helix:
      center: [0.22, 0.10, 0.04]
      axis: [0, 0, 1]
      radius: 0.1
      pitch: 0.2*pi
      slope: pi/4
      phase: 0
obstacles:
  - sphere: {center: [0.06, 0.05, 0.08], radius: 0.04}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
cost:
  leader_tracking: 1
discretization:
  degree: [6, 6]
