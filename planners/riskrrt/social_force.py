"""The social-force model of pedestrian motion (Helbing and Molnar 1995, [HM95] of the thesis, 5.3.1),
used to predict how people move around walls and each other (5.3.3: "predict moving obstacles and
humans at time t ... t + Nt").

Per unit mass, person i with velocity v_i, desired velocity v0_i (the velocity seen when the
prediction starts: people keep their intent) and radius r_i feels

    a_i = (v0_i - v_i) / tau                                                   driving term, [HM95]
        + sum_j w_ij (V0 / sigma) exp(-(b_ij - r_i - r_j) / sigma) grad_d b_ij   other people
        + sum_W (U0 / R) exp(-(d_iW - r_i) / R) n_iW                           walls and door frames

People repel through the elliptical specification II of Johansson, Helbing and Shukla (2007):
with d = x_i - x_j and y = (v_j - v_i) Delta t the relative displacement over the look-ahead
Delta t, 2 b = sqrt((|d| + |d - y|)^2 - |y|^2) and grad_d b = (|d| + |d - y|) / (4 b) (d / |d| +
(d - y) / |d - y|): the potential is an ellipse stretched along the relative motion, so people
start to side-step before they meet. As in the circular specification of Helbing, Farkas and
Vicsek (2000), b is measured from the bodies (b - r_i - r_j). Walls repel as in [HM95], from the
nearest point of each segment W (d_iW its distance, n_iW the unit vector from it). Strengths and
ranges are [HM95]'s (V0 = 2.1 m^2/s^2, sigma = 0.3 m, U0 = 10 m^2/s^2, R = 0.2 m); Delta t = 0.4 s
is ours ([HM95]'s 2 s makes b vanish, and the force blow up, for anyone on a collision course
within 2 s, metres away); and [HM95]'s field of view: w_ij = 1 when j lies within ``view_angle`` of
i's walking direction, ``out_of_view`` (c = 0.5) otherwise. Members of one group (same
``member_of`` >= 0) do not repel each other: they move as their group does. Speeds are capped at
``max_speed_ratio`` |v0_i| ([HM95]: 1.3), so a person standing still stays where they are unless
pushed bodily.

Integration: semi-implicit Euler with sub-steps short enough that nobody moves more than half the
smallest radius per sub-step. After each sub-step, bodies are kept apart (ours, not [HM95]):
overlapping people are moved apart equally along n_ij, a move across a segment is undone, and anyone
closer than r_i to a segment is put back at r_i along n_iW and loses the velocity component into
it. So nobody is ever predicted inside or through a wall (a person who starts closer than r_i to
one is put back at r_i on their own side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .walls import as_segments, nearest_on_segments

Array = NDArray[np.float64]

_STANDING = 1e-3  # m/s: below this a person's walking direction is their body heading
_B_FLOOR = 1e-3  # m: the smallest semi-minor axis used in grad b (b -> 0 on a collision course)


@dataclass(frozen=True)
class SocialForce:
    """Parameters of the social-force prediction (module docstring; defaults from [HM95])."""

    tau: float = 0.5  # s, relaxation time of the driving term
    people_strength: float = 2.1  # V0 [m^2/s^2]
    people_range: float = 0.3  # sigma [m]
    lookahead: float = 0.4  # Delta t [s] of the elliptical specification
    wall_strength: float = 10.0  # U0 [m^2/s^2]
    wall_range: float = 0.2  # R [m]
    view_angle: float = float(np.deg2rad(100.0))  # half the field of view (2 phi = 200 deg)
    out_of_view: float = 0.5  # c, the weight of people behind
    max_speed_ratio: float = 1.3  # v_max = 1.3 |v0|
    max_step: float = 0.05  # s, the longest integration sub-step
    contact_iterations: int = 3  # passes of the people/wall separation per sub-step

    def __post_init__(self) -> None:
        positive = (self.tau, self.people_range, self.wall_range, self.max_step, self.lookahead)
        if not all(p > 0 for p in positive) or self.contact_iterations < 1:
            raise ValueError("social force: tau, ranges and max_step must be positive, contact_iterations >= 1")
        if not (self.people_strength >= 0 and self.wall_strength >= 0 and self.max_speed_ratio >= 1):
            raise ValueError("social force: strengths must be >= 0 and max_speed_ratio >= 1")
        if not (0 < self.view_angle <= np.pi and 0 <= self.out_of_view <= 1):
            raise ValueError("social force: view_angle in (0, pi], out_of_view in [0, 1]")


def walking_directions(velocities: Array, headings: Array) -> Array:
    """Unit walking directions (P, 2): along the velocity, or the body heading when standing."""
    speed = np.linalg.norm(velocities, axis=1)
    body = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    return np.where(speed[:, None] > _STANDING, velocities / np.maximum(speed, _STANDING)[:, None], body)


def people_repulsion(force: SocialForce, positions: Array, velocities: Array, directions: Array, radii: Array,
                     member_of: NDArray[np.int64]) -> Array:
    """Sum over j of w_ij (V0 / sigma) exp(-(b_ij - r_i - r_j) / sigma) grad b_ij, (P, 2), the
    elliptical specification II (module docstring); grad b is taken with b >= 1 mm."""
    d = positions[:, None, :] - positions[None, :, :]  # from j to i
    y = (velocities[None, :, :] - velocities[:, None, :]) * force.lookahead
    nd, ndy, ny = (np.linalg.norm(x, axis=-1) for x in (d, d - y, y))
    b = 0.5 * np.sqrt(np.maximum((nd + ndy) ** 2 - ny**2, 0.0))
    unit_d = d / np.where(nd > 0, nd, 1.0)[..., None]
    unit_dy = (d - y) / np.where(ndy > 0, ndy, 1.0)[..., None]
    grad = ((nd + ndy) / (4.0 * np.maximum(b, _B_FLOOR)))[..., None] * (unit_d + unit_dy)
    gap = b - (radii[:, None] + radii[None, :])
    magnitude = force.people_strength / force.people_range * np.exp(-gap / force.people_range)
    seen = np.sum(directions[:, None, :] * -unit_d, axis=-1) >= np.cos(force.view_angle)
    weight = np.where(seen, 1.0, force.out_of_view)
    same_group = (member_of[:, None] == member_of[None, :]) & (member_of[:, None] >= 0)
    keep = (nd > 0) & ~same_group
    return np.sum(np.where(keep, magnitude * weight, 0.0)[..., None] * grad, axis=1)


def wall_repulsion(force: SocialForce, positions: Array, radii: Array, segments: Array) -> Array:
    """Sum over segments of (U0 / R) exp(-(d_iW - r_i) / R) n_iW, (P, 2)."""
    if segments.shape[0] == 0:
        return np.zeros_like(positions)
    near, dist = nearest_on_segments(positions, segments)
    n = (positions[:, None, :] - near) / np.where(dist > 0, dist, 1.0)[..., None]
    magnitude = force.wall_strength / force.wall_range * np.exp(-(dist - radii[:, None]) / force.wall_range)
    return np.sum(magnitude[..., None] * n, axis=1)


def accelerations(force: SocialForce, positions: Array, velocities: Array, desired: Array, headings: Array,
                  radii: Array, member_of: NDArray[np.int64], segments: Array) -> Array:
    """a_i of the module docstring, (P, 2)."""
    directions = walking_directions(velocities, headings)
    return ((desired - velocities) / force.tau
            + people_repulsion(force, positions, velocities, directions, radii, member_of)
            + wall_repulsion(force, positions, radii, segments))


def separate_people(positions: Array, radii: Array) -> Array:
    """Positions with every overlapping pair moved apart equally along n_ij until they touch
    (the same array when nobody overlaps)."""
    rel = positions[:, None, :] - positions[None, :, :]
    dist = np.linalg.norm(rel, axis=-1)
    overlap = np.maximum(radii[:, None] + radii[None, :] - dist, 0.0)
    np.fill_diagonal(overlap, 0.0)
    if not overlap.any():
        return positions
    n = rel / np.where(dist > 0, dist, 1.0)[..., None]
    return positions + 0.5 * np.sum(overlap[..., None] * n, axis=1)


def _crosses(p0: Array, p1: Array, a: Array, b: Array) -> NDArray[np.bool_]:
    """Whether each move p0 -> p1 (..., 2) crosses the segment [a, b] (..., 2) (touching counts)."""
    def orient(o, q, r):
        return (q[..., 0] - o[..., 0]) * (r[..., 1] - o[..., 1]) - (q[..., 1] - o[..., 1]) * (r[..., 0] - o[..., 0])

    return ((orient(a, b, p0) * orient(a, b, p1) <= 0) & (orient(p0, p1, a) * orient(p0, p1, b) <= 0)
            & np.any(p0 != p1, axis=-1))


def push_out_of_walls(previous: Array, positions: Array, velocities: Array, radii: Array,
                      segments: Array) -> tuple[Array, Array]:
    """Positions kept on the side of every segment they were on at ``previous`` (a move across a
    segment is undone) and put back at r_i from every segment closer than that, along n_iW;
    velocities lose their component into those segments. The same arrays when nothing is touched."""
    if segments.shape[0] == 0:
        return positions, velocities
    _, dist = nearest_on_segments(positions, segments)
    a_all, b_all = segments[None, :, :2], segments[None, :, 2:]
    crossing = _crosses(previous[:, None, :], positions[:, None, :], a_all, b_all)
    touched = np.flatnonzero(np.any((dist < radii[:, None]) | crossing, axis=0))
    if touched.size == 0:
        return positions, velocities
    p, v = positions.copy(), velocities.copy()
    for m in touched:  # one segment at a time: a corner's two walls both hold
        a, b = segments[m, :2], segments[m, 2:]
        undo = _crosses(previous, p, a, b)
        p[undo] = previous[undo]
        near, dist = nearest_on_segments(p, segments[m : m + 1])
        near, dist = near[:, 0], dist[:, 0]
        inside = (dist < radii) | undo
        if not inside.any():
            continue
        normal = np.array([a[1] - b[1], b[0] - a[0]])
        unit = normal / np.linalg.norm(normal) if normal.any() else np.array([1.0, 0.0])
        side = np.where((previous - a) @ unit >= 0, 1.0, -1.0)  # the side the person came from
        n = np.where(dist[:, None] > 0, (p - near) / np.where(dist > 0, dist, 1.0)[:, None], side[:, None] * unit)
        p[inside] = near[inside] + np.maximum(radii[inside], dist[inside])[:, None] * n[inside]
        into = np.minimum(np.sum(v * n, axis=1), 0.0)
        v[inside] -= into[inside, None] * n[inside]
    return p, v


def cap_speed(velocities: Array, limits: Array) -> Array:
    """Velocities scaled down to at most ``limits`` (P,) in norm."""
    speed = np.linalg.norm(velocities, axis=1)
    scale = np.where(speed > limits, limits / np.where(speed > 0, speed, 1.0), 1.0)
    return velocities * scale[:, None]


def substeps(force: SocialForce, dt: float, radii: Array, limits: Array) -> int:
    """Sub-steps per output step: h <= max_step and h v_max <= min(r) / 2 (module docstring)."""
    h = force.max_step
    fastest = float(np.max(limits, initial=0.0))
    if fastest > 0 and radii.size:
        h = min(h, 0.5 * float(np.min(radii)) / fastest)
    return max(1, int(np.ceil(dt / h - 1e-9)))


def simulate(force: SocialForce, positions: Array, velocities: Array, headings: Array, radii: Array,
             member_of: NDArray[np.int64], segments, dt: float, n_steps: int) -> tuple[Array, Array]:
    """Positions and velocities (n_steps + 1, P, 2) every ``dt`` from t = 0, desired velocities the
    initial ones (module docstring)."""
    walls = as_segments(segments)
    p = np.asarray(positions, dtype=float).copy()
    v = np.asarray(velocities, dtype=float).copy()
    desired = v.copy()
    limits = force.max_speed_ratio * np.linalg.norm(desired, axis=1)
    k = substeps(force, dt, radii, limits)
    h = dt / k
    out_p, out_v = [p.copy()], [v.copy()]
    for _ in range(n_steps):
        for _ in range(k):
            start = p
            v = cap_speed(v + h * accelerations(force, p, v, desired, headings, radii, member_of, walls), limits)
            p = p + h * v
            for _ in range(force.contact_iterations):
                moved = separate_people(p, radii)
                held, v = push_out_of_walls(start, moved, v, radii, walls)
                settled = moved is p and held is moved  # nothing to separate: further passes change nothing
                p = held
                if settled:
                    break
        out_p.append(p.copy())
        out_v.append(v.copy())
    return np.stack(out_p), np.stack(out_v)
