# Invalid on purpose: a helix whose pitch and slope disagree.
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    helix:
      center: [0.12, 0.1, 0.04]
      axis: [0, 0, 1]
      radius: 0.01
      pitch: 0.02*pi
      slope: pi/3
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
