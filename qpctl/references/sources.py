"""Reference sources anyone can plug in: the observation's own v_r, a callable, a tracked plan.

A source is any callable ``tick -> Reference | None`` (:class:`ReferenceSource`); ``tick`` is the
controller's :class:`qpctl.tick.Tick` (time, period, the user's limited command, the
observation, the last command). None means the source has nothing this tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from .reference import Reference

Array = NDArray[np.float64]


class ReferenceSource(Protocol):
    def __call__(self, tick) -> Reference | None: ...


SLOT_EPS = 1e-9  # of a slot: a time this near a slot's start is in it


@dataclass(frozen=True)
class FromObservation:
    """The reference the observation carries: ``Observation.reference`` when given, else the
    bare ``Observation.v_r`` stamped ``v_r_t`` (this tick's time when None) with P_g
    ``Observation.confidence``, trusted for ``max_age`` seconds."""

    max_age: float

    def __call__(self, tick) -> Reference | None:
        obs = tick.obs
        if obs.reference is not None:
            return obs.reference
        if obs.v_r is None:
            return None
        stamp = obs.t if obs.v_r_t is None else obs.v_r_t
        return Reference(np.asarray(obs.v_r, dtype=float), stamp, obs.confidence, "observation", self.max_age)


@dataclass(frozen=True)
class FromCallable:
    """Any function of the tick's state to v_r (a planner of one's own, a teleoperation
    link, a learnt policy), computed now, so its age is 0."""

    fn: Callable[[object], Array]
    source: str = "callable"
    confidence: float = 1.0

    def __call__(self, tick) -> Reference | None:
        v = self.fn(tick)
        return None if v is None else Reference(np.asarray(v, dtype=float), tick.t, self.confidence, self.source)


@dataclass(frozen=True)
class TimedPlan:
    """A plan as commands over time: ``commands[k]`` is to be applied over
    [t0 + k dt, t0 + (k + 1) dt). What a :class:`planners.base.Planner` returns."""

    t0: float
    dt: float
    commands: Array  # (n, m)
    confidence: float = 1.0  # P_g of the goal the plan leads to
    source: str = "planner"
    poses: Array | None = None  # (n + 1, 3), optional, for display and for trackers of poses
    margin: float | None = None  # the goal's posterior lead over the runner-up (Reference.margin)

    def sample(self, t: float) -> Reference | None:
        """The command due at ``t`` as a Reference stamped with its own slot's start, valid for
        one slot: past the plan's end the last command ages and becomes stale, before its
        start there is nothing yet. A tick a rounding error before a slot's start belongs to
        that slot, stamped t: never a stamp in the tick's future (which the controller refuses)."""
        n = len(self.commands)
        if n == 0 or not math.isfinite(t) or t < self.t0:
            return None
        # (a tick on a slot's boundary, 2.1 // 0.1 = 20.0, belongs to the slot it starts)
        k = min(int(math.floor((t - self.t0) / self.dt + SLOT_EPS)), n - 1)
        return Reference(np.asarray(self.commands[k], dtype=float), min(self.t0 + k * self.dt, t), self.confidence,
                         self.source, self.dt, self.margin)


@dataclass
class TrackedPlan:
    """A planner's latest plan, tracked: the planner (at its own rate, never waited for) sets
    ``plan``; each tick samples it. A plan the planner stopped renewing goes stale one slot
    after its end."""

    plan: TimedPlan | None = field(default=None)

    def __call__(self, tick) -> Reference | None:
        return None if self.plan is None else self.plan.sample(tick.t)
