"""A timed plan along a geometric path: the unicycle (1.1)-(1.2) driven along a polyline by pure
pursuit inside its velocity and acceleration bounds, as a :class:`qpctl.references.TimedPlan` whose
``commands[k]`` take ``poses[k]`` exactly to ``poses[k + 1]`` (``planners.riskrrt.motion``), so the
Kanayama tracker (``planners.riskrrt.tracking``) tracks it as it tracks a Risk-RRT branch.

Per slot of ``slot`` seconds: the robot's progress s along the path is its projection on the
polyline (never moving back), the pursued point lies ``lookahead`` metres further along it (the
path's end at most), the speed is the largest that can still stop at the end at the rate bound,
min(v_max, sqrt(2 a_max (L - s))), and the command steers toward the point (``motion.steer``; it
turns in place while the point's bearing is more than ``turn_in_place`` off the heading, so that
corners are not cut), then is bounded slot by slot ((S) of ``motion``). The plan ends ``horizon`` seconds on, or braked to rest
once the reference point is within ``arrive`` of the path's end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from qpctl.references.sources import TimedPlan

from .riskrrt.motion import Slot, SlotModel, steer

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Pursuit:
    """Pure pursuit of a path (module docstring): ``lookahead`` [m], ``steer_gain`` [1/s],
    ``slot`` and ``horizon`` [s], ``arrive`` [m], ``turn_in_place`` [rad]."""

    lookahead: float = 0.8
    steer_gain: float = 1.5
    slot: float = 0.1
    horizon: float = 6.0
    arrive: float = 0.1
    turn_in_place: float = 0.8

    def __post_init__(self) -> None:
        if not (self.lookahead > 0 and self.steer_gain > 0 and self.slot > 0 and self.horizon >= self.slot
                and self.arrive > 0 and 0 < self.turn_in_place <= math.pi):
            raise ValueError("pursuit: lookahead, steer_gain, slot, arrive > 0, horizon >= slot, "
                             "turn_in_place in (0, pi]")


def _progress(path: Array, cum: Array, x: float, y: float, s_min: float) -> float:
    """The arc length of the nearest point of the polyline at or beyond ``s_min``."""
    a, b = path[:-1], path[1:]
    ab = b - a
    den = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    w = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / den, 0.0, 1.0)
    s = np.maximum(cum[:-1] + w * np.sqrt(den), s_min)
    points = np.array([np.interp(s, cum, path[:, 0]), np.interp(s, cum, path[:, 1])]).T
    k = int(np.argmin(np.hypot(points[:, 0] - x, points[:, 1] - y)))
    return float(s[k])


def along(pursuit: Pursuit, model: SlotModel, start: Slot, path, t0: float, source: str) -> TimedPlan:
    """The timed plan from ``start`` (x, y, theta, v, omega) along ``path`` (K, 2), K >= 1, within
    the bounds of ``model`` (whose slot must be ``pursuit.slot``)."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    if p.shape[0] == 1:
        p = np.vstack([p, p])
    if abs(model.slot - pursuit.slot) > 1e-12:
        raise ValueError("pursuit: the slot model's slot must be the pursuit's")
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    length = float(cum[-1])
    v_max, a_max = float(model.limits.u_max[0]), float(model.limits.du_max[0])
    state, s, ends = start, 0.0, [start]
    for _ in range(int(math.floor(pursuit.horizon / pursuit.slot + 1e-9))):
        s = _progress(p, cum, state[0], state[1], s)
        if math.hypot(state[0] - p[-1, 0], state[1] - p[-1, 1]) <= pursuit.arrive:
            ends += model.brake(state)
            break
        target = min(s + pursuit.lookahead, length)
        tx, ty = float(np.interp(target, cum, p[:, 0])), float(np.interp(target, cum, p[:, 1]))
        speed = min(v_max, math.sqrt(2.0 * a_max * max(length - s, 0.0)))
        vc, wc = steer(state, tx, ty, speed, pursuit.steer_gain)
        if abs(math.remainder(math.atan2(ty - state[1], tx - state[0]) - state[2], 2 * math.pi)) > pursuit.turn_in_place:
            vc = 0.0
        state = model.rollout(state, vc, wc, 1)[0]
        ends.append(state)
    poses = np.array([e[:3] for e in ends], dtype=float)
    commands = np.array([e[3:] for e in ends[1:]], dtype=float).reshape(-1, 2)
    return TimedPlan(t0, pursuit.slot, commands, 1.0, source, poses)
