# yaml-language-server: $schema=rodplan.schema.json
#
# Case 2 of the seed paper (see paper_case2_helix.yaml for every reading), at degree
# (12, 6) instead of the paper's (6, 6): a degree-12 edge holds the helix to about 0.0004 m,
# where degree 6 misses it by 0.016 m.  Everything else is Case 2 value for value.
# Splitting: unsplit, the fitted edge's derivative control points imply strains up to 116
# against nu_max = 2.25 although its own strain is within [0.985, 1.08] (design notes,
# section 6).  Splitting the bounded surfaces in three along s tightens that hull enough
# (`rodplan check` computes the smallest such split), hence split: [3, 1].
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
# - As in Case 1: arc-length parameterization, mu_max read as rad/m, default attitudes,
#   initial guess `interpolate` instead of the paper's static one.
name: paper_case2_helix_deg12
description: "Seed paper, Case 2 at degree (12, 6): the edge can hold the helix"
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
  degree: [12, 6]
  split: [3, 1]
