"""The ``GoalPredictor`` protocol: from the state, the user's command and the surroundings to a
short-term goal with its posterior and the confidence P_g of 7.2.3.

P_g reaches the controller with the reference planned toward the goal
(:class:`qpctl.references.Reference` ``confidence``, or ``TimedPlan.confidence``), where it
scales the assistance in one place (:func:`qpctl.references.reference.weigh`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ShortTermGoal:
    """``pose``: the predicted goal (x, y, theta); ``posterior``: the probabilities of the
    candidate goals (7.1) / (8.7), the chosen one among them; ``confidence``: P_g (7.2.3)."""

    pose: Array
    posterior: Array
    confidence: float
    candidates: Array | None = None  # (n, 3) the goals the posterior is over


@runtime_checkable
class GoalPredictor(Protocol):
    def predict(self, state: Array, v_op: Array, surroundings: Any) -> ShortTermGoal: ...
