"""The laser's obstacle returns (walls) in F_r, seen or remembered once out of its view."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import disc_clearance
from ..frames import Mount, wrap_angle
from ..robots import Footprint
from .odometry import Motion

Array = NDArray[np.float64]

OBSTACLE_CELL = 0.05  # m: the remembered points out of view keep one per cell of this side


class LaserMemory:
    """The laser has a blind rear sector, which the chair's back swings into when it turns in
    place beside a wall. Within the field of view the scan replaces the memory; out of it, the
    memory stays while within ``reach`` of the footprint. A tick without a scan (``obstacles``
    None: the laser is slower than the control loop) leaves the memory as it is; a scan without
    returns clears the view."""

    def __init__(self, laser: Mount, footprint: Footprint, reach: float) -> None:
        self.laser, self.footprint, self.reach = laser, footprint, reach
        self.points = np.zeros((0, 2))

    @property
    def empty(self) -> bool:
        return not len(self.points)

    def carry(self, motion: Motion) -> None:
        self.points = motion.to_new_frame(self.points)

    def see(self, obs) -> None:
        if obs.obstacles is None:
            return
        laser, old = self.laser, self.points
        bearing = wrap_angle(np.arctan2(old[:, 1] - laser.w, old[:, 0] - laser.l) - laser.theta)
        old = old[np.abs(bearing) > laser.fov / 2]
        # out of view, one point per cell is memory enough and bounds it whatever the chair
        # does: the one remembered longest (first in the memory), so that it moves on with
        # the chair's motion instead of being replaced, tick after tick, by the point that has
        # just left the view; thinned apart from the scan, whose points leave the view next tick
        _, first = np.unique(np.floor(old / OBSTACLE_CELL), axis=0, return_index=True)
        points = np.vstack([old[np.sort(first)], np.asarray(obs.obstacles, dtype=float).reshape(-1, 2)])
        self.points = points[disc_clearance(self.footprint, points, 0.0).d <= self.reach]
