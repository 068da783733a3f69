# Invalid on purpose: nu_min > nu_max and t_min > t_max (found by check).
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    line: {start: [1, 0, 0], end: [1, 0, 0.24]}
bounds:
  strain: [2.25, 0.7]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
time:
  bounds: [100, 1]
