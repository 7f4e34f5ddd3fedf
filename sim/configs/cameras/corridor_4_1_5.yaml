# Front camera of 4.1.5: Raspberry Pi module, 85 deg field of view, on the left handle,
# coarsely calibrated h = 0.8 m, w = 0.32 m, l = 0.4 m; 808 x 480 pixels (3.4.1 / 4.1.5).
width: 808
height: 480
fx: 440.9        # 404 / tan(42.5 deg): the 85 deg horizontal field of view
fy: 440.9
cx: 404.0
cy: 240.0
dist: [0.0, 0.0, 0.0, 0.0, 0.0]   # images are rectified before feature extraction (3.4.1)
l: 0.4
w: 0.32
h: 0.8
theta: 0.0
