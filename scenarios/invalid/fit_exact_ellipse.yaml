# Invalid on purpose: fit: exact for an ellipse; a tangent attitude that bends too fast.
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    ellipse:
      center: [0.1, 0.1, 0.1]
      semi_axes: [0.2, 0.1]
      axes: [[1, 0, 0], [0, 1, 0]]
      angles: [0, pi/2]
    fit: exact
    attitude: tangent
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
