# A pitch limit at gimbal lock and a misspelt attitude
formation:
  sheet: {size: [1, 1], agents: [4, 4]}
formations:
  initial:
    plane: {center: [0, 0, 0]}
    attitude: surfce
  final:
    plane: {center: [0, 0, 1]}
bounds: {stretch: [0.5, 1.5], bending: 5, speed: 1, angular_rate: 2, pitch: 90deg}
