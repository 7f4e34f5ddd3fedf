"""A holonomic agent's velocity as unicycle commands: the chair steered by a point ahead of its
axle (the footprint's centre by default), as reactive methods made for discs steer it.

The point c = p + d (cos theta, sin theta), d ahead of the axle midpoint p, moves at

    c_dot = v (cos theta, sin theta) + omega d (-sin theta, cos theta)

under the unicycle (1.1), so a wished velocity w of the point is met exactly by

    v = w . (cos theta, sin theta),    omega = w . (-sin theta, cos theta) / d,               (P)

(the feedback linearisation of a point off the axle, d > 0); the command is then bounded slot by
slot ((S) of ``planners.riskrrt.motion``: velocity box and rate bounds), so c follows w as far as
the bounds allow. A plan holds the point's wished velocity w, as the methods themselves assume it
held over their horizon, for ``hold`` seconds in slots of ``slot`` seconds: the commands are (P) at
each slot's start pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from qpctl.references.sources import TimedPlan
from qpctl.robots import Footprint

from ..riskrrt.motion import Slot, SlotModel
from ..riskrrt.walls import footprint_box

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PointAhead:
    """The steered point ``ahead`` metres in front of the axle (None: the footprint's centre), and
    the plan's ``slot`` and ``hold`` [s]."""

    ahead: float | None = None
    slot: float = 0.1
    hold: float = 1.0

    def __post_init__(self) -> None:
        if not ((self.ahead is None or self.ahead > 0) and self.slot > 0 and self.hold >= self.slot):
            raise ValueError("point ahead: ahead > 0, slot > 0 and hold >= slot")

    def distance(self, footprint: Footprint) -> float:
        """d: ``ahead``, or the footprint centre's distance ahead of the axle."""
        if self.ahead is not None:
            return float(self.ahead)
        d = float(footprint_box(footprint)[0][0])
        if not d > 0:
            raise ValueError("point ahead: the footprint's centre is not ahead of the axle; give ahead")
        return d


def point(s: Slot, d: float) -> tuple[float, float]:
    """c of the module docstring at the state ``s``."""
    return s[0] + d * math.cos(s[2]), s[1] + d * math.sin(s[2])


def point_velocity(s: Slot, d: float) -> tuple[float, float]:
    """c_dot of the module docstring at the state ``s`` (x, y, theta, v, omega)."""
    c, si = math.cos(s[2]), math.sin(s[2])
    return s[3] * c - s[4] * d * si, s[3] * si + s[4] * d * c


def commands_for(s: Slot, w: tuple[float, float], d: float) -> tuple[float, float]:
    """(P): the unicycle command that moves the point at ``w`` from the state ``s``."""
    c, si = math.cos(s[2]), math.sin(s[2])
    return w[0] * c + w[1] * si, (-w[0] * si + w[1] * c) / d


def plan_holding(model: SlotModel, start: Slot, d: float, wish: Callable[[int, Slot], tuple[float, float]],
                 slots: int, t0: float, source: str) -> TimedPlan:
    """The plan of ``slots`` slots whose command at slot k is (P) for ``wish(k, state)``, bounded by
    ``model``; ``poses[k]`` and ``commands[k]`` as a Risk-RRT branch's."""
    ends, state = [start], start
    for k in range(slots):
        vc, wc = commands_for(state, wish(k, state), d)
        state = model.rollout(state, vc, wc, 1)[0]
        ends.append(state)
    poses = np.array([e[:3] for e in ends], dtype=float)
    commands = np.array([e[3:] for e in ends[1:]], dtype=float).reshape(-1, 2)
    return TimedPlan(t0, model.slot, commands, 1.0, source, poses)


def as_start(state) -> Slot:
    """A finite state [x, y, theta] or [x, y, theta, v, omega] as a slot (at rest when 3-long)."""
    s = np.asarray(state, dtype=float).reshape(-1)
    if s.size not in (3, 5) or not np.all(np.isfinite(s)):
        raise ValueError("reactive: the state must be a finite [x, y, theta] or [x, y, theta, v, omega]")
    v, w = (float(s[3]), float(s[4])) if s.size == 5 else (0.0, 0.0)
    return float(s[0]), float(s[1]), math.remainder(float(s[2]), 2 * math.pi), v, w


def toward_goal(c: tuple[float, float], goal: Array, speed: float, decel: float) -> tuple[float, float]:
    """The preferred velocity of the point: toward the goal at ``speed``, slowed to stop at it at
    ``decel`` [m/s^2] (sqrt(2 a d))."""
    dx, dy = float(goal[0]) - c[0], float(goal[1]) - c[1]
    dist = math.hypot(dx, dy)
    if dist == 0.0:
        return 0.0, 0.0
    s = min(speed, math.sqrt(2.0 * decel * dist))
    return s * dx / dist, s * dy / dist
