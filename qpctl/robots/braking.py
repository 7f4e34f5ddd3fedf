"""Position limits as velocity bounds: the braking distance of a rate-limited command.

pink's ``AccelerationLimit`` (after Flacco et al. 2015 and Del Prete 2018) bounds a joint's
velocity by the continuous braking speed sqrt(2 a_max d) toward a limit d away. A command
held over a tick moves the joint before it can start braking, so the continuous bound can
overshoot by up to v dt; this module gives the discrete-time bound instead: the largest
velocity from which the joint, moving v dt this tick and then decelerating by a_max dt per
tick, stops within d. It is what makes the braking bounds invariant (below).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def braking_speed(d: ArrayLike, a_max: ArrayLike, dt: float) -> Array:
    """The largest v >= 0 whose discrete stopping distance S(v) is at most d (0 for d <= 0).

    S(v) = dt (v + (v - c) + (v - 2c) + ...), c = a_max dt, over the positive terms: the
    distance covered holding v this tick, then slowing by c per tick. S is continuous and
    increasing, so it inverts exactly: with N the largest integer such that
    c dt N (N + 1) / 2 <= d (S at v = N c), v = d / (dt (N + 1)) + N c / 2.

    Invariance: S(v) = v dt + S(v - c) for v > 0, so if v <= braking_speed(d) then after the
    tick d' = d - v dt >= S(v - c): the joint has not crossed the limit and v - c, reachable
    at the rate limit, is again within braking_speed(d'). For large d it tends to pink's
    sqrt(2 a_max d) minus c / 2.
    """
    d = np.maximum(np.asarray(d, dtype=float), 0.0)
    cdt = np.asarray(a_max, dtype=float) * (dt * dt)
    N = np.floor((np.sqrt(1.0 + 8.0 * d / cdt) - 1.0) / 2.0)
    # the closed form for N can be one off at an exact boundary (rounding): S is continuous
    # there, but keep the N whose range holds v
    N = N - (cdt * N * (N + 1) / 2 > d)
    N = N + (cdt * (N + 1) * (N + 2) / 2 <= d)
    return d / (dt * (N + 1)) + N * cdt / (2 * dt)

def braking_bounds(q: Array, q_min: Array, q_max: Array, a_max: Array, dt: float) -> tuple[Array, Array]:
    """Velocity bounds [-braking_speed(q - q_min), braking_speed(q_max - q)] that keep q in
    [q_min, q_max] with |dq/dt| changing by at most a_max dt per tick. Outside its limits a
    joint may move back, not further out (the bound on that side is 0)."""
    lower, upper = braking_speed(np.stack([q - q_min, q_max - q]), a_max, dt)
    return -lower, upper
