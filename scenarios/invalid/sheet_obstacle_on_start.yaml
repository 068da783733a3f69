# The ball sits on the initial sheet, and the final cylinder stretches the sheet
formation:
  sheet: {size: [1, 1], agents: [4, 4]}
formations:
  initial:
    plane: {center: [0, 0, 0]}
  final:
    cylinder: {center: [0, 0, 1], radius: 0.4}
obstacles:
  - sphere: {center: [0.1, 0.1, 0.05], radius: 0.1}
time: {horizon: 2}
bounds: {stretch: [1.1, 1.5], bending: 5, speed: 1}
