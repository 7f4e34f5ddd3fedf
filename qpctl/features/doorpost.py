"""Doorway-passing feature: polar coordinates (phi_d, r) of the doorpost foot D (3.15)-(3.29).

D = (x_d, h, z_d) in the camera frame (3.1) (x right, y down, z optical axis; floor Y = h).
phi_d = atan2(x_d, z_d) is positive to the right of the optical axis, so the bearing of D in
the robot frame (x forward, y left) is mount.theta - phi_d. The robot input is u = (v, omega).

(3.23), (3.24)-(3.25) and (A.11) as printed agree with finite differences of the true
geometry (``tests/test_features_doorpost.py``), as do (3.27)-(3.29).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..frames import UNICYCLE_PLANAR, Mount

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DoorpostFeature:
    """The doorpost feature of 3.3.2.

    Attributes
    ----------
    phi_d : float
        Angle of D from the optical axis, positive to the right (3.15b).
    r : float
        Horizontal distance from the optical centre to D (3.15a).
    valid : bool
        False when the doorpost is not seen; the values are then placeholders.
    confidence : float
        Detector/tracker confidence in [0, 1].
    ident : int
        Track identifier of the doorpost.
    predicted : bool
        True when not measured in this frame but predicted from an earlier estimate and the
        robot's odometry (``perception.doorposts.DoorpostTracker``).
    """

    phi_d: float
    r: float
    valid: bool = True
    confidence: float = 1.0
    ident: int = 0
    predicted: bool = False

    def as_array(self) -> Array:
        """(phi_d, r)."""
        return np.array([self.phi_d, self.r], dtype=float)

    @classmethod
    def not_seen(cls, ident: int = 0) -> "DoorpostFeature":
        """A not-seen doorpost: valid=False, zero confidence, finite (0.0) placeholders. The
        Jacobians below return zeros for it, so the placeholder r = 0 is never divided by."""
        return cls(phi_d=0.0, r=0.0, valid=False, confidence=0.0, ident=ident)


def doorpost_from_image(x_p: float, y_p: float, h: float, ident: int = 0) -> DoorpostFeature:
    """(phi_d, r) from the image point P = (x_P, y_P) = (x_d/z_d, h/z_d) of the doorpost foot.

    phi_d = arctan(x_P) (3.16) and r = h / (y_P cos phi_d) (3.17), since z_d = h / y_P and
    z_d = r cos(phi_d). A floor point in front of the camera has y_P > 0; anything else (at or
    above the horizon) cannot be the foot of a doorpost and is reported not seen.
    """
    if not y_p > 0.0:
        return DoorpostFeature.not_seen(ident)
    phi = float(np.arctan(x_p))
    return DoorpostFeature(phi_d=phi, r=float(h / (y_p * np.cos(phi))), ident=ident)


def _r_row(phi: float, mount: Mount, planar: Array = UNICYCLE_PLANAR) -> Array:
    """dr/du, (A.11): in the body twist (vx, vy, omega) it is
    [-cos a, sin a, l sin a + w cos a] with a = phi_d - theta_2, times ``planar`` (u -> twist)."""
    a = phi - mount.theta
    s, c = np.sin(a), np.cos(a)
    return np.array([-c, s, mount.l * s + mount.w * c]) @ planar


def doorpost_jacobian(f: DoorpostFeature, mount: Mount, planar: Array = UNICYCLE_PLANAR) -> Array:
    """2 x m Jacobian: rows (phi_d, r), columns u ((v, omega) by default; ``planar`` maps u to
    the body twist (vx, vy, omega), :func:`qpctl.robots.planar_twist`).

    With a = phi_d - theta_2 (theta_2 = mount.theta), for the unicycle:

    * phi_d_dot = omega + (1/r)[sin(a) v + (l cos a - w sin a) omega], (3.23) / (A.7);
    * r_dot = -cos(a) v + (l sin a + w cos a) omega, (A.11).

    Both follow from x_dot = -v - omega x x (A.2) with the camera twist (3.5); a sideways body
    velocity vy adds cos(a) vy / r and sin(a) vy. Zeros for a not-seen doorpost or r <= 0 (no
    information, and no division by the placeholder r).
    """
    if not f.valid or f.r <= 0.0:
        return np.zeros((2, planar.shape[1]))
    a = f.phi_d - mount.theta
    l, w = mount.l, mount.w
    s, c = np.sin(a), np.cos(a)
    phi_row = np.array([s / f.r, c / f.r, 1.0 + (l * c - w * s) / f.r]) @ planar
    return np.vstack([phi_row, _r_row(f.phi_d, mount, planar)])


def desired_bearing(r: float, m: float, theta: float, circular: bool = False) -> float:
    """phi_d* of (3.18)-(3.19): theta + arcsin(m/r) when r > m (a path tangent to the circle of
    radius m about D), theta + pi/2 when r <= m or on the circular branch (circling D). The one
    definition: the printed and the corrected doorway laws (qpctl.laws) use it.

    ``theta`` is the camera yaw theta_2. m/r is clipped to 1 so that rounding as r -> m+ cannot
    push arcsin out of its domain; the two branches meet continuously at r = m.
    """
    if circular or r <= m:
        return float(theta + np.pi / 2)
    return float(theta + np.arcsin(min(m / r, 1.0)))


def desired_bearing_rate_row(f: DoorpostFeature, mount: Mount, m: float, planar: Array = UNICYCLE_PLANAR) -> Array:
    """1 x m row d(phi_d*)/du, columns u ((v, omega) by default), of (3.24)-(3.26).

    r > m: d/dt arcsin(m/r) = -m r_dot / (r sqrt(r^2 - m^2)) (3.24), with r_dot of (A.11); this
    equals the printed (3.25) since m/r = sin(phi_d* - theta_2) and
    sqrt(r^2 - m^2)/r = cos(phi_d* - theta_2). r <= m: zero (3.26).

    The row grows like 1/sqrt(r - m) as r -> m+; the thesis switches branches at r = m + 0.01 m
    for that reason, a choice left to the controller. Zeros for a not-seen doorpost.
    """
    if not f.valid or f.r <= m:
        return np.zeros((1, planar.shape[1]))
    r = f.r
    gain = -m / (r * np.sqrt(r * r - m * m))
    return (gain * _r_row(f.phi_d, mount, planar)).reshape(1, -1)


def doorpost_points(posts: tuple[DoorpostFeature, ...], mount: Mount, limit: int) -> Array:
    """The ``limit`` nearest doorpost feet in the robot frame: at r from the camera (l, w),
    bearing theta_2 - phi_d (phi_d is positive to the right of the optical axis, (3.15)-(3.17))."""
    seen = sorted((f for f in posts if f.valid and f.r > 0 and np.isfinite(f.r) and np.isfinite(f.phi_d)),
                  key=lambda f: f.r)[:limit]
    if not seen:
        return np.zeros((0, 2))
    b = np.array([mount.theta - f.phi_d for f in seen])
    r = np.array([f.r for f in seen])
    return np.column_stack([mount.l + r * np.cos(b), mount.w + r * np.sin(b)])
