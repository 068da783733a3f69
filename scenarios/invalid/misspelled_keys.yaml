# Invalid on purpose: misspelled keys (with did-you-mean).
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    ellipse:
      center: [0.1, 0.1, 0.1]
      semiaxes: [0.2, 0.1]
      axes: [[0.53, 0.26, 0.80], [0.45, -0.89, 0]]
      angles: [0, pi/2]
    parametrization: arc_length
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angluar_rate: 2.5
