"""Frames: rotations, the twist transform and sensor mounts (3.1)-(3.5), (6.1)-(6.3).

Robot frame F_r: x forward, y left, z up, origin at the axle midpoint. A camera frame F_c
(3.1): z along the optical axis, x to the right in the image, y down.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def wrap_angle(a):
    """Wrap an angle (or an array of them) to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def rot_z(a: float) -> Array:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(t: Array) -> Array:
    """[t]_x, so that skew(t) @ u == cross(t, u)."""
    return np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])


def twist_transform(R: Array, t: Array) -> Array:
    """W = [[R, [t]_x R], [0, R]] of (3.3) and (6.2): a twist in frame a -> frame b, where
    R = bRa and t = bta is the origin of a expressed in b."""
    W = np.zeros((6, 6))
    W[:3, :3] = R
    W[:3, 3:] = skew(t) @ R
    W[3:, 3:] = R
    return W


def mount_rotation(theta: float) -> Array:
    """cRr of (3.1) for a sensor yawed by theta; theta = 0 gives sRr of (6.3)."""
    s, c = np.sin(theta), np.cos(theta)
    return np.array([[s, -c, 0.0], [0.0, 0.0, -1.0], [c, s, 0.0]])


# robot Jacobian (6.7): u = (v, omega) -> twist (v, 0, 0, 0, 0, omega) in F_r, (3.2)
ROBOT_JACOBIAN = np.array([[1.0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]]).T
# the rows of a twist that a planar body moves along, (vx, vy, omega), and the unicycle's map
# from u to them: the default of every planar rate (a robot's own: qpctl.robots.planar_twist)
PLANAR_ROWS = [0, 1, 5]
UNICYCLE_PLANAR = ROBOT_JACOBIAN[PLANAR_ROWS]


@dataclass(frozen=True)
class Mount:
    """A sensor rigidly mounted on the robot: at (l, w) in F_r, height h above the floor,
    optical axis yawed by theta from x_r (3.1; 3.4.1). ``fov`` is the horizontal field of view."""

    l: float = 0.0
    w: float = 0.0
    h: float = 0.5
    theta: float = 0.0
    fov: float = np.deg2rad(100.0)

    @property
    def rotation(self) -> Array:
        return mount_rotation(self.theta)

    @cached_property
    def _twist(self) -> Array:
        # (a mount does not move on the robot: its twist matrix is computed once, not every tick)
        R = self.rotation
        return twist_transform(R, -R @ np.array([self.l, self.w, 0.0]))

    def twist_matrix(self) -> Array:
        """cWr of (3.3), with ctr = -cRr rtc and rtc = (l, w, 0)."""
        return self._twist.copy()

    def jacobian(self, twist: Array = ROBOT_JACOBIAN) -> Array:
        """6 x m map from u to the sensor twist, cWr rJr (6.7): ``twist`` is the robot's rJr
        (6 x m, u -> its body twist; the unicycle's (v, omega) by default)."""
        return self._twist @ twist

    def velocity(self, v: float, omega: float) -> tuple[float, float, float]:
        """(c_vx, c_vz, c_omega_y) of (3.5); the other components of (3.4) are zero."""
        s, c = np.sin(self.theta), np.cos(self.theta)
        vx = v * s - omega * (self.l * c + self.w * s)
        vz = v * c + omega * (self.l * s - self.w * c)
        return vx, vz, -omega

    def world_pose(self, pose: Array) -> Array:
        """Sensor (x, y, heading) in the world for a robot pose (x, y, theta)."""
        x, y, th = pose
        c, s = np.cos(th), np.sin(th)
        return np.array([x + self.l * c - self.w * s, y + self.l * s + self.w * c, wrap_angle(th + self.theta)])

    def with_errors(self, dl: float = 0.0, dw: float = 0.0, dh: float = 0.0, dtheta: float = 0.0) -> "Mount":
        """The same mount with calibration errors added (the controller's model of it)."""
        return replace(self, l=self.l + dl, w=self.w + dw, h=self.h + dh, theta=self.theta + dtheta)
