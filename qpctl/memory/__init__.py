"""Task memories: what the chair perceived before and still needs, carried by odometry (the
command sent over the last tick) on every tick, safe stops included. One module each:
:mod:`.doorposts`, :mod:`.laser`, :mod:`.corridor_pose`; :mod:`.odometry` the motion they share."""
