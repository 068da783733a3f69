# Invalid on purpose: bounds that must be positive, a pitch bound at gimbal lock.
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    line: {start: [1, 0, 0], end: [1, 0, 0.24]}
bounds:
  strain: [-0.1, 2.25]
  bending: 0
  speed: -0.35
  angular_rate: 2.5
  pitch: 90deg
