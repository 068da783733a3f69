# Invalid on purpose: an alias that contains itself.
formations: &loop
  initial: *loop
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
