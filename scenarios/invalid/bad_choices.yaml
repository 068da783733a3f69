# Invalid on purpose: words that are not accepted values (with did-you-mean).
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
    attitude: upright
  final:
    line: {start: [1, 0, 0], end: [1, 0, 0.24]}
    fit: exactly
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
time:
  horizon: fixed
discretization:
  formulation: certfied
