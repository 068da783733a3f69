# yaml-language-server: $schema=rodplan.schema.json
#
# A convoy of 7 ground robots given by their positions (`points`): from a straight column to
# a bent column 2 m away, above the ground (a halfspace), in minimum time plus a little energy.
# Each `points` formation is the polyline through its points, spread by arc length; the
# robots keep a constant heading (yaw 45 deg) at the end.
name: points_convoy
description: "Convoy of agents given by position, straight column to bent column"
formation:
  agents: 7
formations:
  initial:
    points: [[0, 0, 0.2], [0.5, 0, 0.2], [1, 0, 0.2]]
  final:
    points:
      points: [[2, 1, 0.2], [2.3, 1.4, 0.2], [2.5, 1.9, 0.2], [2.6, 2.4, 0.2]]
    attitude: {euler: [0, 0, 45deg]}
    at_rest: true
obstacles:
  - name: ground
    halfspace: {normal: [0, 0, 1], point: [0, 0, 0]}
    margin: 0.05
bounds:
  strain: [0.8, 2]
  bending: 3
  speed: 1
  angular_rate: 1.5
time:
  bounds: [1, 60]
  guess: 5
cost:
  time: 1
  energy: 0.1
discretization:
  degree: [6, 6]
  split: [2, 1]   # the bent column's fitted edge needs two pieces along s (see rodplan check)
