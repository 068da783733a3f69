# Hostile on purpose: sizes that would exhaust memory or time.
name: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa
formation:
  agents: 1e12
formations:
  initial: {line: {start: [0, 0, 0], end: [0, 0, 0.24]}}
  final: {line: {start: [1, 0, 0], end: [1, 0, 0.24]}}
obstacles:
  - ellipsoid: {center: [0.5, 0.5, 0.5], semi_axes: [1e-300, 0.1, 0.1]}
bounds: {strain: [0.7, 2.25], bending: 1.55, speed: 0.35, angular_rate: 2.5}
time:
  horizon: 1e12
discretization:
  degree: [1e12, 1000]
  elevate: 1e6
  split: [1000000, 1]
