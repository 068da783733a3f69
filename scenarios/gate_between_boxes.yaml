# yaml-language-server: $schema=rodplan.schema.json
#
# 12 drones in a 1.1 m line (0.1 m apart, x from 0 to 1.1, y = 0, z = 1) fly through a gate
# to the same line 3 m ahead (y = 3).  The gate is the 0.6 m gap (x from 0.25 to 0.85)
# between two 3 m tall walls (boxes, 0.4 m thick, at y = 1.5), above the ground.  The line
# is longer than the gap (even at nu_min = 0.7 it is 0.77 m, more than 0.6 - 2 x 0.05 of
# margin), so it must turn (yaw, or tilt upright), fold, or climb over the 3 m walls, then
# unfold on the other side.  Hard because the straight blend hits both walls, and because a
# box is kept out by one separating plane per patch of the surface: an unsplit surface
# whose sweep passes between the two walls has no such plane.
name: gate_between_boxes
description: "12-drone line through a gap narrower than itself between two walls"
formation:
  agents: 12
formations:
  initial:
    line: {start: [0, 0, 1], end: [1.1, 0, 1]}
  final:
    line: {start: [0, 3, 1], end: [1.1, 3, 1]}
    attitude: {euler: [0, 0, 0]}
    at_rest: true
margin: 0.05
obstacles:
  - name: left_wall
    box: {center: [-0.45, 1.5, 1.5], size: [1.4, 0.4, 3]}
  - name: right_wall
    box: {center: [1.55, 1.5, 1.5], size: [1.4, 0.4, 3]}
  - name: ground
    halfspace: {normal: [0, 0, 1], point: [0, 0, 0]}
    margin: 0.2
bounds:
  strain: [0.7, 2.25]
  bending: 3
  speed: 0.5
  angular_rate: 2.5
  pitch: 20deg
time:
  horizon: free
  bounds: [1, 120]
cost:
  leader_tracking: 1
  time: 0.1
