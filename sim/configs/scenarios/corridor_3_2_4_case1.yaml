# 3.2.4 case I: autonomous corridor following, ideal camera (l1 = w1 = 0, h1 = 0.5 m),
# v* = 0.2 m/s, in a 2.0 m corridor (the thesis gives no width). The start pose produces the
# thesis's initial features x_f = 0.15, theta_m = 0.55 rad (tests/test_thesis_cases.py checks).
name: corridor_3_2_4_case1
dt: 0.05
duration: 30.0
task: corridor_following
mode: autonomous
world:
  corridor: {width: 2.0, length: 30.0}
robot:
  start: [1.0, -0.3031610, 0.1488899]
  cameras:
    corridor: {l: 0.0, w: 0.0, h: 0.5, theta: 0.0, fov_deg: 120}
controller:
  v_star: 0.2
