# Joining a three-person circular group (6.3): members on a 0.8 m circle about (20, 0) at 200,
# 270 and 340 degrees, facing its centre; the meeting point is the middle of the largest gap
# (at 90 degrees), facing the centre.
name: group_three
dt: 0.05
duration: 80.0
task: group_joining
mode: autonomous
world:
  corridor: {width: 30.0, length: 40.0}
  groups:
    - members: [[19.24823, -0.27362, 0.3490659], [20.0, -0.8, 1.5707963], [20.75177, -0.27362, 2.7925268]]
robot:
  start: [16.5, 4.0, 0.0]
