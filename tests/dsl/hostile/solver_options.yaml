# Hostile on purpose: solver options that name files or libraries, unknown ones, wrong types.
formations:
  initial: {line: {start: [0, 0, 0], end: [0, 0, 0.24]}}
  final: {line: {start: [1, 0, 0], end: [1, 0, 0.24]}}
bounds: {strain: [0.7, 2.25], bending: 1.55, speed: 0.35, angular_rate: 2.5}
solver:
  options:
    output_file: ../../../README.md
    option_file_name: /etc/passwd
    hsllib: libevil.so
    linear_solver: ma57
    max_iter: [1, 2]
    no_such_option: 1
    mu_strateg: adaptive
    ipopt.print_level: 0
