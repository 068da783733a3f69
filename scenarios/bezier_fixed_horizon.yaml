# yaml-language-server: $schema=rodplan.schema.json
#
# A line of drones becomes a cubic Bezier curve in a fixed 8 s, imposed exactly: the Bezier
# has degree 3 <= m = 6, so its control points (elevated to degree 6) are the edge's, in the
# curve's own parameter (`parameterization: uniform`).  The bounded surfaces are elevated
# (2 along s, 1 along t) and split into 2 x 2 patches before bounding.
name: bezier_fixed_horizon
description: "Line to an exact cubic Bezier in a fixed horizon, with elevation and splitting"
formations:
  initial:
    line: {start: [0, 0, 1], end: [1, 0, 1]}
  final:
    bezier: [[0, 1.5, 1], [0.3, 1.9, 1.1], [0.7, 1.1, 1.1], [1, 1.5, 1]]
    parameterization: uniform
    fit: exact
    attitude: {euler: [0, 0, pi/2]}
bounds:
  strain: [0.7, 2.25]
  bending: 3
  speed: 0.5
  angular_rate: 2.5
time:
  horizon: 8
cost:
  leader_tracking: 1
  energy: 0.1
discretization:
  degree: [6, 6]
  elevate: [2, 1]
  split: [2, 2]
solver:
  max_iter: 500
  tol: 1e-8
  options:
    ipopt.print_level: 0
