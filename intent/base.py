"""The ``GoalPredictor`` protocol: from the state, the user's command and the surroundings to a
short-term goal with its posterior and the confidence P_g of 7.2.3.

P_g reaches the controller with the reference planned toward the goal
(:class:`qpctl.references.Reference` ``confidence``, or ``TimedPlan.confidence``), where it
scales the assistance in one place (:func:`qpctl.references.reference.weigh`).

``Surroundings`` is what a predictor may look at besides the state and the command: the time,
the goals the scenario knows (doors, meeting points), and a ``FreeSpace`` test of where the
chair can be. Building that test (walls, personal spaces, O-spaces) is the planners' business
(:class:`planners.free_space.ChairFreeSpace`); intent sees only the protocol, so that it imports
nothing above ``qpctl`` (ARCHITECTURE.md, layers).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ShortTermGoal:
    """``pose``: the predicted goal (x, y, theta); ``posterior``: the probabilities of the
    candidate goals (7.1) / (8.7), the chosen one among them; ``confidence``: P_g (7.2.3).

    ``candidates`` (n, 3): the goals the posterior is over; ``index``: the chosen one's row
    (-1 when there is no candidate and the goal is the chair's own pose); ``known`` (n,): which
    candidates are known goals (the rest are random goals of figure 7.2); ``event``: why this
    goal: ``"predicted"`` (a new prediction), ``"kept"`` (the held goal, still in range),
    ``"zero_joystick"`` (no direction: the previous goal kept), ``"no_candidate"`` (nothing to
    choose from: the pose itself, P_g = 0)."""

    pose: Array
    posterior: Array
    confidence: float
    candidates: Array | None = None  # (n, 3) the goals the posterior is over
    index: int = 0
    known: NDArray[np.bool_] | None = None
    event: str = "predicted"


@runtime_checkable
class FreeSpace(Protocol):
    def __call__(self, state: Array, poses: Array) -> NDArray[np.bool_]:
        """(N,) whether the chair, now at ``state`` (x, y, theta), can be at each of ``poses``
        (N, 3): its footprint there meets no obstacle and enters no social space, and it can
        see the pose from where it stands."""
        ...


@dataclass(frozen=True)
class Surroundings:
    """``t``: time [s]; ``known_goals`` (k, 3): goals the scenario knows at this time (doors,
    meeting points of ``qpctl.fformation``, learned frequent goals), added to the predictor's
    own; ``free``: where the chair can be (None: everywhere)."""

    t: float = 0.0
    known_goals: Array = field(default_factory=lambda: np.zeros((0, 3)))
    free: FreeSpace | None = None


@runtime_checkable
class GoalPredictor(Protocol):
    def predict(self, state: Array, v_op: Array, surroundings: Any) -> ShortTermGoal: ...
