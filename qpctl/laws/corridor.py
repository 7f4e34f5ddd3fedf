"""Corridor following (3.2): (3.14) as printed and the corrected law on one composite feature."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..checks import positive
from ..features.corridor import CorridorFeatures, corridor_jacobian
from ..frames import Mount

Array = NDArray[np.float64]

# a law's denominator (this one's, and 1 + B of (3.30)) is kept this far from 0, so omega stays bounded
DENOMINATOR_FLOOR = 0.2


def corridor_following_printed(
    f: CorridorFeatures, mount: Mount, v_star: float, lam: float, theta_m_star: float = 0.0
) -> float:
    """omega of (3.14): omega = -J_omega^+ (lambda e + J_v v*), e = (x_f, theta_m - theta_m*).

    One rotational DOF regulates two features in the least-squares sense, so the law has a line
    of equilibria where J_omega^T (lambda e + J_v v*) = 0 with e != 0 (see the tests).
    A vanishing point at infinity (x_f -> inf) gives omega -> 0, the limit of the formula.
    """
    J = corridor_jacobian(f, mount)
    e = np.array([f.x_f, f.theta_m - theta_m_star])
    j_w, j_v = J[:, 1], J[:, 0]
    norm2 = float(j_w @ j_w)
    if not np.isfinite(norm2) or norm2 < 1e-12:
        return 0.0
    return float(-(j_w @ (lam * e + j_v * v_star)) / norm2)


@dataclass(frozen=True)
class CorridorLawGains:
    """Gains of the corrected corridor law: ``lam`` on the composite error, ``k_theta`` maps the
    theta_m error to a desired vanishing point, saturated at ``x_f_max`` (keeps it in view)."""

    lam: float = 1.0
    k_theta: float = 1.5
    x_f_max: float = 0.5

    def __post_init__(self) -> None:
        if not positive(self.lam, self.k_theta, self.x_f_max):
            raise ValueError("corridor_law: lam, k_theta and x_f_max must be positive")


def desired_vanishing_point(theta_m: float, theta_m_star: float, gains: CorridorLawGains) -> tuple[float, float]:
    """x_f*(theta_m) = s tanh(k (theta_m - theta_m*) / s) and its derivative d x_f*/d theta_m.

    A camera left of its target line has theta_m < theta_m* (tan theta_m = -y / (h cos psi)),
    so x_f* < 0 turns it right, toward the line.
    """
    s = gains.x_f_max
    t = np.tanh(gains.k_theta * (theta_m - theta_m_star) / s)
    return float(s * t), float(gains.k_theta * (1.0 - t * t))


def corridor_following(
    f: CorridorFeatures, mount: Mount, v_star: float, theta_m_star: float, gains: CorridorLawGains = CorridorLawGains(),
    jacobian: Array | None = None,
) -> float:
    """Corrected corridor following: one composite task for one DOF.

    e = x_f - x_f*(theta_m) with x_f* from :func:`desired_vanishing_point`, so
    e_dot = (J_xf - x_f*' J_theta_m) u, and omega = -(lambda e + J_e,v v*) / J_e,omega as in
    (3.14) with a scalar task. Its only equilibrium with omega = 0 is x_f = 0 and
    theta_m = theta_m*, which removes the line of equilibria of the printed law. ``jacobian``:
    J of (3.12) for (f, mount) when the caller has it already (the qp tick computes it once).
    """
    J = corridor_jacobian(f, mount) if jacobian is None else jacobian
    xf_star, slope = desired_vanishing_point(f.theta_m, theta_m_star, gains)
    row = J[0] - slope * J[1]
    e = f.x_f - xf_star
    den = row[1]
    if not np.isfinite(den):
        return 0.0
    den = den if abs(den) >= DENOMINATOR_FLOOR else np.copysign(DENOMINATOR_FLOOR, den)
    return float(-(gains.lam * e + row[0] * v_star) / den)
