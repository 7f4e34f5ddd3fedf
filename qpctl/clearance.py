"""Footprint clearances and their rates in u: to the corridor walls, reconstructed from the
corridor features, and to discs (people, an O-space, a doorpost) given in the robot frame.

With the controller's model of the camera, the features give the pose relative to the centre
line (3.2.1): psi = atan(x_f) is the camera's heading, tan(theta_m) = -y_c / (h cos psi) its
lateral offset, and the robot pose follows from the mount. Each footprint corner then has a
distance to each wall and a rate that is linear in u, the rows of a distance constraint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .features.corridor import CorridorFeatures
from .frames import UNICYCLE_PLANAR, Mount
from .robots import Footprint

Array = NDArray[np.float64]


@dataclass(frozen=True)
class WallClearance:
    d: Array  # (8,): each corner's distance to the left wall, then to the right wall [m]
    grad: Array  # (8, m): d_dot = grad @ u

    @property
    def smallest(self) -> float:
        return float(np.min(self.d))


def pose_from_features(f: CorridorFeatures, mount: Mount) -> tuple[float, float]:
    """(y, theta) of the robot relative to the centre line, from (x_f, theta_m) and the model."""
    psi = float(np.arctan(f.x_f))
    y_cam = -mount.h * np.cos(psi) * np.tan(f.theta_m)
    th = psi - mount.theta
    return float(y_cam - (mount.l * np.sin(th) + mount.w * np.cos(th))), th


def wall_clearance(f: CorridorFeatures, mount: Mount, footprint: Footprint, width: float,
                   planar: Array = UNICYCLE_PLANAR) -> WallClearance:
    """Corner distances to both walls of a corridor of ``width`` and their rates in u
    (``planar``: u -> the body twist (vx, vy, omega), 3 x m)."""
    return wall_clearance_at(*pose_from_features(f, mount), footprint, width, planar)


def wall_clearance_at(y: float, th: float, footprint: Footprint, width: float,
                      planar: Array = UNICYCLE_PLANAR) -> WallClearance:
    """The same for the robot at lateral offset y and heading th from the centre line."""
    c = footprint.corners()
    cx, cy = c[:, 0], c[:, 1]
    th = float(th)  # (math on a float: numpy's ufuncs on a scalar cost a microsecond each, every tick)
    s, co = math.sin(th), math.cos(th)
    y_c = float(y) + cx * s + cy * co
    # a corner moves by (vx - omega cy, vy + omega cx) in F_r; its lateral part in the corridor:
    # y_corner_dot = vx sin(theta) + vy cos(theta) + omega (cx cos(theta) - cy sin(theta))
    n = len(c)
    rate = np.empty((n, 3))
    rate[:, 0], rate[:, 1], rate[:, 2] = s, co, cx * co - cy * s
    rate = rate @ planar
    d = np.empty(2 * n)
    d[:n], d[n:] = width / 2 - y_c, width / 2 + y_c
    grad = np.empty((2 * n, rate.shape[1]))
    grad[:n], grad[n:] = -rate, rate
    return WallClearance(d, grad)


@dataclass(frozen=True)
class DiscClearance:
    """Signed distance from the footprint to discs (people, the O-space) and its rate.

    ``d`` (n,): footprint-to-centre distance minus the disc radius (negative inside);
    d_dot = grad @ u + normal @ (disc velocity in the robot frame).
    """

    d: Array
    grad: Array  # (n, m)
    normal: Array  # (n, 2): unit vector from the nearest footprint point to the centre (robot frame)


def disc_clearance(footprint: Footprint, centres: ArrayLike, radii: ArrayLike,
                   planar: Array = UNICYCLE_PLANAR) -> DiscClearance:
    """Clearance of the footprint (a rectangle in the robot frame) to discs at ``centres`` (n, 2),
    robot frame; ``planar`` maps u to the body twist (vx, vy, omega).

    A centre c fixed in the world moves in F_r as c_dot = (-vx + omega c_y, -vy - omega c_x);
    with p the nearest footprint point and n = (c - p)/|c - p|, d_dot = n . c_dot (p is fixed
    in F_r and moves along its edge only tangentially, which does not change the distance to
    first order), so the gradient in the twist is (-n_x, -n_y, n_x c_y - n_y c_x): for the
    unicycle, (-n_x, n_x c_y - n_y c_x) in (v, omega).
    """
    x_lo, y_lo, x_hi, y_hi = footprint.bounds()  # an axis-aligned rectangle in F_r
    C = np.atleast_2d(np.asarray(centres, dtype=float)).reshape(-1, 2)
    # (column by column: numpy's reductions and broadcasts over a two-wide axis cost ten times
    # the arithmetic, on the laser's hundreds of points every tick)
    cx, cy = C[:, 0], C[:, 1]
    r = np.asarray(radii, dtype=float)
    if r.ndim:
        r = np.broadcast_to(r, (len(C),))
    px, py = np.minimum(np.maximum(cx, x_lo), x_hi), np.minimum(np.maximum(cy, y_lo), y_hi)
    inside = (cx > x_lo) & (cx < x_hi) & (cy > y_lo) & (cy < y_hi)
    # a centre inside the footprint: the nearest point is on the nearest side, the distance negated
    for k in np.flatnonzero(inside):
        x, y = float(cx[k]), float(cy[k])
        to_side = [x - x_lo, x_hi - x, y - y_lo, y_hi - y]
        axis, bound = divmod(to_side.index(min(to_side)), 2)  # (the first of equals, as argmin)
        px[k], py[k] = x, y
        (px, py)[axis][k] = ((x_lo, y_lo) if bound == 0 else (x_hi, y_hi))[axis]
    gx, gy = cx - px, cy - py
    dist = np.hypot(gx, gy)
    apart = dist > 0
    safe = np.where(apart, dist, 1.0)
    sign = np.where(inside, -1.0, 1.0)
    normal = np.empty((len(C), 2))
    normal[:, 0], normal[:, 1] = sign * np.where(apart, gx / safe, 1.0), sign * np.where(apart, gy / safe, 0.0)
    nx, ny = normal[:, 0], normal[:, 1]
    rate = np.empty((len(C), 3))
    rate[:, 0], rate[:, 1], rate[:, 2] = -nx, -ny, nx * cy - ny * cx
    return DiscClearance(sign * dist - r, rate @ planar, normal)


def footprint_distance(footprint: Footprint, points: ArrayLike) -> Array:
    """(n,) signed distance of ``points`` (n, 2, robot frame) to the footprint rectangle,
    negative inside: :func:`disc_clearance`'s d for discs of radius 0, without the rates (what a
    memory of hundreds of laser returns needs every tick)."""
    x_lo, y_lo, x_hi, y_hi = footprint.bounds()
    P = np.atleast_2d(np.asarray(points, dtype=float)).reshape(-1, 2)
    x, y = P[:, 0], P[:, 1]  # (column by column, as in disc_clearance)
    below_x, above_x, below_y, above_y = x - x_lo, x_hi - x, y - y_lo, y_hi - y
    out_x = np.maximum(np.maximum(-below_x, -above_x), 0.0)
    out_y = np.maximum(np.maximum(-below_y, -above_y), 0.0)
    depth = np.minimum(np.minimum(below_x, below_y), np.minimum(above_x, above_y))  # > 0 strictly inside
    return np.where(depth > 0, -depth, np.hypot(out_x, out_y))


def nearest_in_sectors(footprint: Footprint, points: ArrayLike, reach: float, sectors: int = 24,
                       distances: Array | None = None) -> Array:
    """The laser's obstacle points (n, 2) (robot frame) that a QP needs: those within ``reach``
    of the footprint, and of them the nearest in each of ``sectors`` equal sectors of bearing
    about the axle, nearest first. A wall gives hundreds of returns whose rows all say the same;
    one per sector keeps the level small and its rows apart. ``distances``: the points'
    :func:`footprint_distance`, when the caller has them."""
    P = np.atleast_2d(np.asarray(points, dtype=float)).reshape(-1, 2)
    d = footprint_distance(footprint, P) if distances is None else np.asarray(distances, dtype=float)
    near = np.flatnonzero(d <= reach)
    sector = np.floor((np.arctan2(P[near, 1], P[near, 0]) + np.pi) / (2 * np.pi) * sectors).astype(int) % sectors
    order = np.lexsort((d[near], sector))  # by sector, nearest first within each
    first = np.ones(order.size, dtype=bool)
    first[1:] = sector[order][1:] != sector[order][:-1]
    keep = near[order[first]]
    return P[keep[np.argsort(d[keep])]]


def nearest_obstacles(footprint: Footprint, points: ArrayLike, reach: float, sectors: int = 24,
                      planar: Array = UNICYCLE_PLANAR, distances: Array | None = None) -> tuple[Array, DiscClearance]:
    """:func:`nearest_in_sectors` and their clearances, for a barrier's rows."""
    P = nearest_in_sectors(footprint, points, reach, sectors, distances)
    return P, disc_clearance(footprint, P, 0.0, planar)
