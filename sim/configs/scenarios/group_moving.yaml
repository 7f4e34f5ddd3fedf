# A moving group (6.5.3, figure 6.8): the side-by-side pair of group_pair.yaml walking at
# 0.1 m/s at -135 degrees in the world frame while the chair joins it from case I's start.
name: group_moving
dt: 0.05
duration: 80.0
task: group_joining
mode: autonomous
world:
  corridor: {width: 30.0, length: 40.0}
  groups:
    - members: [[19.5, 0.0, 1.5707963], [20.5, 0.0, 1.5707963]]
      velocity: [-0.0707107, -0.0707107]
robot:
  start: [23.0, 5.0, -2.5]
