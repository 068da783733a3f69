# Hostile on purpose: values YAML 1.1 would silently convert.
formation:
  agents: 010
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
    at_rest: no
  final:
    line: {start: [0x10, 0, 0], end: [1, 0, 0.24]}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 2001-12-14
  angular_rate: on
time:
  horizon: 1:30
