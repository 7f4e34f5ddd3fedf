# Controller parameters: the thesis's values, with the section beside each. They equal the defaults of
# the qpctl dataclasses (ControllerConfig, CorridorAssist, qpctl.corridor_limits.CorridorMargins,
# ...), which hold them for code that builds a config without these files (tests/test_config.py).
joystick_timeout: 0.5          # s; older joystick samples are not trusted (ours)
fade_time: 0.5                 # s; a task whose feature is lost fades out over this (ours)
reference_max_age: 0.5         # s; a bare Observation.v_r older than this (by v_r_t) is not trusted (ours)
v_star: 0.2                    # m/s, constant forward velocity of the servo laws (3.2.4)
printed_laws: false            # true: (3.14) and (3.30) exactly as printed, for comparison
corridor_law:                  # corrected corridor law (ours; see qpctl/laws.py)
  lam: 1.0
  k_theta: 1.5
  x_f_max: 0.5
doorway_law:                   # (3.30)
  m: 0.2                       # margin m (3.3.4)
  k: 2.0                       # gain k (3.3.4)
  switch_offset: 0.01          # switch to the circular branch at r = m + 0.01 m (3.3.4)
  switch_band: 0.1             # m; the corrected law blends its two branches over [m_s, m_s + band] (ours)
corridor_assist:               # assisted corridor following (4.1.5)
  lam: 0.3                     # gain lambda (4.1.5)
  interval_gain: 1.0           # 1/s; qp modes: features approach their bounds at most at this
                               # rate times their distance to them (ours)
  x_f: {lower: -0.9, lower_safe: -0.3, upper_safe: 0.3, upper: 0.9}   # (4.1.5), tan(fov/2) = 0.916
  margin_left: 0.15            # m, camera to left wall (4.1.5)
  margin_right: 0.60           # m, camera to right wall (4.1.5)
  margin_act: 0.15             # m; 4.1.5 uses 0.30, which leaves no safe interval once the
                               # margins come from the footprint (ours)
  margins_from_footprint: true # margins from the footprint and heading allowance (ours)
  plain_inverse: false         # true: pinv(H J) H of (4.1) instead of (4.4), for comparison
  metric: [10.0, 1.0]          # weights of (v, omega) in the inverses: correct with omega before
                               # taking the forward speed away; [1, 1] is (4.4) as printed and can
                               # freeze a chair that a user keeps turning toward the wall (ours)
  heading_allowance: 0.3       # rad, heading the footprint margins allow for (ours)
doorway_assist:                # assisted doorway (4.2.3)
  r_s: 0.8                     # m (4.2.3)
  r_u: 0.1                     # m (4.2.3)
  g: 2.0                       # normalising factor g of (4.16) (4.2.3)
fov_fade: 0.15                 # rad; a doorpost's weight fades to 0 at the image edge (ours)
doorpost_clearance: 0.1        # m, side clearance the corrected doorway law keeps from the doorpost (ours)
force:                         # haptic feedback (4.1.5)
  alpha_F: 0.7                 # normalising factor alpha_F (4.1.5)
  f_max: 3.3                   # N, maximum force of the haptic device (4.1.5)
  cap: 2.2                     # N, force cap [NAS95] (4.1.5)
  u_scale: [1.0, 1.0]          # command at full stick deflection (v m/s, omega rad/s)
  stick_stiffness: 25.0        # N per unit deflection; the force never pushes the stick past u (ours)
solver: quadprog               # QP modes: quadprog, daqp, osqp, proxqp or clarabel (ours)
wall_safe: 0.05                # m; qp mode: clearance the wall barrier keeps (ours)
wall_gamma: 2.0                # 1/s; qp mode: barrier rate, d_dot >= -gamma (d - d_safe) (ours)
obstacle_memory: 3.0           # m; qp mode: a doorpost out of view stays a constraint while this near (ours)
wall_danger: [0.05, 0.3]       # m; qp mode: d_A_min, d_A_max of (7.8) for the walls (ours)
danger: [0.5, 3.0]             # d_A_min, d_A_max of (7.8) in m (7.3.1)
mpc:                           # qp_mpc mode: receding-horizon QP, one per tick (ours; qpctl/mpc.py)
  horizon: 20                  # steps of dt (>= 10): 1 s at 20 Hz; N dt >= v_max / (2 dv_max) (0.83 s)
                               # lets the chair stop for an obstacle that enters the horizon
  track: [1.0, 1.0]            # weights of (v, omega) on u_k - ((I - A) v_op + A v_r), (7.7)
  rate: [0.2, 0.02]            # weights of (v, omega) on u_k - u_{k-1} over the horizon
  slack_l1: 1000.0             # exact penalty on the distance rows' slacks
  slack_l2: 10000.0
  d_safe: 0.05                 # m, clearance of the footprint to walls and doorposts
  discs: 3                     # discs covering the footprint for the distances to points
  max_points: 4                # nearest doorposts (or people) kept as obstacle points
  scan_points: 8               # navigation: nearest laser returns (one per 15 deg sector) kept as points
  solver: daqp                 # daqp or quadprog (dense active-set; see bench/mpc_step.py)
group_joining:                 # group joining (chapter 6; qpctl.laws)
  law: orbit                   # orbit (default), stack ((6.13) corrected) or printed ((6.13) as printed)
  lam: 0.1                     # gain lambda (6.5.2)
  orbit:                       # the default law (ours)
    k_beta: 2.0                # bearing around V_i decays twice as fast as the distance: arrive facing V_i
    k_heading: 10.0            # heading gain, times lam
    nu: 0.05                   # m, heading bias toward V_i (defines the final heading)
    v_max: 0.5                 # m/s, cap on the desired velocity
    v_back: 0.1                # m/s, largest reverse speed asked
    align: 0.02                # m: this near the meeting point the heading target is V_i alone
  stack:                       # (6.13) corrected; k1 = fov/120, k2 = 4/3 k1 from the laser (6.4.3)
    damping: 0.05              # J2^(P+) = P damped_pinv(J2 P); 0: the eigenbasis form of (6.13)
  social:                      # qp mode, level 1
    intimate: 0.45             # m, Hall's intimate zone (5.3.1)
    margin: 0.05               # m
    gamma: 1.0                 # 1/s, barrier rate
    obstacle: 0.05             # m the footprint keeps from the laser's returns (walls; ours)
    obstacle_reach: 1.5        # m: returns farther from the footprint give no row (ours)
  reactive: null               # autonomous mode: [d_stop, d_slow] m of a reactive slow-down; null: off
