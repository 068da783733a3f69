# Invalid on purpose: YAML tags that would construct Python objects.
formations:
  initial:
    line: {start: [0, 0, 0], end: !!python/object/apply:os.system ["echo hacked"]}
  final:
    line: {start: [1, 0, 0], end: [1, 0, 0.24]}
bounds:
  strain: [0.7, 2.25]
  bending: !!python/name:os.system
  speed: 0.35
  angular_rate: 2.5
