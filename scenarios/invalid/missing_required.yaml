# Invalid on purpose: required keys left out.
formations:
  initial:
    line: {start: [0, 0, 0]}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
