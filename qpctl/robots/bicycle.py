"""The kinematic bicycle (car-like base): q = (x, y, theta, delta), u = (v, steering rate)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..checks import positive
from ..frames import wrap_angle
from .footprint import Footprint
from .limits import Limits
from .base import Array, Level0, box_level0, check_rest_allowed
from .braking import braking_bounds
from .joystick import scaled_axes

# panels of the quadrature: at most this much heading or steering change in each
_PANEL = 0.25
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(10)


def _bicycle_limits() -> Limits:
    # v [m/s], steering rate [rad/s]; dv [m/s^2], steering acceleration [rad/s^2]
    return Limits(u_min=np.array([-0.5, -1.0]), u_max=np.array([1.5, 1.0]), du_max=np.array([1.0, 4.0]))


def _bicycle_footprint() -> Footprint:
    return Footprint(length=1.2, width=0.6, axle_from_rear=0.2)  # the reference point: the rear axle


@dataclass(frozen=True)
class Bicycle:
    """Kinematic bicycle about the rear axle: x_dot = v cos theta, y_dot = v sin theta,
    theta_dot = v tan(delta) / L, delta_dot = r; u = (v, r).

    Level 0, component by component (:func:`qpctl.robots.base.box_level0`, tiers in order):

    - v: the velocity box of ``limits``, then the lateral-acceleration bound
      v^2 |tan delta| / L <= a_lat at the current steering angle, |v| <= v_lat(delta).
    - r: the steering-rate box and the braking bounds that keep |delta| <= delta_max with the
      steering acceleration bounded (:mod:`qpctl.robots.braking`): hard, first tier; then the
      braking bounds toward delta_lat(V) = atan(a_lat L / V^2), V the largest |v| of this
      tick's v bounds, so that the steering reached at the end of the tick suits the speed.

    Since |delta(t)| over a tick is largest at its ends, the lateral bound then holds over the
    whole tick, and the next tick's v bounds contain this tick's v. So, at a fixed dt, only the
    second steering tier can be out of reach (a steering acceleration too small to stop at
    delta_lat after a speed-up): the steering then moves toward it at its rate limit
    (``fallback``) with |delta| <= delta_max still held, and the next tick's speed may have to
    fall back too (decelerating at its limit toward v_lat). With a steering acceleration a_r
    such that a_r dt spans the steering-rate bounds this never happens: both steering tiers
    contain r = 0, and the rate box then reaches it. (A bound exact at every speed
    would couple v and the steering braking: the lead may want that as coupled rows later.)

    Joystick (8.5.1): forward -> v, turn -> steering rate, each scaled to its side of the box:
    the stick is a tiller (held, it turns the wheels; centred, it keeps their angle). A stick
    position read as a steering angle would need a command at zero deflection to bring the
    wheels back, and D must give rest for a centred stick.
    """

    limits: Limits = field(default_factory=_bicycle_limits)
    wheelbase: float = 0.8
    delta_max: float = 0.6
    a_lat: float = 1.5
    footprint: Footprint = field(default_factory=_bicycle_footprint)
    name: ClassVar[str] = "bicycle"
    # the steering rate turns the wheels, not the body: (7.8)'s alpha_omega, as a turn rate
    translational: ClassVar[tuple[bool, ...]] = (True, False)
    needs_state: ClassVar[bool] = True  # the steering angle bounds v and r
    state_size: ClassVar[int] = 4

    def __post_init__(self) -> None:
        if self.limits.u_min.shape != (2,):
            raise ValueError("bicycle: limits must be for u = (v, steering rate)")
        check_rest_allowed(self.name, self.limits.u_min, self.limits.u_max)
        if not (positive(self.wheelbase, self.delta_max, self.a_lat) and self.delta_max < np.pi / 2
                and np.isfinite([self.wheelbase, self.a_lat]).all()):
            raise ValueError("bicycle: need wheelbase > 0, 0 < delta_max < pi/2 and a_lat > 0, finite")

    @property
    def m(self) -> int:
        return 2

    @property
    def body(self) -> Footprint:
        return self.footprint

    def v_lat(self, delta: float) -> float:
        """The largest |v| with v^2 |tan delta| / L <= a_lat (inf for straight wheels)."""
        t = abs(np.tan(delta))
        return float(np.sqrt(self.a_lat * self.wheelbase / t)) if t > 0 else np.inf

    def delta_lat(self, v: float) -> float:
        """The largest |delta| with v^2 |tan delta| / L <= a_lat (pi/2 at rest)."""
        return float(np.arctan2(self.a_lat * self.wheelbase, v * v))

    def level0(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Level0:
        delta = float(np.asarray(state, dtype=float)[3])
        u_prev = np.asarray(u_prev, dtype=float)
        lim = self.limits
        step = lim.du_max * dt
        cap = self.v_lat(delta)
        lv = box_level0(u_prev[:1], step[:1], (lim.u_min[:1], lim.u_max[:1]), (np.array([-cap]), np.array([cap])))
        speed = float(max(abs(lv.lo[0]), abs(lv.hi[0])))
        a_r = lim.du_max[1:]
        d = np.array([delta])
        hard_lo, hard_hi = braking_bounds(d, -self.delta_max, self.delta_max, a_r, dt)
        turn = min(self.delta_max, self.delta_lat(speed))
        lat_lo, lat_hi = braking_bounds(d, -turn, turn, a_r, dt)
        lr = box_level0(u_prev[1:], step[1:], (np.maximum(lim.u_min[1:], hard_lo), np.minimum(lim.u_max[1:], hard_hi)),
                        (lat_lo, lat_hi))
        return Level0(np.concatenate([lv.lo, lr.lo]), np.concatenate([lv.hi, lr.hi]),
                      fallback=lv.fallback or lr.fallback)

    def decelerate(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Array:
        return self.level0(state, u_prev, dt).nearest(np.zeros(2))

    def twist(self, state: ArrayLike) -> Array:
        """u = (v, r) -> (v, 0, 0, 0, 0, v tan(delta) / L) in the rear-axle frame: the
        steering rate moves the wheels, not the body."""
        J = np.zeros((6, 2))
        J[0, 0] = 1.0
        J[5, 0] = np.tan(float(np.asarray(state, dtype=float)[3])) / self.wheelbase
        return J

    def integrate(self, state: ArrayLike, u: ArrayLike, dt: float) -> Array:
        """The flow for u held over dt: delta and theta exactly, the position exactly for r = 0
        (an arc, the unicycle's chord form) and otherwise by Gauss-Legendre quadrature of
        v (cos, sin) theta(t) on panels of at most 0.25 rad of heading and steering change
        (10 nodes each: the integrand is analytic, the error is below 1e-13 of the distance).

        theta(t) = theta + (v / L) int_0^t tan(delta + r s) ds, and that integral is
        -log1p(-2 sin^2(r t / 2) - tan(delta) sin(r t)) / r (= -log(cos(delta + r t) / cos delta) / r
        without its cancellation for small r t). Raises ValueError if delta would reach pi/2.
        """
        x, y, th, delta = np.asarray(state, dtype=float)
        v, r = float(u[0]), float(u[1])
        if abs(delta + r * dt) >= np.pi / 2 or abs(delta) >= np.pi / 2:
            raise ValueError("bicycle: the steering angle must stay inside (-pi/2, pi/2)")
        turn = self._heading(delta, v, r, dt)
        if r == 0.0:
            half = 0.5 * turn
            chord = v * dt * np.sinc(half / np.pi)
            px, py = chord * np.cos(th + half), chord * np.sin(th + half)
        else:
            panels = int(np.ceil(max(abs(turn), abs(r * dt)) / _PANEL)) or 1
            edges = np.linspace(0.0, dt, panels + 1)
            mid, half = (edges[1:] + edges[:-1]) / 2, (edges[1:] - edges[:-1]) / 2
            t = (mid[:, None] + half[:, None] * _NODES[None, :]).ravel()
            w = (half[:, None] * _WEIGHTS[None, :]).ravel()
            heading = th + self._heading(delta, v, r, t)
            px, py = v * (w @ np.cos(heading)), v * (w @ np.sin(heading))
        return np.array([x + px, y + py, wrap_angle(th + turn), delta + r * dt])

    def _heading(self, delta: float, v: float, r: float, t):
        """(v / L) int_0^t tan(delta + r s) ds, for a scalar or an array of t."""
        t = np.asarray(t, dtype=float)
        if r == 0.0:
            return v * np.tan(delta) * t / self.wheelbase
        e = r * t
        return -v * np.log1p(-2.0 * np.sin(e / 2) ** 2 - np.tan(delta) * np.sin(e)) / (r * self.wheelbase)

    def joystick(self, state: ArrayLike, axes: ArrayLike) -> Array:
        return scaled_axes(axes, self.limits.u_min, self.limits.u_max)
