# yaml-language-server: $schema=rodplan.schema.json
#
# A 1 m line of agents flies over the ground, through a field of obstacles of every shape
# (sphere, ellipsoid, box, polytope, ground halfspace), to a half circle, with its agents
# facing along the arc (`attitude: tangent`) at the end.
#
# The arc is 0.4 pi = 1.257 m long for a 1 m rod: strain 1.26.  Its curvature (2.5 per m of
# arc) makes the tangent attitude bend at 2.5 x 1.26 = 3.14 rad/m, so bounds.bending is 4.
name: obstacle_course
description: "Line to half circle through a sphere, an ellipsoid, a box, a polytope, above the ground"
formation:
  agents: 25
formations:
  initial:
    line: {start: [0, 0, 0.5], end: [1, 0, 0.5]}
    attitude: {euler: [0, 0, 0deg]}
  final:
    arc:
      center: [0.5, 2.0, 0.5]
      radius: 0.4
      normal: [0, 0, 1]
      start_angle: 180deg
      end_angle: 0deg
    attitude: tangent
    up: [0, 0, 1]
    at_rest: true
margin: 0.02
# One obstacle of every shape.  The ball sits in the middle of the way, so the formation
# must bend around it (sphere: distance polynomial over the whole surface); the others
# flank the corridor (box and polytope: one separating plane per patch of the surface,
# which needs the sheet a patch sweeps to stay on one side; the ellipsoid hangs above).
obstacles:
  - name: ball
    sphere: {center: [0.5, 1.0, 0.5], radius: 0.1}
  - name: pillar
    box: {center: [1.6, 1.0, 0.5], size: [0.2, 0.2, 1.0], euler: [0, 0, 30deg]}
  - name: rock
    polytope:
      vertices: [[-0.7, 0.9, 0.0], [-0.5, 0.9, 0.0], [-0.6, 1.1, 0.0], [-0.6, 1.0, 0.25]]
  - name: cloud
    ellipsoid: {center: [0.5, 1.0, 1.3], semi_axes: [0.3, 0.1, 0.1], euler: [0, 0, -20deg]}
  - name: ground
    halfspace: {normal: [0, 0, 1], point: [0, 0, 0]}
    margin: 0.1
bounds:
  strain: [0.7, 2.25]
  bending: 4
  speed: 0.5
  angular_rate: 2.5
  acceleration: 2
  # the certified bending rows allow bending / sqrt(1 + sin(pitch)): with the default 80deg
  # that is 2.84 rad/m, below the arc's 3.14; level flight needs little pitch
  pitch: 20deg
time:
  horizon: free
  bounds: [0.5, 60]
cost:
  leader_tracking: {weight: 1}
  time: 0.1
discretization:
  degree: [7, 6]
  elevate: 1
  split: [2, 1]
