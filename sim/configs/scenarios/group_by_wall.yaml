# Joining the side-by-side pair where it stands facing a wall 3.25 m away (a poster, as in the
# SALSA poster session): the meeting point lies between the pair and the wall, and the chair,
# starting to the right of the group, swings toward the wall on the way. The orbit law knows
# nothing of walls: in the autonomous mode the chair touches it. `--mode qp` (here the default)
# adds barrier rows on the laser's returns from the walls, remembered by odometry once they
# leave its 240-degree view, which keeps the footprint off the wall without stopping the join.
name: group_by_wall
dt: 0.05
duration: 80.0
task: group_joining
mode: qp
world:
  corridor: {width: 6.5, length: 40.0}
  groups:
    - members: [[19.5, 0.0, 1.5707963], [20.5, 0.0, 1.5707963]]
robot:
  start: [24.0, 0.0, 2.5]
