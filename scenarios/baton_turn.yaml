# yaml-language-server: $schema=rodplan.schema.json
#
# A 1 m line of ten drones (x from 0 to 1, z = 1) turns around on the spot: the final line
# is the initial one reversed (the first drone ends where the last one started), with every
# drone yawed by 180 degrees to face the other way, at rest.  As a rigid half turn about
# the vertical axis through the middle, the end drones fly half circles of radius 0.5 m
# (0.5 pi = 1.57 m) at speed <= 1.5 m/s and yaw pi at <= 4 rad/s: about 1.05 s, less if
# the line shortens while it turns (strain >= 0.7).  Hard because the default initial guess
# (the blend of the two lines) collapses the whole line onto its middle point at half time
# (strain 0, far below nu_min) and yaws the frames with no motion to match.
name: baton_turn
description: "Ten-drone line reverses itself (half turn about its middle) in about 1 s"
formation:
  agents: 10
formations:
  initial:
    line: {start: [0, 0, 1], end: [1, 0, 1]}
  final:
    line: {start: [1, 0, 1], end: [0, 0, 1]}
    attitude: {euler: [0, 0, 180deg]}
    at_rest: true
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 1.5
  angular_rate: 4
  pitch: 20deg
time:
  horizon: free
  bounds: [0.2, 30]
cost:
  leader_tracking: 1
  time: 0.1
