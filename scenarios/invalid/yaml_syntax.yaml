# Invalid on purpose: a YAML syntax error (unclosed flow mapping).
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]
  final:
    line: {start: [1, 0, 0], end: [1, 0, 0.24]}
