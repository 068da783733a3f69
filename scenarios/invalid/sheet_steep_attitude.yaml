# Attitudes the plan cannot hold: a vertical sheet whose s1 runs upward pitches its
# surface frame by 90 degrees, and an Euler attitude beyond bounds.pitch
formation:
  sheet: {size: [1, 1], agents: [4, 4]}
formations:
  initial:
    plane: {center: [0, 0, 1], axes: [[0, 0, 1], [0, 1, 0]]}
    attitude: surface
  final:
    plane: {center: [2, 0, 1]}
    attitude: {euler: [0, 70deg, 0]}
bounds: {stretch: [0.5, 1.5], bending: 5, speed: 1, pitch: 60deg}
