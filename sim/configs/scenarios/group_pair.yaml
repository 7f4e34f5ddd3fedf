# Joining a two-person side-by-side group (6.5.2, case I of figure 6.6): the two people stand
# 1 m apart at (19.5, 0) and (20.5, 0), both facing +y; the meeting point is across the O-space
# from them, facing them. A wide open hall (a 30 m wide "corridor") keeps the walls out of the
# way. `--mode qp` puts the law under the social constraints; controller.group_joining.law
# selects the default orbit law, the corrected (6.13) (stack) or the printed one (printed).
name: group_pair
dt: 0.05
duration: 80.0
task: group_joining
mode: autonomous
world:
  corridor: {width: 30.0, length: 40.0}
  groups:
    - members: [[19.5, 0.0, 1.5707963], [20.5, 0.0, 1.5707963]]
robot:
  start: [23.0, 5.0, -2.5]
