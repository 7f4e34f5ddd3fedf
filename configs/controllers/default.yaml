# Controller parameters: the thesis's values, with the section beside each.
joystick_timeout: 0.5          # s; older joystick samples are not trusted (ours)
fade_time: 0.5                 # s; a task whose feature is lost fades out over this (ours)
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
wall_danger: [0.05, 0.3]       # m; qp mode: d_A_min, d_A_max of (7.8) for the walls (ours)
danger: [0.5, 3.0]             # d_A_min, d_A_max of (7.8) in m (7.3.1)
