"""The probability mass of a 2-D Gaussian inside a convex polygon, exactly, via Owen's T function;
and the footprint grown by a person's radius as such a polygon.

Mass of a polygon. Whiten the Gaussian, xi = L^-1 (x - mu) with L L^T = Sigma, so that xi is a
standard normal and the polygon stays a polygon (an affine image). Integrating the standard density
radially about the origin, the mass of a region bounded by a closed curve C is

    P = w - (1 / 2 pi) oint_C exp(-|xi|^2 / 2) d theta,                                  (1)

with w the winding number of C about the origin (1 inside, 0 outside) and theta the polar angle of
the boundary point. On an edge from A to B, with unit direction e, signed offset c = A x e
(|c| = d, the distance of the origin to the edge's line) and abscissae s = xi . e,
d theta = c ds / (d^2 + s^2), and the change of variable s = d x gives

    (1 / 2 pi) int_edge exp(-|xi|^2 / 2) d theta = sign(c) [T(d, s_B / d) - T(d, s_A / d)],      (2)

where T(h, a) = (1 / 2 pi) int_0^a exp(-h^2 (1 + x^2) / 2) / (1 + x^2) dx is Owen's T function
(Owen 1956; ``scipy.special.owens_t``, accurate to about 1e-16). So (1) is a sum of closed forms:
no quadrature, no sampling, exact for any covariance. A zero or singular covariance is regularised
as Sigma + eps^2 I with eps = 1 nm (``JITTER``), far below any position error that matters here;
it only keeps L invertible. The origin on an edge's line (c = 0) is taken as just inside it.

The grown footprint. A person (a disc of radius r) collides with the footprint (a rectangle) iff
the person's centre lies in the rectangle grown by r, the rounded rectangle R + B(r). ``grown_footprint``
gives the polygon circumscribing it whose edges are tangent to the rounded corners at normal angles
j pi / (2k), j = 0 .. 4k - 1 (k = ``arc_segments`` per corner): for k = 1 the rectangle grown by r in
both axes, for k = 2 an octagon, and so on. It contains R + B(r) and lies within
r (sec(pi / 4k) - 1) of it (2.1 cm for r = 0.25 m and k = 2, 4.9 mm for k = 4), so the probability
it gives is slightly conservative, never below the rounded shape's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import owens_t

from qpctl.robots import Footprint

Array = NDArray[np.float64]

JITTER = 1e-9  # m: the covariance is regularised as Sigma + JITTER^2 I (module docstring)
_ON_LINE = 1e-12  # whitened distance below which the origin counts as on an edge's line


def grown_footprint(footprint: Footprint, radius: float, arc_segments: int = 2) -> Array:
    """The convex polygon (4 k, 2), counter-clockwise in the robot frame, circumscribing the
    footprint rectangle grown by ``radius`` (module docstring), k = ``arc_segments`` >= 1.

    Corner q of the rectangle (q = 0 front-left... in counter-clockwise order from (+x, +y)) carries
    k vertices c_q + r / cos(D / 2) (cos phi, sin phi) at phi = q pi / 2 + (j + 1/2) D, D = pi / 2k:
    the intersections of consecutive tangent lines of the rounded corner.
    """
    if arc_segments < 1 or not radius >= 0:
        raise ValueError("grown footprint: arc_segments >= 1 and radius >= 0")
    c = footprint.corners()
    lo, hi = c.min(axis=0), c.max(axis=0)
    corners = np.array([[hi[0], hi[1]], [lo[0], hi[1]], [lo[0], lo[1]], [hi[0], lo[1]]])
    step = 0.5 * np.pi / arc_segments
    q = np.repeat(np.arange(4), arc_segments)
    phi = q * 0.5 * np.pi + (np.tile(np.arange(arc_segments), 4) + 0.5) * step
    reach = radius / np.cos(0.5 * step)
    return corners[q] + reach * np.stack([np.cos(phi), np.sin(phi)], axis=-1)


def regularised_cholesky(covariances: ArrayLike) -> tuple[Array, Array, Array]:
    """Entries (a, b, c) of the lower-triangular L = [[a, 0], [b, c]] with L L^T = Sigma + eps^2 I
    for covariances (..., 2, 2) (symmetrised; an indefinite input is clipped to stay finite)."""
    s = np.asarray(covariances, dtype=float)
    s00 = np.maximum(s[..., 0, 0], 0.0) + JITTER**2
    s11 = np.maximum(s[..., 1, 1], 0.0) + JITTER**2
    s01 = 0.5 * (s[..., 0, 1] + s[..., 1, 0])
    a = np.sqrt(s00)
    b = s01 / a
    c = np.sqrt(np.maximum(s11 - b * b, JITTER**4 / s00))
    return a, b, c


def gaussian_polygon_mass(means: ArrayLike, covariances: ArrayLike, polygons: ArrayLike) -> Array:
    """P(X in polygon) for X ~ N(mean, Sigma), by (1)-(2) of the module docstring.

    ``means`` (..., 2), ``covariances`` (..., 2, 2) and ``polygons`` (..., K, 2) (convex,
    counter-clockwise; zero-length edges allowed) broadcast over the leading axes. Returns values
    in [0, 1], finite for every finite input.
    """
    mu = np.asarray(means, dtype=float)
    poly = np.asarray(polygons, dtype=float)
    a, b, c = regularised_cholesky(covariances)
    # xi = L^-1 (x - mu): xi_0 = x_0 / a, xi_1 = (x_1 - b xi_0) / c, vertex by vertex (..., K)
    ax = (poly[..., 0] - mu[..., 0, None]) / a[..., None]
    ay = (poly[..., 1] - mu[..., 1, None] - b[..., None] * ax) / c[..., None]
    bx, by = np.roll(ax, -1, axis=-1), np.roll(ay, -1, axis=-1)
    ex, ey = bx - ax, by - ay
    length = np.hypot(ex, ey)
    scale = 1.0 / np.where(length > 0, length, 1.0)
    ex, ey = ex * scale, ey * scale
    cross = ax * ey - ay * ex  # c = A x e, >= 0 when the origin is on the left
    sign = np.where(cross >= 0, 1.0, -1.0)
    d = np.maximum(np.abs(cross), _ON_LINE)
    s_a, s_b = ax * ex + ay * ey, bx * ex + by * ey
    terms = np.where(length > 0, sign * (owens_t(d, s_b / d) - owens_t(d, s_a / d)), 0.0)
    inside = np.all(cross >= 0, axis=-1)
    return np.clip(inside - np.sum(terms, axis=-1), 0.0, 1.0)
