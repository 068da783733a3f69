# Invalid on purpose: values of the wrong type.
formation:
  agents: [10]
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
    at_rest: "yes"
  final:
    line: {start: [1, 0, 0], end: "far away"}
bounds:
  strain: 0.7
  bending: 1.55
  speed: true
  angular_rate: {max: 2.5}
