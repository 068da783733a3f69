# yaml-language-server: $schema=rodplan.schema.json
#
# Case 1 of the seed paper (a line of drones becomes a quarter ellipse) with a ball that
# crosses the formation's path at a constant velocity (issue 17) instead of Case 1's ball
# at rest. The ball moves along -y at 0.2 m/s; without it the plan's middle agent passes
# (0.134, -0.012, 0.142) at t = 0.65 s, where the ball then is. At t = 0 the ball is
# 0.18 m from the initial line, and for any horizon of at least 1 s at least 0.10 m from
# the final ellipse at T. A plan that took the ball for one at rest at its t = 0 place
# goes through it; this one knows its motion (the ball's clock is the plan's t).
name: crossing_ball
description: "Case 1 with a ball crossing the formation's path at constant velocity"
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    ellipse:
      center: [0.1, 0.1, 0.1]
      semi_axes: [0.2, 0.1]
      axes: [[0.53, 0.26, 0.80], [0.45, -0.89, 0]]
      angles: [0, pi/2]
    parameterization: arc_length
obstacles:
  - name: ball
    sphere: {center: [0.134, 0.118, 0.142], radius: 0.03, velocity: [0, -0.2, 0]}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
time:
  horizon: free
  bounds: [1, 1000]
cost:
  leader_tracking: 1
discretization:
  degree: [6, 6]
