# 4.2.3 case II: assisted doorway passing (4.13)-(4.16) with the thesis's point robot (l = w = 0,
# no footprint). The chair is 1 m before the doorpost along the corridor and 0.2 m from the
# right wall line, heading 0.05 rad away from it; the user means to carry on along the corridor
# and holds v_op = (0.2, 0). [r_s, r_u] =
# [0.8, 0.1] m, g = 2, k = 1.5. The door camera (not given for 4.2.3) looks 0.8 rad to the right (as in 3.3.4) with a 120 deg field of view, so the doorpost is in view both when the chair faces it and when it is beside it.
name: doorway_4_2_3_case2
dt: 0.05
duration: 30.0
task: doorway_passing
mode: analytic
world:
  corridor: {width: 3.0, length: 12.0, doors: [{side: right, at: 2.95, width: 0.9}]}
robot:
  start: [1.5, -1.3, 0.05]
  footprint: {length: 0.02, width: 0.02, axle_from_rear: 0.01}   # a point robot (2 cm square)
  cameras:
    door_right: {l: 0.0, w: 0.0, h: 0.5, theta: -0.8, fov_deg: 120}
user:
  model: constant
  params: {v: 0.2, omega: 0.0}
controller:
  doorway_law: {m: 0.2, k: 1.5, switch_offset: 0.01}
  doorway_assist: {r_s: 0.8, r_u: 0.1, g: 2.0}
