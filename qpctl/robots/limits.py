"""The box on a command u and on its rate du/dt (the hard level 0 of the QP form, thesis 8.5.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..checks import positive

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Limits:
    """Box on the command u and on its rate du/dt (the hard level 0 of the QP form)."""

    u_min: Array
    u_max: Array
    du_max: Array

    def __post_init__(self) -> None:
        for name in ("u_min", "u_max", "du_max"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        if not (self.u_min.shape == self.u_max.shape == self.du_max.shape):
            raise ValueError("limits: u_min, u_max and du_max must have the same shape")
        if not (np.isfinite(self.u_min).all() and np.isfinite(self.u_max).all()):
            raise ValueError("limits: u_min and u_max must be finite")
        if not np.all(self.u_min <= self.u_max):
            raise ValueError("limits: u_min must not exceed u_max")
        if not (positive(self.du_max) and np.isfinite(self.du_max).all()):
            raise ValueError("limits: du_max must be positive and finite")

    def level0_box(self, u_prev: Array, dt: float) -> tuple[Array, Array]:
        """The hard box reachable in one tick: velocity box intersected with the rate box.

        When ``u_prev`` lies outside the velocity box so far that the two do not meet, the box
        collapses to the point reached by moving from ``u_prev`` toward the velocity box at the
        rate limit (ARCHITECTURE.md, "The QP form"), so level 0 is never empty.
        """
        step = self.du_max * dt
        lo = np.maximum(self.u_min, u_prev - step)
        hi = np.minimum(self.u_max, u_prev + step)
        empty = lo > hi
        if np.any(empty):
            toward = np.clip(np.clip(u_prev, self.u_min, self.u_max), u_prev - step, u_prev + step)
            lo = np.where(empty, toward, lo)
            hi = np.where(empty, toward, hi)
        return lo, hi

    def clamp(self, u: Array, u_prev: Array, dt: float) -> Array:
        """Project u onto level 0 (component-wise, exact for a box)."""
        lo, hi = self.level0_box(u_prev, dt)
        return np.clip(u, lo, hi)

    def decelerate(self, u_prev: Array, dt: float) -> Array:
        """The safe command: move toward rest as fast as the rate bounds allow."""
        lo, hi = self.level0_box(u_prev, dt)
        return np.clip(np.zeros_like(u_prev), lo, hi)
