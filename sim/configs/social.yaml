# Social spaces (planners/social_costs) and F-formation geometry (qpctl/fformation.py), with the
# thesis section beside each value; "ours" marks values the thesis does not give.
level: 0.5                # a social-space boundary is where a model falls to this fraction of
                          # its peak (issue 4; ours)
personal_space:           # two blended Gaussians, wider in front (5.3.3, figure 5.6, after [RMSL11])
  front: 1.2              # m, front boundary at rest: Hall's personal distance (5.3.1)
  side: 0.45              # m, side boundary: Hall's intimate distance (5.3.1)
  rear: 0.45              # m, rear boundary: Hall's intimate distance (5.3.1); egg shape [Hay]
  speed_gain: 5.0         # s/m; front variance times (1 + k |v|): the ROS proxemic layer's form and
                          # default factor (ours; the thesis gives no number)
  dominant: none          # none | left | right: the smaller side of [GLRFM08] (5.3.1)
  dominant_ratio: 0.8     # side reach on the dominant side, fraction of `side` (ours)
  blend: 0.1              # m, width of the front/rear blend; 0 is the hard split (ours)
  amplitude: 1.0          # peak value (ours: costs are normalised)
interaction_space:        # 2-D Gaussian on the O-space centre (5.3.2, figure 5.6)
  amplitude: 1.0          # peak value (ours)
  min_radius: 0.2         # m, smallest boundary radius, for tight vis-a-vis pairs (ours)
fformation:               # geometry of figure 6.1 (6.3), defined in qpctl/fformation.py
  stride: 0.7             # m, person to candidate O-space centre (GCFF's stride; ours)
  body_radius: 0.25       # m, a person's body disc (the collision metric's disc)
  clearance_margin: 0.1   # m the robot's front keeps from the O-space at the meeting point: the
                          # meeting point's clearance is the footprint's front overhang plus this (ours)
