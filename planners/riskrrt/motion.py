"""The unicycle (1.1)-(1.2) inside its velocity and acceleration bounds, one command slot at a time,
in scalar arithmetic: what the Risk-RRT tree's edges are made of (thesis 5.3.3, Algorithm 1, "grow
trajectories").

A tree node carries the pose and the velocity u = (v, omega) the robot has on arriving there. An
edge applies a commanded velocity u_c for ``slots`` command slots of ``slot`` seconds each; over
slot k the velocity is held at

    u_k = clip(clip(u_c, u_min, u_max), u_{k-1} - du_max dt, u_{k-1} + du_max dt),        (S)

so |u_k - u_{k-1}| <= du_max dt and u_k stays in the velocity box (or, from a velocity outside it,
moves toward it at the rate bound): the rule of ``qpctl.robots.Limits.clamp`` (level 0 of the QP
form) for one component, written out for scalars because the planner calls it inside OMPL
callbacks, where numpy's per-call overhead would dominate (``tests/test_riskrrt_planner.py``
checks the two agree). The pose follows the exact arc of u_k held over the slot, as
``qpctl.robots.Unicycle.integrate``: the chord v dt sin(h) / h along theta + h, h = omega dt / 2.

So a branch is a :class:`qpctl.references.TimedPlan` as it stands: ``commands[k]`` = u_k over
[t0 + k dt, t0 + (k + 1) dt) takes ``poses[k]`` exactly to ``poses[k + 1]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from qpctl.robots import Limits

Slot = tuple[float, float, float, float, float]  # (x, y, theta, v, omega) at the end of a slot

_SMALL_TURN = 1e-6  # rad: below this half-turn sin(h) / h is 1 - h^2 / 6 to double precision


def toward(u_prev: float, u_cmd: float, lo: float, hi: float, step: float) -> float:
    """(S) for one component: the command into [lo, hi], then within ``step`` of ``u_prev``."""
    return min(max(min(max(u_cmd, lo), hi), u_prev - step), u_prev + step)


def arc(x: float, y: float, th: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """The pose after holding (v, omega) for dt (the unicycle's exact arc), yaw wrapped to [-pi, pi]."""
    half = 0.5 * w * dt
    sinc = 1.0 - half * half / 6.0 if abs(half) < _SMALL_TURN else math.sin(half) / half
    chord = v * dt * sinc
    mid = th + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), math.remainder(th + w * dt, 2.0 * math.pi)


@dataclass(frozen=True)
class SlotModel:
    """The bounds of ``limits`` (u = (v, omega)) applied per command slot of ``slot`` seconds (S)."""

    limits: Limits
    slot: float
    _bounds: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.limits.u_min.shape != (2,):
            raise ValueError("slot model: limits must be for u = (v, omega)")
        if not (self.slot > 0 and math.isfinite(self.slot)):
            raise ValueError("slot model: slot must be positive and finite")
        lo, hi, rate = self.limits.u_min, self.limits.u_max, self.limits.du_max * self.slot
        object.__setattr__(self, "_bounds", (float(lo[0]), float(hi[0]), float(rate[0]),
                                             float(lo[1]), float(hi[1]), float(rate[1])))

    def rollout(self, start: Slot, v_cmd: float, w_cmd: float, slots: int) -> list[Slot]:
        """The ``slots`` slot ends reached from ``start`` under the commanded (v_cmd, w_cmd), by (S)
        (``toward`` and ``arc`` inlined: this is the planner's innermost loop)."""
        v_lo, v_hi, dv, w_lo, w_hi, dw = self._bounds
        dt = self.slot
        x, y, th, v, w = start
        vc = min(max(v_cmd, v_lo), v_hi)
        wc = min(max(w_cmd, w_lo), w_hi)
        out = []
        for _ in range(slots):
            v = min(max(vc, v - dv), v + dv)
            w = min(max(wc, w - dw), w + dw)
            half = 0.5 * w * dt
            chord = v * dt * (1.0 - half * half / 6.0 if abs(half) < _SMALL_TURN else math.sin(half) / half)
            mid = th + half
            x, y = x + chord * math.cos(mid), y + chord * math.sin(mid)
            th = math.remainder(th + w * dt, 2.0 * math.pi)
            out.append((x, y, th, v, w))
        return out

    def brake(self, start: Slot, max_slots: int = 10_000) -> list[Slot]:
        """Slots that bring ``start`` to rest as fast as the rate bounds allow (at least one)."""
        out = self.rollout(start, 0.0, 0.0, 1)
        while (out[-1][3] != 0.0 or out[-1][4] != 0.0) and len(out) < max_slots:
            out += self.rollout(out[-1], 0.0, 0.0, 1)
        return out


def steer(s: Slot, tx: float, ty: float, speed: float, gain: float) -> tuple[float, float]:
    """The command that drives from ``s`` toward the point (tx, ty) at ``speed`` (the RRT steering
    function): forward for ``speed`` >= 0 with e the bearing of the point from the heading, backward
    otherwise with e measured from the rear; omega = gain e, v = speed max(cos e, 0), so the robot
    turns first when the point lies to the side. (S) then bounds it."""
    e = math.atan2(ty - s[1], tx - s[0]) - s[2]
    if speed < 0:
        e -= math.pi
    e = math.remainder(e, 2.0 * math.pi)
    return speed * max(math.cos(e), 0.0), gain * e
