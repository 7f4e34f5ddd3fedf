"""Planar distances between the robot's footprint (a convex polygon) and walls or points."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def footprint_world(pose: Array, corners: Array) -> Array:
    """Footprint corners (robot frame) placed at pose (x, y, theta)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    return corners @ R.T + pose[:2]


def point_segment_distance(p: Array, a: Array, b: Array) -> Array:
    """Distance from points p (n, 2) to the segment [a, b]."""
    ab = b - a
    den = float(ab @ ab)
    t = np.zeros(len(p)) if den == 0 else np.clip((p - a) @ ab / den, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _inside(poly: Array, p: Array) -> Array:
    """Points p (n, 2) inside the convex polygon (corners counter-clockwise or clockwise)."""
    if len(poly) < 3 or abs(_area(poly)) < 1e-12:
        return np.zeros(len(p), dtype=bool)
    edges = np.roll(poly, -1, axis=0) - poly
    rel = p[:, None, :] - poly[None, :, :]
    cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)


def _area(poly: Array) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _segments_cross(a: Array, b: Array, c: Array, d: Array) -> bool:
    def orient(p, q, r):
        return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    return orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0


def polygon_segment_distance(poly: Array, a: Array, b: Array) -> float:
    """Distance between a convex polygon and a segment; 0 when they intersect."""
    if np.any(_inside(poly, np.array([a, b]))):
        return 0.0
    n = len(poly)
    edges = [(poly[i], poly[(i + 1) % n]) for i in range(n)]
    if any(_segments_cross(p, q, a, b) for p, q in edges):
        return 0.0
    d = float(np.min(point_segment_distance(poly, a, b)))
    for p, q in edges:
        d = min(d, float(np.min(point_segment_distance(np.array([a, b]), p, q))))
    return d


def polygon_point_distance(poly: Array, p: Array) -> float:
    """Distance between a convex polygon and a point; 0 inside."""
    if _inside(poly, p[None, :])[0]:
        return 0.0
    n = len(poly)
    return float(min(point_segment_distance(p[None, :], poly[i], poly[(i + 1) % n])[0] for i in range(n)))
