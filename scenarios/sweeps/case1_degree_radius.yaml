# Case 1 of the seed paper at three degrees and four sphere radii (12 variants):
#   rodplan sweep scenarios/sweeps/case1_degree_radius.yaml --scheduler local:2
scenario: ../paper_case1_ellipse.yaml
product:
  discretization.degree: [[4, 4], [5, 5], [6, 6]]
  obstacles[0].sphere.radius: {start: 0.02, stop: 0.035, num: 4}
