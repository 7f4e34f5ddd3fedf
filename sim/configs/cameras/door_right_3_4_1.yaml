# Camera 2 of 3.4.1: right armrest, 100 deg field of view, l2 = 0, w2 = -0.32 m, h2 = 0.5 m,
# yawed by theta2 = -50 deg (-0.88 rad); 808 x 480 pixels.
width: 808
height: 480
fx: 339.0        # 404 / tan(50 deg)
fy: 339.0
cx: 404.0
cy: 240.0
dist: [0.0, 0.0, 0.0, 0.0, 0.0]
l: 0.0
w: -0.32
h: 0.5
theta: -0.88
