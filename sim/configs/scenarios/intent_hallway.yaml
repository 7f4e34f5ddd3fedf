# User intention in the loop (thesis 7.2-7.3.1, issue 11): a user with a right weak signal
# (omega_th = -0.1 rad/s) follows a corridor with doors, turns right through a 4 m wide opening
# into a hallway and joins the group standing there, at its meeting point (6.3). The predictor
# of 7.2.2 (r_min 1.5 m, r_max 3.5 m, phi_r 0.18 rad, d_min 0.5 m, d_max 3 m, D = 3 m: 7.3.1)
# knows the doors (the centre of each gap, facing out) and the group's meeting point; each tick
# its goal goes to the go-to-goal planner, whose plan is the reference v_r of (7.7), and P_g
# weighs the assistance (7.2.3). d_A of (7.8) is the footprint's distance to the walls and to
# the people's personal spaces and the group's O-space.
#   asc run intent_hallway                        # P_g weighs A (7.2.3)
#   asc run intent_hallway --mode policy_blend    # the shared-autonomy baseline's arbitration
# Corridor 2 m wide from x = 0 to 22 m; doors: left at x = 5 m and right at x = 9 m (1 m wide),
# the hallway's opening on the right from x = 13 to 17 m; the hallway is x in [11, 21] m,
# y in [-8, -1] m. The group: two people side by side at (15.3, -5.2) and (16.3, -5.2), facing
# the corridor (+y); its meeting point is (15.8, -2.87), facing them.
name: intent_hallway
dt: 0.05
duration: 50.0
task: navigation
mode: analytic
world:
  corridor:
    width: 2.0
    length: 22.0
    doors:
      - {side: left, at: 5.0, width: 1.2}
      - {side: right, at: 9.0, width: 1.2}
      - {side: right, at: 15.0, width: 4.0}
  walls:
    - [11.0, -1.0, 11.0, -8.0]
    - [11.0, -8.0, 21.0, -8.0]
    - [21.0, -8.0, 21.0, -1.0]
  groups:
    - members: [[15.3, -5.2, 1.5707963], [16.3, -5.2, 1.5707963]]
robot:
  start: [1.0, 0.0, 0.0]
user:
  model: weak_right
  params: {omega_th: -0.1}
  route: [[13.5, 0.0], [15.6, -1.2]]
  goal: [15.8, -2.87]
controller:
  danger: [0.1, 0.8]    # m; (7.3.1)'s [0.5, 3.0] would assist fully all along a 2 m corridor,
                        # whose walls leave a 0.7 m wide chair 0.65 m on the centre line
intention:
  predictor: bayes
  goals: {doors: true, meeting_points: true}
