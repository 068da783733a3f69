# A sheet with a curve for a surface, two surfaces, and a misspelt key
formation:
  sheet: {size: [1, 1], agent: [5, 5]}
formations:
  initial:
    line: {start: [0, 0, 0], end: [1, 0, 0]}
  final:
    plane: {center: [0, 0, 1]}
    cap: {center: [0, 0, 0], radius: 1}
bounds: {stretch: [0.5, 1.5], bending: 5, speed: 1}
