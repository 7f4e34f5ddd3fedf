# 3.3.4 case I: autonomous doorway passing with an ideal door camera (l2 = w2 = theta2 = 0,
# h2 = 0.5 m), m = 0.2 m, k = 2, v* = 0.1 m/s, switch at r = m + 0.01 m. The doorpost (the near
# post of a door in the right wall) is 1.5 m ahead of the chair and 1.5 m to its right; the
# camera starts parallel to the wall. The door camera tracks the doorpost at any bearing, as in
# the thesis's simulation (fov 360 deg).
name: doorway_3_3_4_case1
dt: 0.05
duration: 60.0
task: doorway_passing
mode: autonomous
world:
  corridor: {width: 3.0, length: 12.0, doors: [{side: right, at: 3.25, width: 1.5}]}
robot:
  start: [1.0, 0.0, 0.0]
  cameras:
    door_right: {l: 0.0, w: 0.0, h: 0.5, theta: 0.0, fov_deg: 360}
controller:
  v_star: 0.1
  doorway_law: {m: 0.2, k: 2.0, switch_offset: 0.01}
