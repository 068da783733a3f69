# yaml-language-server: $schema=rodplan.schema.json
#
# Case 2 of the seed paper, Table I, value for value: a straight line of agents becomes a
# helix, around a sphere.
#
# Readings where the paper is ambiguous:
# - The helix has a radius (0.01 m), a pitch (0.02 pi m) and a slope (pi/4), which agree with
#   each other (tan(pi/4) = 0.02 pi / (2 pi 0.01)); both are given and checked for agreement.
# - The paper gives no position, axis or length for the helix.  We choose a vertical axis
#   [0, 0, 1] through center [0.12, 0.10, 0.04], phase 0 (so it starts at [0.13, 0.10, 0.04]),
#   and the helix length defaults to the rod length 0.24 m (strain 1, 2.7 turns, rising
#   0.17 m).  The straight path from the initial line (on the z axis) to the helix axis
#   passes through the sphere's centre, so the formation must go around the sphere, while
#   both formations clear it: the line by 0.038 m, the helix by 0.028 m.
# - At the paper's degree (6, 6) the least-squares projection of the helix onto the degree-6
#   edge misses it by about 0.016 m (1.6 radii): the achieved formation error is reported.
#   paper_case2_helix_deg12.yaml is the variant at degree (12, 6) that really ends on it.
# - As in Case 1: arc-length parameterization, mu_max read as rad/m, default attitudes,
#   initial guess `interpolate` instead of the paper's static one.
name: paper_case2_helix
description: "Seed paper, Case 2: line to helix around a sphere (Table I)"
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    helix:
      center: [0.12, 0.10, 0.04]
      axis: [0, 0, 1]
      radius: 0.01
      pitch: 0.02*pi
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
