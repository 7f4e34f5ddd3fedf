"""Static obstacles as plane segments: walls, door frames and doorposts (thesis 5.3.3, Algorithm 1:
"assign costs to obstacles").

A segment is a row ``[x1, y1, x2, y2]`` in the world frame (the layout of ``sim.world.World.segments``);
a doorpost is a segment of zero length. Two exact, vectorised tests:

* ``nearest_on_segments``: the nearest point of every segment to every point (the wall term of the
  social-force prediction);
* ``footprint_hits``: whether the footprint rectangle at each pose meets any segment, by the
  separating-axis theorem. Two convex sets in the plane are disjoint iff their projections on one of
  the edge normals of either set are disjoint; for a rectangle and a segment those are the robot's x
  and y axes and the segment's normal, so three interval tests per pair decide exactly (touching
  counts as a hit). ``bench/riskrrt_static.py`` times it against python-fcl;
* ``segments_cross``: whether segments from one point meet any wall (lines of sight).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qpctl.robots import Footprint

Array = NDArray[np.float64]

_CHUNK = 16_384  # pose-segment pairs per block of footprint_hits


def as_segments(segments: ArrayLike) -> Array:
    """Segments as an (M, 4) float array ``[x1, y1, x2, y2]`` (M may be 0); raises on non-finite rows."""
    s = np.asarray(segments, dtype=float).reshape(-1, 4)
    if not np.all(np.isfinite(s)):
        raise ValueError("segments must be finite")
    return s


def nearest_on_segments(points: ArrayLike, segments: ArrayLike) -> tuple[Array, Array]:
    """Nearest point (P, M, 2) of each of M segments to each of P points, and the distances (P, M).

    The clamped projection q = a + clip((p - a).(b - a) / |b - a|^2, 0, 1) (b - a); a zero-length
    segment is its point.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    s = as_segments(segments)
    a, ab = s[:, :2], s[:, 2:] - s[:, :2]
    den = np.sum(ab * ab, axis=1)
    rel = p[:, None, :] - a[None, :, :]
    t = np.clip(np.sum(rel * ab, axis=-1) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    near = a + t[..., None] * ab
    return near, np.linalg.norm(p[:, None, :] - near, axis=-1)


def footprint_box(footprint: Footprint) -> tuple[Array, Array]:
    """Centre (2,) and half extents (2,) of the footprint rectangle in the robot frame."""
    c = footprint.corners()
    lo, hi = c.min(axis=0), c.max(axis=0)
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def to_box_frame(footprint: Footprint, poses: ArrayLike, points: ArrayLike) -> Array:
    """World points (..., K, 2) in the frame of the footprint's box centre at each pose (N, 3):
    returns (N, K, 2) (points (K, 2) shared by all poses) or (N, K, 2) for points (N, K, 2)."""
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    pts = np.asarray(points, dtype=float)
    pts = np.broadcast_to(pts, (q.shape[0],) + pts.shape[-2:]) if pts.ndim == 2 else pts
    centre, _ = footprint_box(footprint)
    c, s = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
    dx, dy = pts[..., 0] - q[:, 0:1], pts[..., 1] - q[:, 1:2]
    return np.stack([c * dx + s * dy - centre[0], -s * dx + c * dy - centre[1]], axis=-1)


def footprint_hits(footprint: Footprint, poses: ArrayLike, segments: ArrayLike) -> NDArray[np.bool_]:
    """(N,) whether the footprint at each pose ``[x, y, theta]`` (N, 3) meets any segment (M, 4),
    by the separating-axis test of the module docstring (exact; contact counts as a hit)."""
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    s = as_segments(segments)
    if s.shape[0] == 0 or q.shape[0] == 0:
        return np.zeros(q.shape[0], dtype=bool)
    rows = max(1, _CHUNK // s.shape[0])  # blocks of poses whose temporaries stay in cache
    return np.concatenate([_hits(footprint, q[k : k + rows], s) for k in range(0, q.shape[0], rows)])


def _hits(footprint: Footprint, q: Array, s: Array) -> NDArray[np.bool_]:
    """``footprint_hits`` on one block: projections on the three axes, as (N, 2) x (2, M) products."""
    centre, (hx, hy) = footprint_box(footprint)
    u = np.column_stack([np.cos(q[:, 2]), np.sin(q[:, 2])])  # the robot's x axis in the world
    v = np.column_stack([-u[:, 1], u[:, 0]])  # its y axis
    box = q[:, :2] + centre[0] * u + centre[1] * v  # the box centre in the world
    a, b = s[:, :2], s[:, 2:]
    n = np.column_stack([a[:, 1] - b[:, 1], b[:, 0] - a[:, 0]])  # the segments' normals (M, 2)
    hit = np.ones((q.shape[0], s.shape[0]), dtype=bool)
    for axis, h in ((u, hx), (v, hy)):
        ua, ub, uc = axis @ a.T, axis @ b.T, np.sum(axis * box, axis=1)[:, None]
        hit &= (np.maximum(ua, ub) >= uc - h) & (np.minimum(ua, ub) <= uc + h)
    reach = hx * np.abs(u @ n.T) + hy * np.abs(v @ n.T)
    hit &= np.abs(box @ n.T - np.sum(n * a, axis=1)) <= reach
    return np.any(hit, axis=1)


def segments_cross(origin: ArrayLike, ends: ArrayLike, segments: ArrayLike) -> NDArray[np.bool_]:
    """(N,) whether the segment from ``origin`` (2,) to each of ``ends`` (N, 2) meets any of
    ``segments`` (M, 4); touching counts. Orientation signs of the four endpoint triples, with
    the collinear case decided by overlap of the projections."""
    o = np.asarray(origin, dtype=float).reshape(2)
    e = np.asarray(ends, dtype=float).reshape(-1, 2)
    s = as_segments(segments)
    if s.shape[0] == 0 or e.shape[0] == 0:
        return np.zeros(e.shape[0], dtype=bool)
    a, b = s[None, :, :2], s[None, :, 2:]
    p, q = o[None, None, :], e[:, None, :]

    def orient(u, v, w):
        return np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))

    d1, d2 = orient(a, b, p), orient(a, b, q)
    d3, d4 = orient(p, q, a), orient(p, q, b)
    proper = (d1 * d2 <= 0) & (d3 * d4 <= 0)
    collinear = (d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0)
    # all four points on one line (a doorpost, a zero-length wall, included): the two segments
    # meet iff their bounding boxes overlap
    overlap = np.all(
        np.maximum(np.minimum(a, b), np.minimum(p, q)) <= np.minimum(np.maximum(a, b), np.maximum(p, q)), axis=-1
    )
    return np.any(np.where(collinear, overlap, proper), axis=1)
