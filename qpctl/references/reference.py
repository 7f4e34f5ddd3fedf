"""The reference value and the rules for trusting it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Reference:
    """The robot's wish v_r for this tick.

    ``t``: when it was computed [s, the controller's clock]; ``max_age``: how long it may be
    used after that [s] (a planner at 10 Hz under a 20 Hz loop states at least 0.1 s);
    ``confidence``: P_g of 7.2.3, how much the source trusts the goal v_r leads to;
    ``source``: a name for the faults and the log; ``margin``: for a source that chose the goal
    from a posterior, that goal's probability minus the best other one's (what policy blending
    thresholds, :mod:`qpctl.sharing.policy`), None otherwise."""

    v_r: Array
    t: float
    confidence: float = 1.0
    source: str = "reference"
    max_age: float = math.inf
    margin: float | None = None

    def weigh(self, assistance):
        """The assistance the controller gives this reference: P_g times the task's own."""
        return weigh(self.confidence, assistance)


def weigh(confidence: float, assistance):
    """P_g times the task's own assistance (7.2.3), P_g clipped to [0, 1]: the one place P_g
    is applied, for every mode that shares with a reference (:meth:`Reference.weigh`)."""
    return min(max(float(confidence), 0.0), 1.0) * assistance  # (not np.clip: microseconds on a scalar)


def trusted(ref: Reference | None, t: float, m: int | None = None) -> str | None:
    """None when ``ref`` may be used at time ``t``; otherwise the fault that says why not:
    ``stale_reference:<source>`` when older than its max_age (or stamped in the future),
    ``non_finite_reference:<source>`` when v_r, its stamp, P_g or its margin is not a finite number,
    ``bad_reference_shape:<source>`` when v_r is not one value per command component (m)."""
    if ref is None:
        return None
    try:
        v = np.asarray(ref.v_r, dtype=float)
        finite = (bool(np.isfinite(v).all()) and math.isfinite(ref.t) and math.isfinite(ref.confidence)
                  and (ref.margin is None or math.isfinite(ref.margin)))
    except (TypeError, ValueError):
        finite = False
    if not finite:
        return f"non_finite_reference:{ref.source}"
    if v.ndim != 1 or (m is not None and v.size != m):  # a (1,) v_r would broadcast over (v, omega)
        return f"bad_reference_shape:{ref.source}"
    if not 0.0 <= t - ref.t <= ref.max_age:
        return f"stale_reference:{ref.source}"
    return None
