# yaml-language-server: $schema=rodplan.schema.json
#
# Case 1 of the seed paper (a line of drones becomes a quarter ellipse) with a ball
# thrown across the formation's path (issue 17): it leaves (0.1345, 0.118, 0.353), 0.21 m
# above the crossing ball's start, at 0.2 m/s along -y and falls under a (slow, scaled)
# gravity of 1 m/s^2, so that at t = 0.65 s it is where the plan without it has its
# middle agent, (0.1345, -0.012, 0.1416). A plan that took it to fly straight on at its
# initial velocity would expect it 0.21 m higher then, and goes through it (by 3 cm);
# this one knows its parabola (the ball's clock is the plan's t).
name: thrown_ball
description: "Case 1 with a ball thrown across the formation's path"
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
    sphere:
      center: [0.1345, 0.118, 0.353]
      radius: 0.03
      velocity: [0, -0.2, 0]
      acceleration: [0, 0, -1]
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
time:
  horizon: free
  bounds: [1, 100]
cost:
  leader_tracking: 1
discretization:
  degree: [6, 6]
