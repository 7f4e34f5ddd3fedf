"""Doorway passing (3.3): (3.30) as printed and corrected on the wheel-axis point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..activation import ramp
from ..checks import non_negative, positive
from ..features.doorpost import DoorpostFeature, desired_bearing
from ..frames import Mount
from .corridor import DENOMINATOR_FLOOR

Array = NDArray[np.float64]

# r cos(phi_d* - theta) of (3.28) is kept above this [m]: it vanishes where the tangent meets the circle
TANGENT_FLOOR = 0.05


@dataclass(frozen=True)
class DoorwayLawParams:
    """Parameters of (3.30): margin m, gain k, switch at r <= m + switch_offset (3.3.4).

    ``min_radius`` (corrected law only) is the smallest distance the reference point may keep
    from the doorpost on the circle: half the footprint's width plus a clearance. The thesis's
    m = 0.2 m is a camera margin; with the camera on the axle (3.3.4 case I) it would put a
    0.7 m wide chair across the doorpost.
    """

    m: float = 0.2
    k: float = 2.0
    switch_offset: float = 0.01
    min_radius: float = 0.0
    switch_band: float = 0.1

    def __post_init__(self) -> None:
        if not (positive(self.m, self.k, self.switch_band) and non_negative(self.switch_offset, self.min_radius)):
            raise ValueError("doorway_law: m, k and switch_band must be positive, switch_offset and min_radius >= 0")


def doorway_coefficients(phi: float, r: float, phi_star: float, theta: float, l: float, w: float, circular: bool):
    """A(r, phi_d) and B(r, phi_d) of (3.28) (tangential branch) and (3.29) (circular branch)."""
    if circular:
        a = phi - theta
        return np.sin(a) / r, (l * np.cos(a) - w * np.sin(a)) / r
    d = phi - phi_star
    c = r * np.cos(phi_star - theta)
    return np.sin(d) / c, (l * np.cos(d) - w * np.sin(d)) / c


@dataclass(frozen=True)
class DoorwayLawOutput:
    """(3.30) split as omega(v) = feedback + feedforward v, so a blend that scales the forward
    speed (4.13a) can ask for the rotation that matches the speed actually driven.
    ``omega_max`` saturates omega smoothly (tanh); infinite for the printed law."""

    feedback: float  # -k (phi_d - phi_d*) / (1 + B)
    feedforward: float  # -A / (1 + B)
    phi_star: float
    error: float
    circular: bool
    omega_max: float = np.inf
    branch: float = 0.0  # weight of the circular branch: 0 tangential, 1 circular

    def omega_at(self, v: float) -> float:
        w = self.feedback + self.feedforward * v
        if np.isfinite(self.omega_max):
            return float(self.omega_max * np.tanh(w / self.omega_max))
        return float(w)


def doorway_passing_printed(
    f: DoorpostFeature, mount: Mount, params: DoorwayLawParams, circular: bool
) -> DoorwayLawOutput:
    """(3.30) as printed: omega = (-k (phi_d - phi_d*) - A v*) / (1 + B), right-hand camera.

    ``circular`` is the branch latch: it turns on when r <= m + switch_offset and stays on. The
    only change from the print is that a vanishing 1 + B is floored (sign kept) so the output
    stays finite; everything else, including the failure with l != 0, is the thesis's.
    """
    circular = circular or f.r <= params.m + params.switch_offset
    phi_star = desired_bearing(f.r, params.m, mount.theta, circular)
    A, B = doorway_coefficients(f.phi_d, max(f.r, 1e-6), phi_star, mount.theta, mount.l, mount.w, circular)
    den = 1.0 + B
    den = den if abs(den) >= 1e-6 else np.copysign(1e-6, den)
    err = f.phi_d - phi_star
    return DoorwayLawOutput(float(-params.k * err / den), float(-A / den), phi_star, float(err), circular,
                            branch=float(circular))


def to_axle_point(f: DoorpostFeature, mount: Mount) -> tuple[DoorpostFeature, Mount]:
    """Re-express a doorpost seen by ``mount`` as seen from a virtual camera on the wheel axis
    at (0, w) with the same yaw: the circular branch keeps r constant only when l = 0 (on it
    dr/dt = l omega), so the corrected law servos this point instead of the optical centre."""
    bearing = mount.theta - f.phi_d
    px = mount.l + f.r * np.cos(bearing)
    py = mount.w + f.r * np.sin(bearing)
    virtual = Mount(l=0.0, w=mount.w, h=mount.h, theta=mount.theta, fov=mount.fov)
    q_bearing = float(np.arctan2(py - mount.w, px))
    r = float(np.hypot(px, py - mount.w))
    phi = float(np.arctan2(np.sin(mount.theta - q_bearing), np.cos(mount.theta - q_bearing)))
    return DoorpostFeature(phi_d=phi, r=r, valid=f.valid, confidence=f.confidence, ident=f.ident), virtual


def _branch(g: DoorpostFeature, m_t: float, th: float, w: float, circular: bool) -> tuple[float, float, float]:
    """phi_d*, A and B of the corrected law on one branch, for the axle point (l = 0)."""
    r = max(g.r, 1e-6)
    phi_star = desired_bearing(r, m_t, th, circular)
    if circular:
        A, B = doorway_coefficients(g.phi_d, r, phi_star, th, 0.0, w, True)
        return phi_star, A, B
    d = g.phi_d - phi_star
    c = max(r * np.cos(phi_star - th), TANGENT_FLOOR)
    return phi_star, np.sin(d) / c, -w * np.sin(d) / c


def doorway_passing(
    f: DoorpostFeature, mount: Mount, params: DoorwayLawParams, circular: bool, omega_max: float = 1.0
) -> DoorwayLawOutput:
    """Corrected doorway passing: (3.30) on the wheel-axis point of :func:`to_axle_point`.

    Further corrections: the margin m_t is raised to ``min_radius + w`` when the footprint needs
    more room than m. The printed phi_d* jumps by pi/2 - arcsin(m / m_s) (0.31 rad for
    m = 0.2 m) at the switch radius m_s = m_t + switch_offset, and the line-to-circle path has
    a jump of curvature there, so the two branches are blended with a half-cosine weight over
    r in [m_s, m_s + switch_band]: the weight is 1 at m_s, where the circular latch closes
    (the tangent aims at m_t < m_s, so a straight approach does reach m_s); the denominator
    r cos(phi_d* - theta) of (3.28), which vanishes at the switch, and 1 + B, which can cross
    zero when the doorpost is on the far side, are floored; omega saturates smoothly at
    ``omega_max``.

    A left-hand mount (theta > 0) is handled by mirroring the problem onto the right-hand one
    of the thesis (phi, w, theta negated), which turns the sign of omega.
    """
    mirror = mount.theta > 0 or (mount.theta == 0 and mount.w > 0)
    if mirror:
        f = DoorpostFeature(-f.phi_d, f.r, f.valid, f.confidence, f.ident)
        mount = Mount(l=mount.l, w=-mount.w, h=mount.h, theta=-mount.theta, fov=mount.fov)
    g, virtual = to_axle_point(f, mount)
    th, w = virtual.theta, virtual.w
    m_t = max(params.m, params.min_radius + w)
    m_s = m_t + params.switch_offset
    circular = circular or g.r <= m_s
    s = 1.0 if circular else float(ramp(g.r, m_s + params.switch_band, m_s))
    parts = [(_branch(g, m_t, th, w, False), 1.0 - s), (_branch(g, m_t, th, w, True), s)]
    feedback = feedforward = phi_star = 0.0
    for (p_star, A, B), weight in parts:
        if weight == 0.0:
            continue
        den = max(1.0 + B, DENOMINATOR_FLOOR)
        feedback += weight * -params.k * (g.phi_d - p_star) / den
        feedforward += weight * -A / den
        phi_star += weight * p_star
    sign = -1.0 if mirror else 1.0
    err = float(g.phi_d - phi_star)
    return DoorwayLawOutput(sign * float(feedback), sign * float(feedforward), sign * phi_star, sign * err,
                            circular, omega_max, s)
