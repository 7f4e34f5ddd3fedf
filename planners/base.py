"""The ``Planner`` protocol: any motion planner that the controller can track.

A planner plans from a state, a goal and a snapshot of the surroundings within a time budget,
and gives a timed plan (:class:`qpctl.references.TimedPlan`: commands over time, with the P_g
of its goal). The controller never waits for it: the planner runs at its own rate, and a
:class:`qpctl.references.TrackedPlan` turns its latest plan into a reference each tick; a plan
not renewed goes stale (the controller then leaves the user in control, with a fault).

The protocol is structural: a planner is any object with this ``plan`` method, no subclass
needed (``tests/test_plugging_in.py``, README "Plugging in a planner").
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from qpctl.references.sources import TimedPlan

Array = NDArray[np.float64]


@runtime_checkable
class Planner(Protocol):
    def plan(self, state: Array, goal: Any, snapshot: Any, budget: float) -> TimedPlan:
        """``state``: what the planner plans from (a pose, a time stamp in ``snapshot``);
        ``goal``: where to (a pose, or what a servo law regulates to); ``snapshot``: the
        surroundings as perceived when planning (features, people, obstacles, and the time
        ``t``); ``budget``: seconds it may spend."""
        ...


__all__ = ["Planner", "TimedPlan"]
