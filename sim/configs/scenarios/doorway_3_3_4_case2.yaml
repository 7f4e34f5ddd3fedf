# 3.3.4 case II: autonomous doorway passing with l2 = 0.5 m, w2 = -0.5 m, theta2 = -0.8 rad,
# h2 = 0.5 m; m = 0.2 m, k = 2, v* = 0.1 m/s. The doorpost is 1.5 m ahead of the chair and
# 1.5 m to its right, the camera starts parallel to the wall (chair heading 0.8 rad); the door
# camera tracks the doorpost at any bearing, as in the thesis's simulation.
name: doorway_3_3_4_case2
dt: 0.05
duration: 60.0
task: doorway_passing
mode: autonomous
world:
  corridor: {width: 3.0, length: 12.0, doors: [{side: right, at: 3.25, width: 1.5}]}
robot:
  start: [1.0, 0.0, 0.8]
  cameras:
    door_right: {l: 0.5, w: -0.5, h: 0.5, theta: -0.8, fov_deg: 360}
controller:
  v_star: 0.1
  doorway_law: {m: 0.2, k: 2.0, switch_offset: 0.01}
