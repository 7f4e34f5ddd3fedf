"""Policy blending, the arbitration of the shared-autonomy baseline (Dragan and Srinivasa, IJRR
2013, as personalrobotics/ada_assistance_policy uses it): all or nothing.

The robot's command toward the goal planned for replaces the user's when that goal leads the
runner-up of the posterior by more than ``POLICY_MARGIN``; otherwise the user drives alone:

    A = I   if p(goal) - max_{other} p > margin,   else A = 0,   u = (I - A) v_op + A v_r,

the linear form (7.7) with a binary A (exactly v_r or exactly v_op). Unlike (7.7)-(7.9) and
P_g of 7.2.3, neither the distance to danger nor a confidence scales it: the baseline assists
fully whenever it is sure enough of the goal, and never otherwise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

POLICY_MARGIN = 0.4  # p(top 1) - p(top 2) above which the robot takes over (ADA's default)


def posterior_margin(posterior, index: int) -> float:
    """p(index) - max of the others (p(index) alone when it is the only one): the lead of the
    chosen goal, which is p(top 1) - p(top 2) when the chosen goal is the most probable."""
    p = np.asarray(posterior, dtype=float).ravel()
    if p.size == 0 or not np.all(np.isfinite(p)) or not 0 <= index < p.size:
        raise ValueError("policy blending: a finite, non-empty posterior and a goal index inside it")
    others = np.delete(p, index)
    return float(p[index] - (others.max() if others.size else 0.0))


def policy_assistance(margin: float, m: int, threshold: float = POLICY_MARGIN) -> Array:
    """diag(A) of policy blending for m command components: ones above ``threshold``, else zeros."""
    return np.full(m, 1.0 if margin > threshold else 0.0)
