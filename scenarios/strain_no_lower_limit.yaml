# yaml-language-server: $schema=rodplan.schema.json
#
# A 1 m line of drones (x from 0 to 1, z = 1) flies 1.5 m forward and closes up to half its
# length (a 0.5 m line, strain 0.5), at rest.  bounds.strain is [0, 2.25]: no lower limit,
# so the neighbours may come as close as they like (only the upper one, 2.25, binds).  Hard
# because the lower strain bound is the one the certified rows handle with direction fields
# per patch; with nu_min = 0 it must simply vanish, not degenerate (and a target strain of
# 0.5 would be refused under the usual nu_min = 0.7).
name: strain_no_lower_limit
description: "Line flies forward and contracts to half length; no lower strain limit"
formations:
  initial:
    line: {start: [0, 0, 1], end: [1, 0, 1]}
  final:
    line: {start: [0.25, 1.5, 1], end: [0.75, 1.5, 1]}
    at_rest: true
bounds:
  strain: [0, 2.25]
  bending: 1.55
  speed: 0.5
  angular_rate: 2.5
time:
  horizon: free
  bounds: [0.5, 60]
cost:
  leader_tracking: 1
  time: 0.1
