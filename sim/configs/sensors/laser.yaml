# The group sensor of 7.3.2: a Hokuyo URG-04LX laser scanner at the front of the chair, in the
# sensor frame of (6.3) (z_s forward, x_s right). The thesis names the device; the field of view,
# range and scan rate are the URG-04LX's datasheet values. Its place on the chair is not given:
# it sits at the front, on the chair's axis (ours).
l: 0.8          # m ahead of the axle (the footprint's front is 0.85 m ahead) (ours)
w: 0.0          # m, on the chair's axis (ours)
h: 0.35         # m above the floor, at leg height for the leg tracker of 7.3.2 (ours)
theta: 0.0      # rad, looking forward (6.3)
fov_deg: 240.0  # URG-04LX: 240 degrees (7.3.2); k1 = fov / 120 = 2 in (6.15)'s footnote
range: 5.6      # m, URG-04LX maximum range
rate: 10.0      # Hz, URG-04LX scan rate (the simulator samples it every control tick)
