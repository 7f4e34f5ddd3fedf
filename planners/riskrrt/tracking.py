"""The tracking law of Kanayama, Kimura, Miyazaki and Noguchi 1991 ([KKMN91], thesis 5.3.3: "kinematically
permissible velocities ... are generated using a well defined stable tracking algorithm"): the chosen
Risk-RRT branch (poses and commands over time, a :class:`qpctl.references.TimedPlan`) becomes the
reference v_r within the robot's bounds.

With the reference pose p_r = (x_r, y_r, theta_r) and velocity (v_r, omega_r) at time t, and the
error in the robot's frame e = R(theta)^T (p_r - p), e_theta = theta_r - theta (wrapped), the law is

    v     = v_r cos e_theta + k_x e_x,
    omega = omega_r + v_r (k_y e_y + k_theta sin e_theta).                                (K)

Linearised about e = 0 the lateral error obeys e_y'' + v_r k_theta e_y' + v_r^2 k_y e_y = 0, critically
damped for k_y = k_theta^2 / 4 (the defaults). Backwards (v_r < 0) the damping v_r k_theta is negative
and (K) diverges (``tests/test_riskrrt_tracking.py`` shows it); the default corrects the heading
term to |v_r| k_theta sin e_theta, which gives e_y'' + |v_r| k_theta e_y' + v_r^2 k_y e_y = 0 both
ways and is (K) itself for v_r >= 0. ``printed=True`` keeps (K) as printed.

The reference at t: slot k of the plan (the one ``TimedPlan.sample`` picks), the pose reached from
``poses[k]`` by holding ``commands[k]`` for t - t_k (the plan's own exact arc), and that command as
(v_r, omega_r). The result is clipped to the velocity box and to |u - u_prev| <= du_max dt
(``qpctl.robots.Limits.clamp``, level 0 of the QP form), and stamped and aged as the plan's own
sample is: past the plan's end it goes stale.

u_prev is the tracker's own output of the tick before, and the command the robot was sent only
when there is none (the first tick, or after a tick without a plan). A shared mode sends a blend
of the reference and the user's command, and a reference bounded around that blend is throttled
by it: with the user's stick at rest and the blend's weight A_v on v (0.316 at most, (7.9)), v_r
can never exceed A_v v_r + dv dt, so v creeps at A_v dv dt / (1 - A_v), 0.014 m/s for the
wheelchair at 20 Hz, whatever the plan says (the chair stood 18 s in front of a door so,
``tests/test_riskrrt_tracking.py``). The command sent stays within the bounds: level 0 keeps it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from qpctl.references.reference import Reference
from qpctl.references.sources import TimedPlan
from qpctl.robots import Limits, Unicycle

from .motion import arc

Array = NDArray[np.float64]


def _wheelchair_limits() -> Limits:
    return Unicycle().limits


@dataclass(frozen=True)
class KanayamaGains:
    """k_x [1/s], k_y [1/m^2], k_theta [1/m] of (K); the default k_y = k_theta^2 / 4 (critical damping)."""

    k_x: float = 1.0
    k_theta: float = 3.0
    k_y: float = 2.25

    def __post_init__(self) -> None:
        if not (self.k_x > 0 and self.k_y > 0 and self.k_theta > 0):
            raise ValueError("kanayama: gains must be positive")


def kanayama(pose, reference_pose, reference_velocity, gains: KanayamaGains, printed: bool = False) -> Array:
    """(K) for the robot at ``pose`` (x, y, theta) tracking ``reference_pose`` moving at
    ``reference_velocity`` (v_r, omega_r): the unclipped (v, omega)."""
    x, y, th = (float(a) for a in pose)
    xr, yr, thr = (float(a) for a in reference_pose)
    vr, wr = float(reference_velocity[0]), float(reference_velocity[1])
    c, s = math.cos(th), math.sin(th)
    ex, ey = c * (xr - x) + s * (yr - y), -s * (xr - x) + c * (yr - y)
    eth = math.remainder(thr - th, 2.0 * math.pi)
    heading = vr if printed else abs(vr)
    v = vr * math.cos(eth) + gains.k_x * ex
    return np.array([v, wr + vr * gains.k_y * ey + heading * gains.k_theta * math.sin(eth)])


def reference_at(plan: TimedPlan, t: float) -> tuple[Array, Array, float] | None:
    """(pose, velocity, slot start) of the plan at t (module docstring); None before its start, for
    a plan without poses or an empty one. Past its end: the last slot's arc, held on."""
    n = len(plan.commands)
    if plan.poses is None or n == 0 or not math.isfinite(t) or t < plan.t0:
        return None
    ref = plan.sample(t)
    k = int(round((ref.t - plan.t0) / plan.dt))
    v, w = (float(a) for a in plan.commands[k])
    p = plan.poses[k]
    pose = arc(float(p[0]), float(p[1]), float(p[2]), v, w, t - ref.t)
    return np.array(pose), np.array([v, w]), ref.t


@dataclass
class KanayamaTracker:
    """A reference source (``tick -> Reference | None``) that tracks the latest ``plan`` (set by the
    planner, never waited for) by (K) from the robot's pose ``tick.state``, within ``limits``.
    None without a plan or a pose, or before the plan's start."""

    plan: TimedPlan | None = None
    limits: Limits = field(default_factory=_wheelchair_limits)
    gains: KanayamaGains = field(default_factory=KanayamaGains)
    printed: bool = False
    _last: tuple[float, Array] | None = field(default=None, init=False, repr=False, compare=False)  # time, output

    def command(self, pose, t: float, u_prev, dt: float) -> tuple[Array, float] | None:
        """The bounded command at time t from ``pose``, and the slot start it tracks; bounded around
        the tracker's own output of the tick before, else around ``u_prev``, the command sent
        (module docstring)."""
        ref = reference_at(self.plan, t) if self.plan is not None else None
        if ref is None:
            self._last = None
            return None
        pose_r, u_r, stamp = ref
        u = kanayama(pose, pose_r, u_r, self.gains, self.printed)
        last = self._last
        anchor = last[1] if last is not None and 0.0 < t - last[0] <= dt * (1.0 + 1e-6) else np.asarray(u_prev, dtype=float)
        out = self.limits.clamp(u, anchor, dt)
        self._last = (t, out)
        return out, stamp

    def __call__(self, tick) -> Reference | None:
        if tick.state is None:
            return None
        out = self.command(np.asarray(tick.state, dtype=float)[:3], tick.t, tick.u_prev, tick.dt)
        if out is None:
            return None
        u, stamp = out
        return Reference(u, stamp, self.plan.confidence, f"{self.plan.source}_tracked", self.plan.dt)
