# Joining the side-by-side pair while two people walk across between the chair and the group
# (6.5.3, figure 6.9): straight paths at 0.8 m/s, each walker slows to a stop while the chair is
# within 1 m ahead of them (sim/humans.py). Run `--mode qp` for the distance-constrained QP form;
# the autonomous mode here has the reactive slow-down of controller.group_joining.reactive.
name: group_walkers
dt: 0.05
duration: 80.0
task: group_joining
mode: qp
world:
  corridor: {width: 30.0, length: 40.0}
  groups:
    - members: [[19.5, 0.0, 1.5707963], [20.5, 0.0, 1.5707963]]
  people:
    - path: [[15.0, 4.6], [26.0, 4.6]]
      speed: 0.8
    - path: [[26.0, 3.7], [14.0, 3.7]]
      speed: 0.8
robot:
  start: [20.3, 6.8, -1.5707963]
controller:
  group_joining:
    reactive: [0.5, 1.2]
