"""Doorway sharing (4.13)-(4.16): the forward speed scaled by exp(-alpha), omega blended with
the doorway law's by alpha = alpha_I alpha_L.

The analytic blend and its QP recast side by side: :func:`doorway_blend` and :func:`qp_doorway`
((4.13) as the QP of (7.7) with v_r = (0, omega_r)) agree away from the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..activation import assistance_level, intention_confidence
from ..checks import non_negative
from ..hqp import DEFAULT_SOLVER, HQPResult
from .linear import qp_linear

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DoorwayAssistParams:
    """(4.15)-(4.16): alpha_I ramps from 0 at r_s to 1 at r_u; alpha_L = 1 - exp(-g |e|)."""

    r_s: float = 0.8
    r_u: float = 0.1
    g: float = 2.0

    def __post_init__(self) -> None:
        if not (0 <= self.r_u < self.r_s) or not non_negative(self.g):
            raise ValueError("doorway_assist: need 0 <= r_u < r_s and g >= 0")


def doorway_alpha(r: float, error: float, hold: float | None, params: DoorwayAssistParams) -> tuple[float, float, float]:
    """(alpha, alpha_I, alpha_L) of (4.14)-(4.16) for one doorpost.

    ``hold`` is alpha_L latched when r reached m (4.16); None while r > m.
    """
    a_i = float(intention_confidence(r, params.r_s, params.r_u))
    a_l = float(assistance_level(error, params.g)) if hold is None else hold
    return a_i * a_l, a_i, a_l


def doorway_weights(alpha: float) -> Array:
    """diag(A) of (4.13) read as (7.7) with v_r = (0, omega_r): (1 - exp(-alpha), alpha)."""
    return np.array([1.0 - np.exp(-alpha), alpha])


def doorway_blend(v_op: Array, omega_r: float, alpha: float) -> Array:
    """(4.13): v = exp(-alpha) v_op, omega = (1 - alpha) omega_op + alpha omega_r."""
    return np.array([np.exp(-alpha) * v_op[0], (1.0 - alpha) * v_op[1] + alpha * omega_r])


def qp_doorway(v_op: Array, omega_r: float, alpha: float, lo: Array, hi: Array, solver: str = DEFAULT_SOLVER,
               warm=(), coupled=None) -> HQPResult:
    """(4.13) as (7.7)'s QP: v_r = (0, omega_r) with A = diag(1 - exp(-alpha), alpha) gives
    v = exp(-alpha) v_op and omega = (1 - alpha) omega_op + alpha omega_r away from the bounds."""
    return qp_linear(v_op, np.array([0.0, omega_r]), doorway_weights(alpha), lo, hi, solver, warm, coupled)
