"""Doorposts seen before and still near, in the robot frame F_r."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..features.doorpost import doorpost_points
from ..frames import Mount
from .odometry import Motion

Array = NDArray[np.float64]


class DoorpostMemory:
    """Each doorpost's foot in F_r, seen now or remembered, dropped beyond ``reach`` metres. A
    time limit would let a user who keeps pushing drive into a doorpost that has left the
    camera's view alongside the chair."""

    def __init__(self, mount: Mount, reach: float) -> None:
        self.mount, self.reach = mount, reach
        self.posts: dict[int, Array] = {}

    @property
    def empty(self) -> bool:
        return not self.posts

    def carry(self, motion: Motion) -> None:
        step, c, s = motion.step, np.cos(motion.step[2]), np.sin(motion.step[2])
        moved = {}
        for ident, p in self.posts.items():
            q = p - step[:2]
            q = np.array([c * q[0] + s * q[1], -s * q[0] + c * q[1]])
            if np.hypot(*q) <= self.reach:
                moved[ident] = q
        self.posts = moved

    def see(self, obs) -> None:
        for f in obs.doorposts:
            point = doorpost_points((f,), self.mount, 1)
            if len(point):
                self.posts[f.ident] = point[0]

    def points(self) -> Array:
        """The remembered doorposts, nearest first."""
        points = np.array(list(self.posts.values())).reshape(-1, 2)
        return points[np.argsort(np.hypot(points[:, 0], points[:, 1]))]
