# A grid of the wrong size and a cap too small for the sheet
formation:
  sheet: {size: [2, 2], agents: [3, 3]}
formations:
  initial:
    grid:
      - [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
      - [[0, 1, 0], [1, 1, 0], [2, 1, 0]]
  final:
    cap: {center: [0, 0, 0], radius: 0.3}
bounds: {stretch: [0.5, 1.5], bending: 5, speed: 1}
