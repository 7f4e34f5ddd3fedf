# Out of a corridor through a standard door on Risk-RRT's plan (thesis 5.3.3, issue 12): a 1.8 m
# corridor with a 1.0 m door in its right wall at x = 5 m; the goal is 1.5 m beyond the door, on
# its axis (outside the corridor). The planner (Risk-RRT in the loop, a plan every 0.3 s grown for
# 300 RRT iterations and delivered 0.08 s after its snapshot, tracked by the Kanayama law) gives
# v_r; with `mode: autonomous` the chair drives on it alone, the shared modes share it with the
# ideal user by (7.7). The footprint's clearance to the walls and the door frame is in
# trajectory.csv (`clearance`). The run ends at the goal (within 0.5 m).
#   asc run door_riskrrt                 # the planner alone
#   asc run door_riskrrt --mode qp       # shared with the user under the safety levels
name: door_riskrrt
dt: 0.05
duration: 30.0
task: navigation
mode: autonomous
world:
  corridor:
    width: 1.8
    length: 10.0
    doors:
      - {side: right, at: 5.0, width: 1.0}
robot:
  start: [2.0, 0.0, 0.0]
user:
  model: ideal
  goal: [5.0, -2.4]
  route: [[5.0, 0.0]]     # the user drives to the door's axis, then through it
planner: {name: riskrrt, period: 0.3, budget: 0.08, iterations: 300}
