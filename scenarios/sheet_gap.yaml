# yaml-language-server: $schema=rodplan.schema.json
# A banner of drones flies through a gap narrower than itself between two walls:
# it can neither shrink enough (stretch at least 0.8) nor go around, so it bends
# into a trough, passes, and flattens again (issue 18).
name: sheet_gap
description: A 1 m wide sheet passes a 0.7 m gap between two boxes by bending.
formation:
  sheet: {size: [1.0, 0.4], agents: [10, 4]}
formations:
  initial:
    plane: {center: [-1.0, 0, 0], axes: [[0, 1, 0], [1, 0, 0]]}
  final:
    plane: {center: [1.0, 0, 0], axes: [[0, 1, 0], [1, 0, 0]]}
    at_rest: true
obstacles:
  - box: {center: [0, 0.85, 0], size: [0.2, 1.0, 2.0]}
    name: left wall
  - box: {center: [0, -0.85, 0], size: [0.2, 1.0, 2.0]}
    name: right wall
margin: 0.02
bounds:
  stretch: [0.8, 1.25]
  bending: 40
  speed: 2.0
discretization:
  degree: [4, 2, 6]
  cells: [1, 1, 4]
