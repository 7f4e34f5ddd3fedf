"""Footprint clearance to the corridor walls, reconstructed from the corridor features.

With the controller's model of the camera, the features give the pose relative to the centre
line (3.2.1): psi = atan(x_f) is the camera's heading, tan(theta_m) = -y_c / (h cos psi) its
lateral offset, and the robot pose follows from the mount. Each footprint corner then has a
distance to each wall and a rate that is linear in u, the rows of a distance constraint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .features.corridor import CorridorFeatures
from .frames import Mount
from .robot import Footprint

Array = NDArray[np.float64]


@dataclass(frozen=True)
class WallClearance:
    d: Array  # (8,): each corner's distance to the left wall, then to the right wall [m]
    grad: Array  # (8, 2): d_dot = grad @ (v, omega)

    @property
    def smallest(self) -> float:
        return float(np.min(self.d))


def pose_from_features(f: CorridorFeatures, mount: Mount) -> tuple[float, float]:
    """(y, theta) of the robot relative to the centre line, from (x_f, theta_m) and the model."""
    psi = float(np.arctan(f.x_f))
    y_cam = -mount.h * np.cos(psi) * np.tan(f.theta_m)
    th = psi - mount.theta
    return float(y_cam - (mount.l * np.sin(th) + mount.w * np.cos(th))), th


def wall_clearance(f: CorridorFeatures, mount: Mount, footprint: Footprint, width: float) -> WallClearance:
    """Corner distances to both walls of a corridor of ``width`` and their rates in u."""
    y, th = pose_from_features(f, mount)
    c = footprint.corners()
    s, co = np.sin(th), np.cos(th)
    y_c = y + c[:, 0] * s + c[:, 1] * co
    # y_corner_dot = v sin(theta) + omega (cx cos(theta) - cy sin(theta))
    rate = np.column_stack([np.full(len(c), s), c[:, 0] * co - c[:, 1] * s])
    d = np.concatenate([width / 2 - y_c, width / 2 + y_c])
    return WallClearance(d, np.vstack([-rate, rate]))
