"""Interval sharing: the features kept in their intervals by inequality rows above the user,
with no activation function at all (QP only; the QP-native form of chapter 4's safe intervals)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..hqp import DEFAULT_SOLVER, HQPResult, solve_hqp
from ..task import interval, track

Array = NDArray[np.float64]


def qp_interval(v_op: Array, J: Array, s: Array, lower: Array, upper: Array, lam: float, lo: Array, hi: Array,
                metric: Array | None = None, solver: str = DEFAULT_SOLVER, warm=(), coupled=None) -> HQPResult:
    """The corridor features as interval tasks above the user, no activation function at all:
    lambda (s- - s) <= J u <= lambda (s+ - s), so no feature may leave [s-, s+]; below that
    the user's command, as closely as the intervals allow."""
    s = np.asarray(s, dtype=float)
    keep = interval("features", J, lam * (np.asarray(lower) - s), lam * (np.asarray(upper) - s), gain=lam)
    user = track("user", v_op, None if metric is None else np.asarray(metric, dtype=float))
    return solve_hqp([[keep], [user]], lo, hi, solver, warm=warm, coupled=coupled)
