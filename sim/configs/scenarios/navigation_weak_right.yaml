# Distance-to-danger sharing (7.7)-(7.9) for a user with a right weak signal (7.3.1): omega_op
# cannot go below omega_th = -0.1 rad/s. The chair starts near the left wall heading toward it,
# so reaching the centre line needs a right turn the user cannot signal. v_r comes from the
# robot's own route follower (pure pursuit of the centre line); d_A is the footprint's
# clearance; [d_A_min, d_A_max] = [0.5, 3.0] m (7.3.1) unless overridden. Compare the modes
# none, analytic (7.7) and analytic_uniform (alpha_v = alpha_omega) with `--mode`.
# The run measures the manoeuvre away from the wall, over within the first 10 s: it does not
# reach the goal (reached_goal: false). The 27 m to the goal take about 68 s at the user's
# 0.4 m/s and the duration is 40 s (the chair ends at x = 16.8 m on the centre line).
name: navigation_weak_right
dt: 0.05
duration: 40.0
task: navigation
mode: analytic
world:
  corridor: {width: 1.8, length: 30.0}
robot:
  start: [1.0, 0.2, 0.25]
user:
  model: weak_right
  params: {omega_th: -0.1}
  goal: [28.0, 0.0]
controller:
  danger: [0.05, 0.5]   # m; the thesis's [0.5, 3.0] is for people in a hallway, a 1.8 m
                        # corridor never gives 0.5 m of clearance to a 0.7 m wide chair
