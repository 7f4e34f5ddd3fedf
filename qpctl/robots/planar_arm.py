"""A planar arm of n revolute joints: q in R^n (joint angles), u = q_dot (joint velocities)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..checks import positive
from .limits import Limits
from .base import Array, Level0, box_level0, check_rest_allowed
from .braking import braking_bounds
from .joystick import axes_of, scale_into_box


@dataclass(frozen=True)
class LinkCapsules:
    """The arm's links as capsules of ``radius`` around the segments between its joints."""

    lengths: Array
    radius: float = 0.05

    def segments(self, q: ArrayLike) -> Array:
        """n x 2 x 2: each link's start and end point in the base frame."""
        pts = joint_points(self.lengths, np.asarray(q, dtype=float))
        return np.stack([pts[:-1], pts[1:]], axis=1)


def joint_points(lengths: Array, q: Array) -> Array:
    """(n + 1) x 2: the base, each joint after it and the end effector, in the base frame."""
    phi = np.cumsum(q)
    steps = lengths[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def _three_link_limits() -> Limits:
    return Limits(u_min=np.full(3, -1.0), u_max=np.full(3, 1.0), du_max=np.full(3, 3.0))


@dataclass(frozen=True)
class PlanarArm:
    """n revolute joints in a plane, link i of length lengths[i]; the end effector at the tip
    of the last link, its orientation sum(q).

    Level 0 (one tier, :func:`qpctl.robots.base.box_level0`): the joint-velocity box of
    ``limits`` intersected with the braking bounds of the joint position limits
    [q_min, q_max] (:mod:`qpctl.robots.braking`: pink's AccelerationLimit term in discrete
    time), with the joint accelerations bounded by ``limits.du_max``. At a fixed dt, from a
    command of the previous level 0, it is never the fallback, and no joint ever leaves its
    limits.

    Joystick (8.5.1): the two axes command the end effector's planar velocity in the base
    frame, forward -> +x, turn -> +y (left, as a positive turn is for the bases), of
    ``ee_speed`` at full deflection, through the damped pseudo-inverse J^T (J J^T + lambda^2 I)^-1
    of the 2 x n position Jacobian (``damping`` lambda, in metres, keeps the joint velocities
    bounded near singular postures), then scaled as a whole into the joint-velocity box, which
    keeps the direction of the end effector's motion. Two axes cannot command the orientation
    as well; the redundant joints are left to the planner's and the assistance's tasks.
    """

    lengths: Array = field(default_factory=lambda: np.array([0.4, 0.3, 0.2]))
    q_min: Array = field(default_factory=lambda: np.full(3, -2.5))
    q_max: Array = field(default_factory=lambda: np.full(3, 2.5))
    limits: Limits = field(default_factory=_three_link_limits)
    radius: float = 0.05
    ee_speed: float = 0.2
    damping: float = 0.05
    name: ClassVar[str] = "planar_arm"
    needs_state: ClassVar[bool] = True  # the joint positions bound the joint velocities

    def __post_init__(self) -> None:
        for key in ("lengths", "q_min", "q_max"):
            object.__setattr__(self, key, np.asarray(getattr(self, key), dtype=float).reshape(-1))
        n = self.lengths.size
        if n == 0 or not (self.q_min.shape == self.q_max.shape == self.limits.u_min.shape == (n,)):
            raise ValueError("planar_arm: lengths, q_min, q_max and the limits must have one entry per joint")
        if not (positive(self.lengths, self.radius, self.ee_speed, self.damping)
                and np.isfinite(np.concatenate([self.lengths, self.q_min, self.q_max])).all()):
            raise ValueError("planar_arm: lengths, radius, ee_speed and damping must be positive, limits finite")
        if not np.all(self.q_min < self.q_max):
            raise ValueError("planar_arm: q_min must be below q_max")
        check_rest_allowed(self.name, self.limits.u_min, self.limits.u_max)

    @property
    def m(self) -> int:
        return self.lengths.size

    @property
    def state_size(self) -> int:
        return self.lengths.size

    @property
    def translational(self) -> tuple[bool, ...]:
        """Every joint is a rotation: the (7.8) assistance, alike for all."""
        return (False,) * self.m

    @property
    def body(self) -> LinkCapsules:
        return LinkCapsules(self.lengths, self.radius)

    def end_effector(self, q: ArrayLike) -> Array:
        """(x, y, phi) of the end effector in the base frame, phi = sum(q)."""
        q = np.asarray(q, dtype=float)
        return np.append(joint_points(self.lengths, q)[-1], np.sum(q))

    def jacobian(self, q: ArrayLike, orientation: bool = False) -> Array:
        """d(x, y)/dq (2 x n), or d(x, y, phi)/dq (3 x n) with ``orientation``: column j is
        the rotation about joint j, (-(y_e - y_j), x_e - x_j)."""
        phi = np.cumsum(np.asarray(q, dtype=float))
        # r_j = p_e - p_j: the links from joint j to the tip, summed
        rx = np.cumsum((self.lengths * np.cos(phi))[::-1])[::-1]
        ry = np.cumsum((self.lengths * np.sin(phi))[::-1])[::-1]
        rows = [-ry, rx, np.ones(self.m)] if orientation else [-ry, rx]
        return np.array(rows)

    def level0(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Level0:
        q, u_prev = np.asarray(state, dtype=float), np.asarray(u_prev, dtype=float)
        lim = self.limits
        b_lo, b_hi = braking_bounds(q, self.q_min, self.q_max, lim.du_max, dt)
        return box_level0(u_prev, lim.du_max * dt, (np.maximum(lim.u_min, b_lo), np.minimum(lim.u_max, b_hi)))

    def decelerate(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Array:
        return self.level0(state, u_prev, dt).nearest(np.zeros(self.m))

    def twist(self, state: ArrayLike) -> Array:
        """u -> the end effector's twist in the base frame: (x_dot, y_dot, 0, 0, 0, phi_dot)."""
        J = np.zeros((6, self.m))
        J3 = self.jacobian(state, orientation=True)
        J[0], J[1], J[5] = J3
        return J

    def integrate(self, state: ArrayLike, u: ArrayLike, dt: float) -> Array:
        """q + u dt: exact for joint velocities held over dt (no wrapping: the limits are on q)."""
        return np.asarray(state, dtype=float) + np.asarray(u, dtype=float) * dt

    def joystick(self, state: ArrayLike, axes: ArrayLike) -> Array:
        f, t = axes_of(axes)
        J = self.jacobian(state)
        xd = self.ee_speed * np.array([f, t])
        # (J J^T + lambda^2 I) is 2 x 2 and positive definite: its inverse in closed form
        lam2 = self.damping**2
        a, b, d = J[0] @ J[0] + lam2, J[0] @ J[1], J[1] @ J[1] + lam2
        y = np.array([d * xd[0] - b * xd[1], a * xd[1] - b * xd[0]]) / (a * d - b * b)
        return scale_into_box(J.T @ y, self.limits.u_min, self.limits.u_max)
