# yaml-language-server: $schema=rodplan.schema.json
#
# Case 1 of the seed paper (Golestaneh, Hammond, Cichella), Table I, value for value:
# a straight line of agents becomes a quarter of an ellipse in 3-D, around a sphere.
#
# Readings where the paper is ambiguous:
# - Parameterization of the target: the paper gives "theta in [0, pi/2]" only.  We map s to
#   the ellipse by ARC LENGTH (the default).  The quarter ellipse is 0.2422 m long and the rod
#   0.24 m, so the target strain is about 1.01 everywhere.  With a uniform theta the strain at
#   theta = 0 would be b (pi/2) / 0.24 = 0.65 < nu_min = 0.7: provably infeasible
#   (scenarios/invalid/strain_uniform_ellipse.yaml shows the check).
# - The axes are not exactly unit or orthogonal (norms 0.994, 0.997; u1 . u2 = 0.007):
#   they are normalized and u2 is orthogonalized against u1 on load (`rodplan check` notes it).
# - mu_max is given in "Rad"; we read it as the bending bound norm(h) <= 1.55 rad/m.
# - The initial formation X_o = s e3, s in [0, 0.24] m, is the line from the origin up the
#   z axis; its length 0.24 m is the rod length s_f (formation.length defaults to it).
# - Attitudes: the paper's cost tracks the leaders' angles but gives no target attitude; we
#   keep the language defaults (initial {euler: [0, 0, 0]} at rest, final attitude free).
# - The paper's initial guess is "a static point surface" (infeasible); we use the default
#   `interpolate` (set solver.initial_guess: static to reproduce the paper).
name: paper_case1_ellipse
description: "Seed paper, Case 1: line to quarter ellipse around a sphere (Table I)"
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
    ellipse:
      center: [0.1, 0.1, 0.1]
      semi_axes: [0.2, 0.1]
      axes: [[0.53, 0.26, 0.80], [0.45, -0.89, 0]]
      angles: [0, pi/2]
    parameterization: arc_length
obstacles:
  - sphere: {center: [0.11, 0.05, 0.16], radius: 0.03}
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
cost:
  leader_tracking: 1
discretization:
  degree: [6, 6]
