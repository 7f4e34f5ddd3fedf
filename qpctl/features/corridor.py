"""Corridor-following features: vanishing point x_f and median-line angle theta_m (3.6)-(3.13).

Conventions. Camera frame (3.1): z along the optical axis, x to the right in the image, y down;
the floor is the plane Y = h. A straight image line is written in the normal form
x cos(theta) + y sin(theta) = rho of (3.6), with theta taken in (-pi/2, pi/2]. The features are
s = (x_f, theta_m); the robot input is u = (v, omega).

Discrepancies with the printed thesis (each confirmed numerically in
``tests/test_features_corridor.py``):

* (3.10): the first entry of the theta_m row is ``lambda cos(theta_m)`` (Espiau et al. 1992),
  not ``lambda_theta_m``.
* (3.12)-(3.13) follow from the printed (3.10) and inherit its error: (3.12) misses a
  cos(theta_m) factor on ``l cos(theta_1)`` and on ``w sin(theta_1)``, (3.13) on
  ``sin(theta_1)``. With theta_1 = 0 the corrected form is (4.2), which the thesis prints right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..frames import ROBOT_JACOBIAN, Mount

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CorridorFeatures:
    """The corridor features s = (x_f, theta_m) of 3.2.1.

    Attributes
    ----------
    x_f, y_f : float
        Image coordinates of the vanishing point of the corridor direction (y_f = 0 for a
        camera whose optical axis is parallel to the floor).
    theta_m : float
        Angle of the normal of the image of the corridor median line, (3.6)-(3.7).
    valid : bool
        False when the corridor is not seen; the values are then placeholders.
    confidence : float
        Detector confidence in [0, 1].
    """

    x_f: float
    theta_m: float
    y_f: float = 0.0
    valid: bool = True
    confidence: float = 1.0

    @property
    def rho_m(self) -> float:
        """rho_m = x_f cos(theta_m) + y_f sin(theta_m) (3.6): the median line passes through
        the vanishing point because the median and the walls are parallel in the world."""
        return float(self.x_f * np.cos(self.theta_m) + self.y_f * np.sin(self.theta_m))

    def as_array(self) -> Array:
        """The feature vector s = (x_f, theta_m)."""
        return np.array([self.x_f, self.theta_m], dtype=float)

    @classmethod
    def not_seen(cls) -> "CorridorFeatures":
        """A not-seen corridor: valid=False, zero confidence, finite (0.0) placeholders so that
        no NaN propagates into a controller that forgets to check ``valid``."""
        return cls(x_f=0.0, theta_m=0.0, y_f=0.0, valid=False, confidence=0.0)


X_F_AT_INFINITY = 1e3  # a vanishing point this far out is at infinity: the chair faces a wall (3.2.3)


def usable(f: CorridorFeatures | None) -> bool:
    """The one test of whether corridor features can be servoed and turned into wall distances:
    seen, finite, and a vanishing point not at infinity."""
    return (f is not None and f.valid and math.isfinite(f.x_f) and math.isfinite(f.theta_m)
            and math.isfinite(f.y_f) and abs(f.x_f) < X_F_AT_INFINITY)


def not_seen() -> CorridorFeatures:
    """Shorthand for :meth:`CorridorFeatures.not_seen`."""
    return CorridorFeatures.not_seen()


def theta_m_from_boundaries(theta_l: float, theta_r: float) -> float:
    """theta_m = arctan((tan theta_l + tan theta_r) / 2), (3.7).

    Holds because the median lies midway between the two wall/floor boundaries on the floor
    plane and, for floor lines parallel to the corridor, tan(theta) is affine in their lateral
    offset (see ``sim.sensors.boundary_angles``).
    """
    return float(np.arctan((np.tan(theta_l) + np.tan(theta_r)) / 2.0))


def corridor_width(theta_l: float, theta_r: float, h: float, x_f: float) -> float:
    """Corridor width from the two wall/floor boundary angles.

    For a floor line at lateral world offset y_L, tan(theta) = (y_L - y_cam) / (h cos psi), so
    W = h cos(psi) |tan theta_l - tan theta_r| with cos(psi) = 1 / sqrt(1 + x_f^2) (x_f = tan psi).

    Notes
    -----
    Section 4.1.5 writes W_cor ~ h (tan theta_l + tan theta_r). That form measures each boundary
    angle positive towards its own wall (theta_r of the opposite sign to ours, where both use the
    one normal-form convention of (3.6)), and drops the cos(psi) factor, i.e. it is exact only
    when the camera looks along the corridor (x_f = 0).
    """
    return float(h * abs(np.tan(theta_l) - np.tan(theta_r)) / np.sqrt(1.0 + x_f**2))


def _lambda_theta(theta_m: float, h: float) -> float:
    """lambda_theta_m = (A sin theta - B cos theta) / D for the floor plane Y - h = 0, i.e.
    A = C = 0, B = 1, D = -h: lambda = cos(theta_m) / h, (3.11)."""
    return float(np.cos(theta_m) / h)


def corridor_interaction_matrix(f: CorridorFeatures, h: float) -> Array:
    """2 x 6 interaction matrix L_s of s = (x_f, theta_m), (3.10) corrected.

    Row x_f: a point at infinity (1/Z = 0), [0, 0, 0, x y, -1 - x^2, y].
    Row theta_m: the line row of Espiau et al. (1992),
    [lambda cos theta, lambda sin theta, -lambda rho, -rho cos theta, -rho sin theta, -1];
    the thesis prints ``lambda_theta_m`` for the first entry, dropping cos(theta_m).
    Returns zeros for a not-seen corridor (an unseen feature carries no information).
    """
    if not f.valid:
        return np.zeros((2, 6))
    th, rho, x, y = f.theta_m, f.rho_m, f.x_f, f.y_f
    lam = _lambda_theta(th, h)
    c, s = np.cos(th), np.sin(th)
    return np.array(
        [
            [0.0, 0.0, 0.0, x * y, -1.0 - x**2, y],
            [lam * c, lam * s, -lam * rho, -rho * c, -rho * s, -1.0],
        ]
    )


def corridor_interaction_matrix_printed(f: CorridorFeatures, h: float) -> Array:
    """(3.10) exactly as printed (first entry of the theta_m row ``lambda_theta_m``), kept only
    to document the misprint; do not control with it."""
    L = corridor_interaction_matrix(f, h)
    if f.valid:
        L[1, 0] = _lambda_theta(f.theta_m, h)
    return L


def corridor_jacobian(f: CorridorFeatures, mount: Mount, twist: Array = ROBOT_JACOBIAN) -> Array:
    """J_s (2 x m) with ds/dt = J_s u: rows (x_f, theta_m), columns u ((v, omega) by default).

    J_s = L_s cWr rJr, the corrected (3.10) times the camera twist of (3.3)-(3.5), rJr the
    robot's ``twist`` map (:meth:`qpctl.robots.RobotModel.twist`).
    """
    return corridor_interaction_matrix(f, mount.h) @ mount.jacobian(twist)


def corridor_jacobian_closed_form(f: CorridorFeatures, mount: Mount) -> Array:
    """Closed form of :func:`corridor_jacobian`: the corrected (3.12)-(3.13).

    With lambda = cos(theta_m)/h, c1 = cos(theta_1), s1 = sin(theta_1):

    * x_f row: [0, 1 + x_f^2] (only the camera's yaw rate -omega moves a point at infinity);
    * J_v(theta_m) = lambda (cos(theta_m) s1 - rho_m c1);
    * J_omega(theta_m) = lambda (c1 (w rho_m - l cos theta_m) - s1 (w cos theta_m + l rho_m))
      + rho_m sin(theta_m).

    The printed (3.12) reads ``l`` for ``l cos theta_m`` and ``w`` for ``w cos theta_m``; the
    printed (3.13) reads ``sin theta_1`` for ``cos(theta_m) sin theta_1``. For theta_1 = 0 this
    is (4.2). Zeros for a not-seen corridor, as :func:`corridor_interaction_matrix`.
    """
    if not f.valid:
        return np.zeros((2, 2))
    th, rho = f.theta_m, f.rho_m
    lam = _lambda_theta(th, mount.h)
    ct = np.cos(th)
    c1, s1 = np.cos(mount.theta), np.sin(mount.theta)
    l, w = mount.l, mount.w
    j_v = lam * (ct * s1 - rho * c1)
    j_w = lam * (c1 * (w * rho - l * ct) - s1 * (w * ct + l * rho)) + rho * np.sin(th)
    # x_f row as (3.10)'s point-at-infinity row: the camera yaw rate is -omega, and y_f enters
    # only through omega_x, omega_z, which a planar robot does not produce.
    return np.array([[0.0, 1.0 + f.x_f**2], [j_v, j_w]])


def corridor_jacobian_printed(f: CorridorFeatures, mount: Mount) -> Array:
    """(3.12)-(3.13) exactly as printed, for comparison only (wrong when theta_m != 0 and
    l != 0, w sin(theta_1) != 0 or sin(theta_1) != 0)."""
    if not f.valid:
        return np.zeros((2, 2))
    th, rho = f.theta_m, f.rho_m
    lam = _lambda_theta(th, mount.h)
    c1, s1 = np.cos(mount.theta), np.sin(mount.theta)
    l, w = mount.l, mount.w
    j_v = lam * (s1 - rho * c1)
    j_w = lam * (c1 * (w * rho - l) - s1 * (w + l * rho)) + rho * np.sin(th)
    return np.array([[0.0, 1.0 + f.x_f**2], [j_v, j_w]])


def desired_theta_m(mount: Mount) -> float:
    """theta_m* that centres the robot's reference point (not the camera), 3.2.3's caveat.

    On the centre line with heading 0 the camera sits at lateral offset w and looks along
    psi = theta_1, so tan(theta_m) = -w / (h cos theta_1): theta_m* = -arctan(w / h) for
    theta_1 = 0. (The thesis's Case II uses a hand-tuned -0.3 rad for w = h = 0.5 m, where this
    gives -pi/4.)
    """
    return float(np.arctan(-mount.w / (mount.h * np.cos(mount.theta))))


def desired_x_f(mount: Mount) -> float:
    """x_f* = tan(theta_1): the vanishing point when the robot heads along the corridor (the
    thesis's x_f* = 0 assumes theta_1 = 0)."""
    return float(np.tan(mount.theta))
