# Invalid on purpose: obstacles that the initial formation already violates.
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    line: {start: [1, 0, 0], end: [1, 0, 0.24]}
margin: 0.01
obstacles:
  - sphere: {center: [0.02, 0, 0.12], radius: 0.03}
  - name: ground
    halfspace: {normal: [0, 0, 1], point: [0, 0, 0.1]}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
