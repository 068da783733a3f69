# yaml-language-server: $schema=rodplan.schema.json
#
# A 1 m line of drones (x from 0 to 1, z = 1) moves 1 m forward and curls into a 300-degree
# arc of radius 0.22 m, nearly a closed ring (the 60-degree opening faces back, towards
# where it came from), at rest.  Hard because of the curvature: the rod turns 5.24 rad over
# its 1 m (bending 5.24 rad/m whatever the radius), and the edge must hold almost a full
# circle: its least-squares projection deviates from the arc and its strain/bending hull
# is loose.  Degree 8 along s, not 6: at degree 6 (and 7) the projected edge's strain
# control points reach 3.15 > nu_max = 2.25 unsplit (split: auto then starts from two
# pieces along s); degree 8 holds the arc within the bounds with one.
#
# Feasibility: the arc is 0.22 x 5.236 = 1.152 m long, strain 1.152 in [0.7, 2.25];
# bending 5.24 rad/m below bending / sqrt(1 + sin(pitch)) = 8 / 1.16 = 6.9 with pitch 20deg.
name: tight_curl
description: "Line curls into a 300-degree arc"
formations:
  initial:
    line: {start: [0, 0, 1], end: [1, 0, 1]}
  final:
    arc:
      center: [0.5, 1.0, 1]
      radius: 0.22
      normal: [0, 0, 1]
      start_angle: 240deg
      end_angle: -60deg
    at_rest: true
bounds:
  strain: [0.7, 2.25]
  bending: 8
  speed: 0.5
  angular_rate: 2.5
  pitch: 20deg
time:
  horizon: free
  bounds: [0.5, 60]
discretization:
  degree: [8, 6]
cost:
  leader_tracking: 1
  time: 0.1
