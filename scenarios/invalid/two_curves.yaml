# Invalid on purpose: two curves in one formation, none in the other, an unknown shape.
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
    arc: {center: [0, 0, 0], radius: 1, normal: [0, 0, 1], start_angle: 0, end_angle: 1}
  final: {}
obstacles:
  - cylinder: {center: [0, 0, 0], radius: 1}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
