# yaml-language-server: $schema=rodplan.schema.json
#
# 25 drones in a 1 m straight line (x from 0 to 1, y = 0, z = 1) fly 1.5-1.75 m forward
# and bend into a 120-degree arc of radius 0.5 m, hovering at the end.  A ball of radius
# 0.15 m sits at [0.5, 0.75, 1], on the straight path of the middle drone: the default
# initial guess (the blend between the two formations) goes right through it, so the
# solver must find a way around (over, under or to a side) from an infeasible start.
#
# Feasibility: the arc is 0.5 x 2 pi / 3 = 1.047 m long for a 1 m rod, strain 1.047 in
# [0.7, 2.25]; it turns 2 pi / 3 = 2.09 rad over 1 m of rod, bending 2.09 rad/m, below
# bending / sqrt(1 + sin(pitch)) = 3 / 1.16 = 2.59 with pitch 20deg.  The ball clears both
# formations by 0.6 m (minus the 0.03 m margin).
name: arc_past_ball
description: "25-drone line bends into a 120-degree arc past a ball on the straight path"
formation:
  agents: 25
formations:
  initial:
    line: {start: [0, 0, 1], end: [1, 0, 1]}
  final:
    arc:
      center: [0.5, 2.0, 1]
      radius: 0.5
      normal: [0, 0, 1]
      start_angle: 210deg
      end_angle: 330deg
    at_rest: true
margin: 0.03
obstacles:
  - name: ball
    sphere: {center: [0.5, 0.75, 1], radius: 0.15}
bounds:
  strain: [0.7, 2.25]
  bending: 3
  speed: 0.5
  angular_rate: 2.5
  pitch: 20deg
time:
  horizon: free
  bounds: [0.5, 60]
cost:
  leader_tracking: 1
  time: 0.1
