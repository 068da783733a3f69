# yaml-language-server: $schema=rodplan.schema.json
#
# INFEASIBLE ON PURPOSE, yet it passes `rodplan check`.
#
# A 0.5 m line moves 2 m sideways in a fixed 6 s at speed <= 0.35 m/s.  The check's test
# (distance / speed = 2 / 0.35 = 5.71 s <= 6 s) passes.  But a sphere of radius 0.5 m sits
# on the straight path of the rod's middle point (s = 0.25 m), which must go around it: the
# shortest way round is 2 sqrt(1 - 0.5^2) + 0.5 (pi - 2 acos(0.5)) = 2.26 m, which takes at
# least 6.45 s > 6 s.  A solver must report the problem infeasible.
name: infeasible_detour
description: "Passes check, but the detour around the sphere cannot be flown in the fixed horizon"
formations:
  initial:
    line: {start: [0, 0, 1], end: [0.5, 0, 1]}
  final:
    line: {start: [0, 2, 1], end: [0.5, 2, 1]}
obstacles:
  - sphere: {center: [0.25, 1.0, 1.0], radius: 0.5}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
time:
  horizon: 6
