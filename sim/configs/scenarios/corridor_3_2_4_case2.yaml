# 3.2.4 case II: autonomous corridor following with l1 = w1 = 0.5 m, h1 = 0.5 m, v* = 0.2 m/s,
# in a 2.0 m corridor. The start pose produces x_f = -1, theta_m = -0.85 rad. theta_m* comes
# from the model's extrinsics (-atan(w/h) = -pi/4), not the thesis's hand-tuned -0.3 rad.
name: corridor_3_2_4_case2
dt: 0.05
duration: 30.0
task: corridor_following
mode: autonomous
world:
  corridor: {width: 2.0, length: 30.0}
robot:
  start: [1.0, 0.4024614, -0.7853982]
  cameras:
    corridor: {l: 0.5, w: 0.5, h: 0.5, theta: 0.0, fov_deg: 120}
controller:
  v_star: 0.2
