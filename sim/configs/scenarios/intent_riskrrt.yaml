# The design card's whole loop (thesis 7.2, 5.3.3; issues 11 and 12): intent_hallway's user and
# world, with Risk-RRT in place of the go-to-goal planner. Each tick the predictor of 7.2.2 reads
# the joystick and gives a short-term goal; Risk-RRT plans toward it in its receding loop (a plan
# every 0.3 s from the snapshot of that tick, and at once on every new goal, around the walls, the
# door frames and the group's social spaces), the Kanayama tracker turns the plan into v_r, and
# the controller shares it with the user, P_g weighing the assistance (7.2.3).
#   asc run intent_riskrrt                  # (7.7) with P_g
#   asc run intent_riskrrt --mode qp        # (7.7) under the barriers on the laser's walls and people
# Corridor 2 m wide from x = 0 to 22 m; doors: left at x = 5 m and right at x = 9 m (1.2 m wide),
# the hallway's opening on the right from x = 13 to 17 m; the hallway is x in [11, 21] m,
# y in [-8, -1] m. The group: two people side by side at (15.3, -5.2) and (16.3, -5.2), facing
# the corridor (+y); its meeting point is (15.8, -2.87), facing them. The user (weak right signal,
# omega_th = -0.1 rad/s) drives to the meeting point.
name: intent_riskrrt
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
planner: {name: riskrrt, period: 0.3, budget: 0.08, iterations: 300}
