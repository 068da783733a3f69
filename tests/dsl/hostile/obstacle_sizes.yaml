# Hostile on purpose: obstacles of sizes that overflow or take too long to check.
formations:
  initial: {line: {start: [0, 0, 0], end: [0, 0, 0.24]}}
  final: {line: {start: [1, 0, 0], end: [1, 0, 0.24]}}
bounds: {strain: [0.7, 2.25], bending: 1.55, speed: 0.35, angular_rate: 2.5}
obstacles:
  - polytope: {vertices: [[6.0000, 5.0000, 0], [5.5403, 5.8415, 1], [4.5839, 5.9093, 2], [4.0100, 5.1411, 0], [4.3464, 4.2432, 1], [5.2837, 4.0411, 2], [5.9602, 4.7206, 0], [5.7539, 5.6570, 1], [4.8545, 5.9894, 2], [4.0889, 5.4121, 0], [4.1609, 4.4560, 1], [5.0044, 4.0000, 2], [5.8439, 4.4634, 0], [5.9074, 5.4202, 1], [5.1367, 5.9906, 2], [4.2403, 5.6503, 0], [4.0423, 4.7121, 1], [4.7248, 4.0386, 2], [5.6603, 4.2490, 0], [5.9887, 5.1499, 1], [5.4081, 5.9129, 2], [4.4523, 5.8367, 0], [4.0000, 4.9911, 1], [4.4672, 4.1538, 2], [5.4242, 4.0944, 0], [5.9912, 4.8676, 1], [5.6469, 5.7626, 2], [4.7079, 5.9564, 0], [4.0374, 5.2709, 1], [4.2519, 4.3364, 2], [5.1543, 4.0120, 0], [5.9147, 4.5960, 1], [5.8342, 5.5514, 2]]}
  - sphere: {center: [5, 5, 5], radius: 1e-300}
  - box: {center: [6, 5, 5], size: [1, 1e-300, 1]}
  - name: oooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooooo
    sphere: {center: [7, 5, 5], radius: 0.1}
  - sphere: {center: [8, 5, 5], radius: .inf}
