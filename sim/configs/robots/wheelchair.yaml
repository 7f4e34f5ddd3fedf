# The default wheelchair (ARCHITECTURE.md "Conventions"): the camera of 4.1.5, a 1.2 x 0.7 m
# footprint with the axle 0.35 m from the rear, and typical powered-wheelchair limits (the
# thesis gives none).
limits: {v: [-0.3, 1.0], omega: [-1.0, 1.0], dv: 0.6, domega: 2.0}   # m/s, rad/s, m/s^2, rad/s^2
footprint: {length: 1.2, width: 0.7, axle_from_rear: 0.35}
cameras:
  corridor: ../cameras/corridor_4_1_5.yaml
  door_right: ../cameras/door_right_3_4_1.yaml
  door_left: ../cameras/door_left_3_4_1.yaml
laser: ../sensors/laser.yaml   # the group sensor of 7.3.2
