# yaml-language-server: $schema=rodplan.schema.json
# A 10 x 10 sheet of drones, level above a ball, settles into a dome around it
# (issue 18: the formation is a Cosserat shell, r(s1, s2, t), one Bernstein volume).
name: sheet_dome
description: A flat 1 m x 1 m sheet of 100 drones becomes a spherical cap around a ball.
formation:
  sheet: {size: [1.0, 1.0], agents: [10, 10]}
formations:
  initial:
    plane: {center: [0, 0, 1.2]}
  final:
    cap: {center: [0, 0, 0.5], radius: 0.5}
    attitude: surface  # every drone ends facing out of the dome (d3 its normal)
    at_rest: true
obstacles:
  - sphere: {center: [0, 0, 0.5], radius: 0.3}
    name: ball
margin: 0.05
bounds:  # shear is optional: its rows are dense and slow
  stretch: [0.6, 1.6]
  bending: 12
  speed: 1.0
  angular_rate: 3  # of every drone's attitude, |J(theta) theta_t| (rad/s)
