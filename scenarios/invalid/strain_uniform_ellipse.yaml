# Invalid on purpose: the paper's Case 1 with a uniform theta: strain 0.65 < nu_min.
name: strain_uniform_ellipse
description: "Case 1 with a uniform theta parameterization"
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    ellipse:
      center: [0.1, 0.1, 0.1]
      semi_axes: [0.2, 0.1]
      axes: [[0.53, 0.26, 0.80], [0.45, -0.89, 0]]
      angles: [0, pi/2]
    parameterization: uniform
obstacles:
  - sphere: {center: [0.11, 0.05, 0.16], radius: 0.03}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
cost:
  leader_tracking: 1
discretization:
  degree: [6, 6]
