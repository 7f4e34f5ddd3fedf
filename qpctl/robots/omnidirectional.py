"""The omnidirectional (holonomic) base: q = (x, y, theta), u = (vx, vy, omega) in the robot frame."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..frames import wrap_angle
from .footprint import Footprint
from .limits import Limits
from .base import Array, Level0, box_level0, check_rest_allowed
from .joystick import axes_of, to_box


def _omni_limits() -> Limits:
    return Limits(u_min=np.array([-0.5, -0.5, -1.0]), u_max=np.array([0.8, 0.5, 1.0]),
                  du_max=np.array([0.8, 0.8, 2.0]))


def _omni_footprint() -> Footprint:
    return Footprint(length=0.6, width=0.5, axle_from_rear=0.3)  # the reference point at the centre


@dataclass(frozen=True)
class Omnidirectional:
    """A base that moves along any body twist (vx, vy, omega): q_dot = R(theta) u, with R the
    planar rotation of (vx, vy) and omega passed through (the holonomic sibling of (1.1)).

    Level 0 is the box of ``limits``, with :meth:`qpctl.robots.Limits.level0_box`'s rule.

    Joystick (8.5.1): with ``turn_axis`` "omega" (the default) forward -> vx, turn -> omega,
    vy = 0: the wheelchair's own mapping, so a user (and every simulated user model, whose
    drift, spikes and weak side act on omega) drives it as before, and the sideways freedom is
    left to the planner and the assistance, which can use it without fighting the user. With
    "vy", turn -> vy and omega = 0 (strafing, for a user who wants translation only).
    """

    limits: Limits = field(default_factory=_omni_limits)
    footprint: Footprint = field(default_factory=_omni_footprint)
    turn_axis: str = "omega"
    name: ClassVar[str] = "omnidirectional"
    translational: ClassVar[tuple[bool, ...]] = (True, True, False)
    needs_state: ClassVar[bool] = False
    state_size: ClassVar[int] = 3

    def __post_init__(self) -> None:
        if self.limits.u_min.shape != (3,):
            raise ValueError("omnidirectional: limits must be for u = (vx, vy, omega)")
        check_rest_allowed(self.name, self.limits.u_min, self.limits.u_max)
        if self.turn_axis not in ("omega", "vy"):
            raise ValueError("omnidirectional: turn_axis must be 'omega' or 'vy'")

    @property
    def m(self) -> int:
        return 3

    @property
    def body(self) -> Footprint:
        return self.footprint

    def level0(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Level0:
        u_prev = np.asarray(u_prev, dtype=float)
        return box_level0(u_prev, self.limits.du_max * dt, (self.limits.u_min, self.limits.u_max))

    def decelerate(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Array:
        return self.level0(state, u_prev, dt).nearest(np.zeros(3))

    def twist(self, state: ArrayLike) -> Array:
        """u = (vx, vy, omega) -> (vx, vy, 0, 0, 0, omega) in the robot frame."""
        J = np.zeros((6, 3))
        J[0, 0] = J[1, 1] = J[5, 2] = 1.0
        return J

    def integrate(self, state: ArrayLike, u: ArrayLike, dt: float) -> Array:
        """Exact flow of a constant body twist on SE(2): p_1 = p + dt V(omega dt) R(theta) (vx, vy)
        with V(phi) = [[sin phi, -(1 - cos phi)], [1 - cos phi, sin phi]] / phi = sinc(phi / 2)
        R(phi / 2): the chord form of the unicycle's arc, rotated by the body's sideways motion."""
        x, y, th = np.asarray(state, dtype=float)
        vx, vy, w = (float(c) for c in u)
        half = 0.5 * w * dt
        s = dt * np.sinc(half / np.pi)
        c, sn = np.cos(th + half), np.sin(th + half)
        return np.array([x + s * (c * vx - sn * vy), y + s * (sn * vx + c * vy), wrap_angle(th + w * dt)])

    def joystick(self, state: ArrayLike, axes: ArrayLike) -> Array:
        f, t = axes_of(axes)
        picked = np.array([f, 0.0, t]) if self.turn_axis == "omega" else np.array([f, t, 0.0])
        return to_box(picked, self.limits.u_min, self.limits.u_max)
