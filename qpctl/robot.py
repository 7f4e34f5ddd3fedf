"""Robot models: control dimension, bounds on u and du/dt, kinematics (thesis 1.1, 3.1)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from .checks import positive
from .frames import wrap_angle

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


@dataclass(frozen=True)
class Footprint:
    """Rectangular footprint in the robot frame: ``length`` along x, ``width`` along y,
    the reference point (axle midpoint) ``axle_from_rear`` metres from the rear edge."""

    length: float = 1.2
    width: float = 0.7
    axle_from_rear: float = 0.35

    def corners(self) -> Array:
        """Corners (4 x 2) in the robot frame: front-left, front-right, rear-right, rear-left."""
        front = self.length - self.axle_from_rear
        rear = -self.axle_from_rear
        half = self.width / 2
        return np.array([[front, half], [front, -half], [rear, -half], [rear, half]])


class RobotModel(Protocol):
    """What the controller needs of a robot: control dimension, limits and kinematics."""

    m: int
    limits: Limits

    def state_derivative(self, state: Array, u: Array) -> Array: ...

    def integrate(self, state: Array, u: Array, dt: float) -> Array: ...


@dataclass(frozen=True)
class Unicycle:
    """Unicycle q = (x, y, theta), u = (v, omega): q_dot = G(q) u with G of (1.1)-(1.2)."""

    limits: Limits = field(
        default_factory=lambda: Limits(
            u_min=np.array([-0.3, -1.0]), u_max=np.array([1.0, 1.0]), du_max=np.array([0.6, 2.0])
        )
    )
    footprint: Footprint = field(default_factory=Footprint)
    m: int = 2

    @staticmethod
    def G(state: Array) -> Array:
        """Input matrix of (1.1)."""
        c, s = np.cos(state[2]), np.sin(state[2])
        return np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])

    def state_derivative(self, state: Array, u: Array) -> Array:
        """(1.2)."""
        return self.G(state) @ np.asarray(u, dtype=float)

    def integrate(self, state: Array, u: Array, dt: float) -> Array:
        """Exact integration of (1.2) for a command held over dt (an arc, or a line).

        The chord of the arc is v dt sinc(omega dt / 2) along theta + omega dt / 2: the same as
        (v / omega)(sin theta_1 - sin theta, ...) but without its cancellation for tiny omega.
        """
        x, y, th = state
        v, w = float(u[0]), float(u[1])
        half = 0.5 * w * dt
        chord = v * dt * np.sinc(half / np.pi)
        mid = th + half
        return np.array([x + chord * np.cos(mid), y + chord * np.sin(mid), wrap_angle(th + w * dt)])
