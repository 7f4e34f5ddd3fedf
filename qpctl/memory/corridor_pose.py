"""The robot's pose (0, y, theta) in the corridor frame, from the features when seen and carried
by odometry when not (the camera faces a wall), so that the walls stay a constraint."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import pose_from_features
from ..features.corridor import usable
from ..frames import Mount
from .odometry import Motion

Array = NDArray[np.float64]


class CorridorPose:
    def __init__(self, mount: Mount) -> None:
        self.mount = mount
        self.pose: Array | None = None

    @property
    def empty(self) -> bool:
        return self.pose is None

    def carry(self, motion: Motion) -> None:
        if self.pose is not None:
            self.pose = motion.robot.integrate(self.pose, motion.u, motion.dt)

    def see(self, obs) -> None:
        if usable(obs.corridor):
            self.pose = np.array([0.0, *pose_from_features(obs.corridor, self.mount)])
