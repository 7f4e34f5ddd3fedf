"""The thesis's analytic blends of the user's command v_op with the robot's.

Projection (4.7) and its passive-haptics variant (4.10), the assisted doorway (4.13)-(4.16), and
the linear distance-to-danger sharing (7.7)-(7.9) with its uniform and confidence-scaled forms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..activation import assistance_level, danger_activation, intention_confidence, translational_assistance
from ..inverse import continuous_pinv
from ..checks import non_negative

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ProjectionBlend:
    """Result of (4.7): u = P v_op + v_r with v_r = -lambda J^(+H) e and P = I - J^(+H) J."""

    u: Array
    v_r: Array
    JpJ: Array  # J^(+H) J, the share of control the task takes (4.1.3)


def projection_blend(v_op: Array, J: Array, e: Array, h: Array, lam: float, v_f: Array | None = None,
                     plain: bool = False, metric: Array | None = None) -> ProjectionBlend:
    """(4.6)-(4.7), or (4.10) when ``v_f`` (the velocity the feedback force puts on the stick)
    is given: u = P (v_op - v_f) - lambda J^(+H) e.

    ``metric`` (diagonal, per command component) makes every pseudo-inverse in (4.4) the
    minimum-norm one for ||u||^2_M, i.e. J^(+H)_M = S (J S)^(+H) with S = M^(-1/2); the
    projector stays a projector, equals I at H = 0 and J^(+H) J = I at full rank whatever M.
    A metric heavy on v makes a partially active task correct with omega before it takes the
    user's forward speed away (see ``CorridorAssist.metric``). ``plain`` uses pinv(H J) H of
    (4.1) in place of J^(+H), whose jumps when a feature's activation leaves 0 the continuous
    inverse removes (kept for comparison)."""
    S = np.ones(J.shape[1]) if metric is None else 1.0 / np.sqrt(np.asarray(metric, dtype=float))
    Js = J * S
    Jp = np.linalg.pinv(np.diag(h) @ Js, rcond=1e-10) @ np.diag(h) if plain else continuous_pinv(Js, h)
    Jp = S[:, None] * Jp
    JpJ = Jp @ J
    P = np.eye(J.shape[1]) - JpJ
    v_r = -lam * (Jp @ e)
    user = v_op if v_f is None else v_op - v_f
    return ProjectionBlend(P @ user + v_r, v_r, JpJ)


def linear_blend(v_op: Array, v_r: Array, A: Array) -> Array:
    """(7.7): u = (I - A) v_op + A v_r for a diagonal A given by its diagonal."""
    A = np.asarray(A, dtype=float)
    return (1.0 - A) * v_op + A * v_r


def danger_assistance(d: float, d_min: float, d_max: float, uniform: bool = False, confidence: float = 1.0) -> Array:
    """diag(A) = (alpha_v, alpha_omega) from the distance to danger d, (7.8)-(7.9).

    ``uniform`` gives alpha_v = alpha_omega (the comparison of 7.3.1); ``confidence`` is P_g of
    7.2.3, which scales A so that the robot assists only when it trusts the predicted goal.
    """
    a_w = float(danger_activation(d, d_min, d_max))
    a_v = a_w if uniform else float(translational_assistance(a_w))
    return float(np.clip(confidence, 0.0, 1.0)) * np.array([a_v, a_w])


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


def doorway_blend(v_op: Array, omega_r: float, alpha: float) -> Array:
    """(4.13): v = exp(-alpha) v_op, omega = (1 - alpha) omega_op + alpha omega_r."""
    return np.array([np.exp(-alpha) * v_op[0], (1.0 - alpha) * v_op[1] + alpha * omega_r])
