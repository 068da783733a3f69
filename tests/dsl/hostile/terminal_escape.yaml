# Hostile on purpose: keys that would set the terminal's title and clear the screen.
formations:
  initial: {line: {start: [0, 0, 0], end: [0, 0, 0.24]}}
  final: {line: {start: [1, 0, 0], end: [1, 0, 0.24]}}
bounds: {strain: [0.7, 2.25], bending: 1.55, speed: 0.35, angular_rate: 2.5}
"\e]0;pwned\a": 1
time: {"\e[2J\e[H": 1, "abc\u202edef": 2}
