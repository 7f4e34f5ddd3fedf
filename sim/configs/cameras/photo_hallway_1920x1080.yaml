# The hallway photos of ../shared/data/corridor/ (1920 x 1080, no calibration published): a
# handheld camera held level at 1.4 m is assumed. fx is not measured: of fx in {1100, 1300,
# 1478, 1700} px, 1700 (a 59 deg horizontal field of view) is the one with which the
# Manhattan vanishing-point search (which relies on fx through orthogonality) finds the
# corridor in all three photos. Only the image geometry (vanishing point, boundaries, median
# line) is meaningful for these photos; r and the width scale with the assumed h.
width: 1920
height: 1080
fx: 1700.0
fy: 1700.0
cx: 959.5
cy: 539.5
dist: [0.0, 0.0, 0.0, 0.0, 0.0]
l: 0.0
w: 0.0
h: 1.4
theta: 0.0
