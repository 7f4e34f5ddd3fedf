"""Pieces of the joystick maps D of thesis 8.5.1 (user input -> robot command)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array


def axes_of(axes: ArrayLike) -> Array:
    """The two axes (forward, turn), clipped to [-1, 1] (a worn stick can read past its end);
    NaN is refused: a controller must not guess what a broken stick meant."""
    a = np.asarray(axes, dtype=float).reshape(2)
    if not np.isfinite(a).all():
        raise ValueError("joystick: axes must be finite")
    return np.clip(a, -1.0, 1.0)


def scaled_axes(axes: ArrayLike, u_min: Array, u_max: Array) -> Array:
    """The two axes to the two components (forward, turn): see :func:`to_box`."""
    return to_box(axes_of(axes), u_min, u_max)


def to_box(a: Array, u_min: Array, u_max: Array) -> Array:
    """Deflections a in [-1, 1]^m to components: +1 -> u_max, -1 -> u_min (|u_min| may
    differ, as a wheelchair's reverse speed does), 0 -> 0; inside [u_min, u_max] for
    u_min <= 0 <= u_max."""
    return np.where(a >= 0.0, a * u_max, -a * u_min)


def scale_into_rows(u: Array, G: Array, h: Array) -> Array:
    """u scaled by the largest s in [0, 1] with G (s u) <= h (h >= 0: rest satisfies the rows):
    the direction, hence a unicycle's curvature, is kept."""
    if not h.size:
        return u
    g = G @ u
    over = g > h
    if not over.any():
        return u
    return u * float(np.min(h[over] / g[over]))


def scale_into_box(u: Array, lo: Array, hi: Array) -> Array:
    """u scaled by the largest s in [0, 1] with lo <= s u <= hi (lo <= 0 <= hi)."""
    pos, neg = u > hi, u < lo  # the components outside: each needs s <= its bound / u
    if not (pos.any() or neg.any()):
        return u
    return u * float(np.min(np.concatenate([hi[pos] / u[pos], lo[neg] / u[neg]])))
