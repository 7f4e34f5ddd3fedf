"""The unicycle (the powered wheelchair): q = (x, y, theta), u = (v, omega), (1.1)-(1.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..checks import positive
from ..frames import ROBOT_JACOBIAN, wrap_angle
from .footprint import Footprint
from .limits import Limits
from .base import Array, Level0, box_level0, check_rest_allowed, with_rows
from .joystick import scale_into_rows, scaled_axes


def _wheelchair_limits() -> Limits:
    # ARCHITECTURE.md, Conventions: typical powered-wheelchair limits (the thesis gives none)
    return Limits(u_min=np.array([-0.3, -1.0]), u_max=np.array([1.0, 1.0]), du_max=np.array([0.6, 2.0]))


@dataclass(frozen=True)
class Unicycle:
    """Unicycle of (1.1): q_dot = G(q) u, G = [[cos theta, 0], [sin theta, 0], [0, 1]].

    Level 0 is the box of ``limits`` (:meth:`qpctl.robots.Limits.level0_box`, the same rule)
    and, for a differential drive with ``track`` b (m between the wheels) and ``wheel_speed``
    v_w (m/s), the coupled rows |v +- b omega / 2| <= v_w: each wheel's own speed bound, which
    the box alone over-approximates (full speed and full turn at once is not possible).

    Joystick (8.5.1): forward -> v, turn -> omega, each axis scaled to its side of the box
    (forward 1 is u_max's v, -1 is u_min's), then the pair scaled down along its direction
    into the wheel rows, so the turn the user asks for keeps its curvature.
    """

    limits: Limits = field(default_factory=_wheelchair_limits)
    footprint: Footprint = field(default_factory=Footprint)
    track: float | None = None
    wheel_speed: float | None = None
    name: ClassVar[str] = "unicycle"
    translational: ClassVar[tuple[bool, ...]] = (True, False)
    needs_state: ClassVar[bool] = False
    state_size: ClassVar[int] = 3

    def __post_init__(self) -> None:
        if self.limits.u_min.shape != (2,):
            raise ValueError("unicycle: limits must be for u = (v, omega)")
        check_rest_allowed(self.name, self.limits.u_min, self.limits.u_max)
        if (self.track is None) != (self.wheel_speed is None):
            raise ValueError("unicycle: give both track and wheel_speed, or neither")
        if self.track is not None and not (positive(self.track, self.wheel_speed)
                                           and np.isfinite([self.track, self.wheel_speed]).all()):
            raise ValueError("unicycle: track and wheel_speed must be positive and finite")

    @property
    def m(self) -> int:
        return 2

    @property
    def body(self) -> Footprint:
        return self.footprint

    def wheel_rows(self) -> tuple[Array, Array]:
        """(G, h) of |v +- b omega / 2| <= v_w (4 x 2, or 0 x 2 without a wheel model)."""
        if self.track is None:
            return np.zeros((0, 2)), np.zeros(0)
        half = self.track / 2
        G = np.array([[1.0, half], [1.0, -half], [-1.0, -half], [-1.0, half]])
        return G, np.full(4, float(self.wheel_speed))

    def level0(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Level0:
        u_prev = np.asarray(u_prev, dtype=float)
        step = self.limits.du_max * dt
        box = box_level0(u_prev, step, (self.limits.u_min, self.limits.u_max))
        if self.track is None:  # no wheel rows: the box (the usual tick, without building empty rows)
            return box
        return with_rows(box, self.limits.u_min, self.limits.u_max, *self.wheel_rows(), u_prev, step)

    def decelerate(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Array:
        return self.level0(state, u_prev, dt).nearest(np.zeros(2))

    def twist(self, state: ArrayLike) -> Array:
        """(6.7): u = (v, omega) -> (v, 0, 0, 0, 0, omega) in the robot frame."""
        return ROBOT_JACOBIAN.copy()

    @staticmethod
    def G(state: ArrayLike) -> Array:
        """The input matrix of (1.1)."""
        c, s = np.cos(state[2]), np.sin(state[2])
        return np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])

    def state_derivative(self, state: ArrayLike, u: ArrayLike) -> Array:
        """(1.2): q_dot = G(q) u."""
        return self.G(state) @ np.asarray(u, dtype=float)

    def integrate(self, state: ArrayLike, u: ArrayLike, dt: float) -> Array:
        """Exact integration of (1.2) for u held over dt (an arc, or a line).

        The chord of the arc is v dt sinc(omega dt / 2) along theta + omega dt / 2: the same as
        (v / omega)(sin theta_1 - sin theta, ...) but without its cancellation for tiny omega.
        """
        x, y, th = (float(c) for c in state)  # (math on floats: numpy costs more on three numbers)
        v, w = float(u[0]), float(u[1])
        half = 0.5 * w * dt
        a = math.pi * (half / math.pi)  # np.sinc(half / pi) as numpy computes it, on a float
        mid = th + half
        try:
            chord = v * dt * (math.sin(a) / a if a else 1.0)
            return np.array([x + chord * math.cos(mid), y + chord * math.sin(mid), wrap_angle(th + w * dt)])
        except ValueError:  # an infinite heading or rate: NaN, as numpy gives, where math raises
            return np.full(3, np.nan)

    def joystick(self, state: ArrayLike, axes: ArrayLike) -> Array:
        u = scaled_axes(axes, self.limits.u_min, self.limits.u_max)
        return scale_into_rows(u, *self.wheel_rows())
