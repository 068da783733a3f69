# Invalid on purpose: number expressions beyond + - * / ( ), numbers and pi.
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    arc:
      center: [0, 0, "sqrt(2)"]
      radius: "2 ** 100000"
      normal: [0, 0, "().__class__"]
      start_angle: "pi / (1 - 1)"
      end_angle: "e"
bounds:
  strain: [0.7, 2.25]
  bending: "1.55 +"
  speed: 0.35
  angular_rate: 2.5
