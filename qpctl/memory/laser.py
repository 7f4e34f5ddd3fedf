"""The laser's obstacle returns (walls) in F_r, seen or remembered once out of its view."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import footprint_distance
from ..frames import Mount, wrap_angle
from ..robots import Footprint
from .odometry import Motion

Array = NDArray[np.float64]

# m: the remembered points out of view keep one per cell of this side. The cell's diagonal (2.8 cm)
# is below the wall barrier's d_safe (ControllerConfig.wall_safe, 5 cm), so the end of a wall out
# of view (a door's frame beside the chair) stays under the barrier: with 5 cm cells the chair's
# rear corner reached the frame (tests/test_navigation_walls.py)
OBSTACLE_CELL = 0.02
# m: remembered points this near the footprint stay, in view or not, until they are farther. A
# laser gives no return off a surface it grazes: a door's frame seen edge-on by a laser passing
# through the doorway vanishes from the scan just as the chair's side comes alongside it (the
# chair then drove into the frame, scripts/eval_doors.py); a real laser also misses glass and
# black surfaces. Farther points are the scan's to replace: the chair has time to see them again.
NEAR_KEEP = 0.3


class LaserMemory:
    """The laser has a blind rear sector, which the chair's back swings into when it turns in
    place beside a wall. Within the field of view the scan replaces the memory, except within
    ``NEAR_KEEP`` of the footprint; out of it, the memory stays while within ``reach`` of the
    footprint. A tick without a scan (``obstacles`` None: the laser is slower than the control
    loop) leaves the memory as it is; a scan without returns clears the view beyond
    ``NEAR_KEEP``."""

    def __init__(self, laser: Mount, footprint: Footprint, reach: float) -> None:
        self.laser, self.footprint, self.reach = laser, footprint, reach
        self.points = np.zeros((0, 2))
        self.distances: Array | None = None  # the points' footprint distances, until the chair moves
        self.scanned = False  # a scan has arrived: the points are what the laser says, even none

    @property
    def empty(self) -> bool:
        return not len(self.points)

    def carry(self, motion: Motion) -> None:
        self.points = motion.to_new_frame(self.points)
        self.distances = None

    def see(self, obs) -> None:
        if obs.obstacles is None:
            return
        self.scanned = True
        laser, old = self.laser, self.points
        bearing = wrap_angle(np.arctan2(old[:, 1] - laser.w, old[:, 0] - laser.l) - laser.theta)
        d_old = footprint_distance(self.footprint, old)
        kept = (np.abs(bearing) > laser.fov / 2) | (d_old <= NEAR_KEEP)
        old, d_old = old[kept], d_old[kept]
        # out of view (or near), one point per cell is memory enough and bounds it whatever the chair
        # does: the one remembered longest (first in the memory), so that it moves on with
        # the chair's motion instead of being replaced, tick after tick, by the point that has
        # just left the view; thinned apart from the scan, whose points leave the view next tick
        cells = np.floor(old / OBSTACLE_CELL).astype(np.int64)
        # one integer per cell (the points lie within metres: |cell| < 2^31), far faster than rows
        _, first = np.unique(cells[:, 0] * 2**32 + cells[:, 1], return_index=True)
        scan = np.asarray(obs.obstacles, dtype=float).reshape(-1, 2)
        first = np.sort(first)
        points = np.vstack([old[first], scan])
        d = np.concatenate([d_old[first], footprint_distance(self.footprint, scan)])
        within = d <= self.reach
        self.points, self.distances = points[within], d[within]
