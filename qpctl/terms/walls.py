"""Barriers on the walls, d_dot >= -gamma (d - d_safe): from the corridor features (each footprint
corner's clearance to two unbroken lines) or from the laser's returns (the walls as they are, a
door's opening and its frame included; the one barrier on returns, for every task that has a
laser)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import WallClearance, nearest_obstacles, wall_clearance, wall_clearance_at
from ..features.corridor import CorridorFeatures, usable
from ..frames import UNICYCLE_PLANAR, Mount
from ..robots import Footprint
from ..task import barrier_constraint
from .base import SAFETY, Rows

Array = NDArray[np.float64]


def wall_rows(wc: WallClearance, d_safe: float, gamma: float) -> Rows:
    return Rows(barrier_constraint("walls", wc.d, wc.grad, d_safe, gamma), SAFETY, wc.smallest)


def walls_at_pose(pose: Array, footprint: Footprint, width: float, d_safe: float, gamma: float) -> Rows:
    """From the pose (0, y, theta) in the corridor frame, remembered by odometry while the
    features are lost (:class:`qpctl.memory.corridor_pose.CorridorPose`): the walls never fade."""
    return wall_rows(wall_clearance_at(*pose[1:], footprint, width), d_safe, gamma)


def walls_seen(f: CorridorFeatures | None, mount: Mount, footprint: Footprint, width: float, d_safe: float,
               gamma: float, planar: Array = UNICYCLE_PLANAR) -> Rows:
    """From this tick's features; no rows when they are not usable (``planar``: the robot's
    map from u to its body twist)."""
    if not usable(f):
        return Rows(None, SAFETY)
    return wall_rows(wall_clearance(f, mount, footprint, width, planar), d_safe, gamma)


def walls_scanned(points: Array, footprint: Footprint, reach: float, d_safe: float, gamma: float,
                  planar: Array = UNICYCLE_PLANAR, distances: Array | None = None, name: str = "walls") -> Rows:
    """From the laser's returns, seen or remembered (:class:`qpctl.memory.laser.LaserMemory`),
    within ``reach`` of the footprint, the nearest in each sector of bearing
    (:func:`qpctl.clearance.nearest_obstacles`). The features' walls have no doors: a barrier on
    them holds the chair at a door's wall line, where the returns leave the opening free.
    ``distances``: the points' footprint distances when the memory has them this tick; ``name``
    the task's (group joining calls the returns its obstacles)."""
    _, near = nearest_obstacles(footprint, points, reach, planar=planar, distances=distances)
    if not near.d.size:
        return Rows(None, SAFETY)
    return Rows(barrier_constraint(name, near.d, near.grad, d_safe, gamma), SAFETY, float(np.min(near.d)))
