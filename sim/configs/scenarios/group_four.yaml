# Joining a four-person circular group (6.3): members on a 0.8 m circle about (20, 0) at 180,
# 240, 300 and 0 degrees, facing its centre; the largest gap (0-180 degrees) puts the meeting
# point at 90 degrees, facing the centre.
name: group_four
dt: 0.05
duration: 80.0
task: group_joining
mode: autonomous
world:
  corridor: {width: 30.0, length: 40.0}
  groups:
    - members: [[19.2, 0.0, 0.0], [19.6, -0.69282, 1.0471976], [20.4, -0.69282, 2.0943951], [20.8, 0.0, 3.1415927]]
robot:
  start: [23.5, 3.5, 3.0]
