"""A planner in a receding loop on a simulated clock: a plan every ``period`` seconds, each
delivered ``budget`` seconds after the snapshot it was planned from, and tracked meanwhile.

A planner in its own process (``planners.process``) plans from the snapshot at t and its plan
reaches the controller when the planning is done. A simulation that runs the planner in its own
process instead, so that the simulated clock does not depend on the machine, reproduces that by
holding each plan back for ceil(budget / dt) control ticks (at least one: a plan is never used on
the tick whose snapshot it was planned from). :class:`DelayedTracker` is that hold and the
Kanayama tracker (``planners.riskrrt.tracking``, Kanayama et al. 1991) that turns the plan in use
into bounded commands; the crowd episodes (``planners.crowds.episode``) and the simulator's
navigation runs (``sim.planning``) share it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from qpctl.references.sources import TimedPlan
from qpctl.robots import Limits

from .riskrrt.tracking import KanayamaTracker

Array = NDArray[np.float64]

_ROUNDING = 1e-9  # a budget that is a whole number of ticks within rounding takes that many


@dataclass(frozen=True)
class Schedule:
    """How a planner is run: a plan every ``period`` seconds with ``budget`` seconds each."""

    period: float
    budget: float

    def __post_init__(self) -> None:
        if not (self.period > 0 and self.budget >= 0):
            raise ValueError("schedule: period > 0 and budget >= 0")

    def every(self, dt: float) -> int:
        """Control ticks of ``dt`` between two plans (at least one)."""
        return max(int(round(self.period / dt)), 1)

    def latency(self, dt: float) -> int:
        """Control ticks from a snapshot to its plan's delivery: ceil(budget / dt), at least one."""
        return max(int(math.ceil(self.budget / dt - _ROUNDING)), 1)


@dataclass
class DelayedTracker:
    """Plans submitted at tick k reach the tracker at tick k + ``schedule.latency(dt)``; the
    tracker follows the latest delivered one within ``limits`` (module docstring)."""

    schedule: Schedule
    dt: float
    limits: Limits
    tracker: KanayamaTracker = field(init=False)
    _pending: list[tuple[int, TimedPlan]] = field(init=False, default_factory=list)

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ValueError("delayed tracker: dt must be positive")
        self.tracker = KanayamaTracker(limits=self.limits)

    def due(self, k: int) -> bool:
        """A plan is due from the snapshot of tick k."""
        return k % self.schedule.every(self.dt) == 0

    def submit(self, k: int, plan: TimedPlan) -> None:
        """The plan planned from the snapshot of tick k."""
        self._pending.append((k + self.schedule.latency(self.dt), plan))

    def deliver(self, k: int) -> None:
        """Hand the tracker every plan due by tick k (the latest one wins)."""
        while self._pending and self._pending[0][0] <= k:
            self.tracker.plan = self._pending.pop(0)[1]

    def drop(self) -> None:
        """Forget the plan in use and those on their way (a planner that failed)."""
        self._pending.clear()
        self.tracker.plan = None

    @property
    def plan(self) -> TimedPlan | None:
        """The plan in use."""
        return self.tracker.plan

    def command(self, k: int, pose: Array, t: float, u_prev: Array) -> tuple[Array, float] | None:
        """Tick k at time t: deliver what is due, then the tracker's bounded command and the slot
        start it tracks; None without a plan (none yet, or not started)."""
        self.deliver(k)
        return self.tracker.command(pose, t, u_prev, self.dt)
