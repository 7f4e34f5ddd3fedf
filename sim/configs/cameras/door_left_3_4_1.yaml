# Camera 3 of 3.1: the left-armrest mirror image of camera 2 (3.4.1), for doors on the left wall.
width: 808
height: 480
fx: 339.0
fy: 339.0
cx: 404.0
cy: 240.0
dist: [0.0, 0.0, 0.0, 0.0, 0.0]
l: 0.0
w: 0.32
h: 0.5
theta: 0.88
