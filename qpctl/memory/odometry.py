"""The motion over the last tick, in the frame of the robot at its start."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Motion:
    """``step``: the pose (x, y, theta) after the tick in the frame before it; ``u``, ``dt``:
    the command and the period that produced it; ``robot``: its kinematics."""

    step: Array
    u: Array
    dt: float
    robot: object

    @staticmethod
    def of(robot, u: Array, dt: float) -> "Motion":
        return Motion(robot.integrate(np.zeros(3), u, dt), u, dt, robot)

    def to_new_frame(self, points: Array) -> Array:
        """Points (n, 2) of the old robot frame expressed in the new one."""
        c, s = np.cos(self.step[2]), np.sin(self.step[2])
        return (points - self.step[:2]) @ np.array([[c, -s], [s, c]])
