"""The largest social-space value over a footprint: how far a footprint pose reaches into a personal
or an interaction space (thesis 5.3.1-5.3.3), as a fraction of the space's peak.

Interaction space (``planners.social_costs.InteractionSpace``): an isotropic Gaussian about the
O-space centre, so its maximum over the footprint rectangle R is its value at the point of R nearest
the centre; exact.

Personal space (``planners.social_costs.PersonalSpace``): with the hard front/rear split (blend
b = 0) the model is, in the person's frame, one axis-aligned Gaussian per quadrant (front or rear
sigma_x, left or right sigma_y). Over the convex R, each quadrant Gaussian G_k peaks at R's point
nearest the person in G_k's scaled metric (x / sigma_x, y / sigma_y): its Mahalanobis-nearest point.
If that point lies in quadrant k it is the maximum of f over R's part in that quadrant; otherwise
that part's maximum lies on the quadrant's edge, a half-axis, where neighbouring Gaussians agree
and f decreases away from the person: at the point of R's chord on the axis nearest the person.
So f's maximum over R is attained at one of at most six candidates (four Mahalanobis-nearest
points, two axis-chord points), and ``personal_space_maximum`` evaluates the model itself
(``PersonalSpace.local_values``) there: exact for b = 0, and for b > 0 within 2 max |f_b - f_0|
of the blended model's maximum, at most 0.8 % of the peak with the defaults (b = 0.1 m,
rear sigma 0.38 m: |f_b - f_0| <= (1 - tanh(|x| / b)) x^2 / (4 sigma_rear^2) <= 0.004).
A person inside R gives 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.social_costs.interaction_space import InteractionSpace
from planners.social_costs.personal_space import PersonalSpace
from qpctl.robots import Footprint

from .walls import footprint_box, to_box_frame

Array = NDArray[np.float64]


def box_distance(local: Array, half: Array) -> Array:
    """Distance (...) from points in the box frame (..., 2) to the box of half extents ``half``; 0 inside."""
    gap = np.maximum(np.abs(local) - half, 0.0)
    return np.hypot(gap[..., 0], gap[..., 1])


def world_points(poses: Array, local: Array) -> Array:
    """Robot-frame points (K, 2) at each pose (N, 3) -> (N, K, 2) world points."""
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0:1] + c * local[:, 0] - s * local[:, 1]
    y = poses[:, 1:2] + s * local[:, 0] + c * local[:, 1]
    return np.stack([x, y], axis=-1)


def corners_in_person_frames(footprint: Footprint, poses: Array, person_poses: Array) -> Array:
    """The footprint's corners at each pose (N, 3) in each person's frame (N, P, 3) ->
    (N, P, 4, 2), counter-clockwise."""
    corners = world_points(poses, footprint.corners()[::-1])  # corners() runs clockwise
    rel = corners[:, None, :, :] - person_poses[..., None, :2]
    c, s = np.cos(person_poses[..., 2])[..., None], np.sin(person_poses[..., 2])[..., None]
    return np.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1]], axis=-1)


def nearest_in_metric(corners: Array, sx: Array, sy: Array) -> Array:
    """The point (..., 2) of each convex quadrilateral ``corners`` (..., 4, 2) nearest the origin in
    the metric (x / sx, y / sy), in unscaled coordinates (the origin's own position if inside)."""
    ax, ay = corners[..., 0] / sx[..., None], corners[..., 1] / sy[..., None]  # (..., 4), scaled
    bx, by = np.roll(ax, -1, axis=-1), np.roll(ay, -1, axis=-1)
    ex, ey = bx - ax, by - ay
    t = np.clip(-(ax * ex + ay * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
    cx, cy = ax + t * ex, ay + t * ey
    best = np.argmin(cx * cx + cy * cy, axis=-1)[..., None]
    near_x = np.take_along_axis(cx, best, axis=-1)[..., 0] * sx
    near_y = np.take_along_axis(cy, best, axis=-1)[..., 0] * sy
    inside = np.all(ex * ay - ey * ax <= 0, axis=-1)  # the origin left of every edge
    return np.stack([np.where(inside, 0.0, near_x), np.where(inside, 0.0, near_y)], axis=-1)


def axis_chord_point(corners: Array, axis: int) -> tuple[Array, NDArray[np.bool_]]:
    """The point (..., 2) of each convex quadrilateral (..., 4, 2) on the line {coordinate ``axis``
    = 0} nearest the origin, and whether the line meets the quadrilateral."""
    a, b = corners, np.roll(corners, -1, axis=-2)
    ua, ub = a[..., axis], b[..., axis]
    other = 1 - axis
    crosses = (ua <= 0) & (ub >= 0) | (ua >= 0) & (ub <= 0)
    den = np.where(ua != ub, ua - ub, 1.0)
    w = np.where(ua != ub, a[..., other] + (b[..., other] - a[..., other]) * ua / den, a[..., other])
    w = np.where(crosses, w, np.nan)
    meets = np.any(crosses, axis=-1)
    lo = np.nanmin(np.where(meets[..., None], w, 0.0), axis=-1)
    hi = np.nanmax(np.where(meets[..., None], w, 0.0), axis=-1)
    value = np.where(lo > 0, lo, np.where(hi < 0, hi, 0.0))
    point = np.zeros(corners.shape[:-2] + (2,))
    point[..., other] = value
    return point, meets


def personal_space_maximum(footprint: Footprint, poses: ArrayLike, person_poses: ArrayLike, speeds: ArrayLike,
                           personal: PersonalSpace) -> Array:
    """max over the footprint R of f_j / A (module docstring), (N, P), for the footprint at
    ``poses`` (N, 3) and people at ``person_poses`` (N, P, 3) ``[x, y, heading]`` walking at
    ``speeds`` (N, P)."""
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    pp = np.asarray(person_poses, dtype=float).reshape(q.shape[0], -1, 3)
    v = np.asarray(speeds, dtype=float).reshape(pp.shape[:2])
    corners = corners_in_person_frames(footprint, q, pp)
    sxf, sxr, syl, syr = personal.sigmas(v)
    # every candidate is a point of R, so each value is attained; one outside its quadrant is merely
    # not needed for the maximum
    cands = [nearest_in_metric(corners, sx, sy) for sx, sy in ((sxf, syl), (sxf, syr), (sxr, syl), (sxr, syr))]
    valid = [np.ones(v.shape, dtype=bool)] * 4
    for axis in (0, 1):
        p, meets = axis_chord_point(corners, axis)
        cands.append(p)
        valid.append(meets)
    points = np.stack(cands, axis=-2)  # (N, P, 6, 2)
    values = personal.local_values(points, v[..., None]) / personal.amplitude
    best = np.max(np.where(np.stack(valid, axis=-1), values, 0.0), axis=-1)
    _, half = footprint_box(footprint)
    inside = box_distance(to_box_frame(footprint, q, pp[..., :2]), half) <= 0
    return np.clip(np.where(inside, 1.0, best), 0.0, 1.0)


def interaction_space_maximum(footprint: Footprint, poses: ArrayLike, centres: ArrayLike, radii: ArrayLike,
                              interaction: InteractionSpace) -> Array:
    """max over the footprint R of g_g / A, (N, G), for O-space ``centres`` (N, G, 2) with boundary
    ``radii`` (G,): g at R's point nearest the centre (module docstring)."""
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    cen = np.asarray(centres, dtype=float).reshape(q.shape[0], -1, 2)
    rad = np.asarray(radii, dtype=float).reshape(-1)
    _, half = footprint_box(footprint)
    dist = box_distance(to_box_frame(footprint, q, cen), half)  # (N, G)
    out = np.zeros(dist.shape)
    for g in range(cen.shape[1]):
        offsets = np.column_stack([dist[:, g], np.zeros(q.shape[0])])  # a point at that distance
        out[:, g] = interaction.values(offsets, np.zeros((1, 2)), rad[g : g + 1])[0] / interaction.amplitude
    return np.clip(out, 0.0, 1.0)
