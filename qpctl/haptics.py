"""Joystick force feedback proportional to the assistance, (4.8)-(4.10).

Joystick axes (figure 4.2): f_x pushes the stick forward (more v), f_y to the left (more omega).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .checks import non_negative, positive

Array = NDArray[np.float64]


def force_signs_printed(x_f: float, theta_m: float, x_f_star: float = 0.0, theta_m_star: float = 0.0) -> Array:
    """The sign table of F_max in (4.9), as printed (unit magnitudes)."""
    sx = -1.0 if x_f <= x_f_star else 1.0
    sy = -1.0 if theta_m > theta_m_star else 1.0
    return np.array([sx, sy])


def force_feedback_printed(JpJ: Array, x_f: float, theta_m: float, alpha_F: float, f_max: float,
                           theta_m_star: float = 0.0) -> Array:
    """(4.8): F = alpha_F J^(+H) J F_max with the signs of (4.9). The tests show these signs
    push the stick toward the wall in most active steps."""
    return alpha_F * JpJ @ (f_max * force_signs_printed(x_f, theta_m, 0.0, theta_m_star))


@dataclass(frozen=True)
class ForceParams:
    """alpha_F and f_max of 4.1.5 (0.7 x 3.3 N) and the cap of the force norm (2.2 N, [NAS95]).
    ``u_scale`` maps velocities to stick deflections (the command at full deflection)."""

    alpha_F: float = 0.7
    f_max: float = 3.3
    cap: float = 2.2
    u_scale: tuple[float, float] = (1.0, 1.0)
    stick_stiffness: float = 25.0  # N per unit deflection that hand and stick resist with

    def __post_init__(self) -> None:
        if len(self.u_scale) != 2 or not positive(self.u_scale):
            raise ValueError("force.u_scale: two positive numbers (v, omega at full deflection)")
        if not non_negative(self.alpha_F, self.f_max, self.cap, self.stick_stiffness):
            raise ValueError("force: alpha_F, f_max, cap and stick_stiffness must not be negative")


def force_feedback(u: Array, v_op: Array, share: float, params: ForceParams) -> Array:
    """Corrected (4.8): the size is alpha_F f_max times the share of control the task takes
    (``share``: the spectral norm of J^(+H) J, 0 when safe and 1 under full control), capped at
    ``cap``; the direction is that of the corrective velocity u - v_op in stick units, so the
    force always pushes the stick toward the command the robot applies. The size is also kept
    below ``stick_stiffness`` |u - v_op|, so a stick of that stiffness is never pushed past u
    (a full-size force on a small correction would overshoot it and flip back)."""
    correction = (np.asarray(u) - np.asarray(v_op)) / np.asarray(params.u_scale)
    norm = float(np.linalg.norm(correction))
    if norm < 1e-12 or share < 1e-12:
        return np.zeros(2)
    size = min(params.alpha_F * params.f_max * min(share, 1.0), params.cap, params.stick_stiffness * norm)
    return size * correction / norm


@dataclass(frozen=True)
class SpringJoystick:
    """A spring-centred stick held by a compliant hand, for the passive form (4.10).

    The stick settles where the hand spring (stiffness ``k_hand``, pulling toward the user's
    intended deflection) and the feedback force balance the centring spring ``k_stick``:
    x = (k_hand d + F) / (k_hand + k_stick), clipped to [-1, 1] per axis. Deflection maps to
    velocity through ``u_scale`` (the command at full deflection).
    """

    k_hand: float = 20.0
    k_stick: float = 5.0
    u_scale: tuple[float, float] = (1.0, 1.0)

    def deflection(self, intended: Array, force: Array) -> Array:
        x = (self.k_hand * np.asarray(intended) + np.asarray(force)) / (self.k_hand + self.k_stick)
        return np.clip(x, -1.0, 1.0)

    def intended_for(self, v_intended: Array) -> Array:
        """The hand deflection that gives ``v_intended`` with no force applied."""
        return np.asarray(v_intended) / np.asarray(self.u_scale) * (self.k_hand + self.k_stick) / self.k_hand

    def command(self, intended: Array, force: Array) -> tuple[Array, Array]:
        """(v_stick, v_f): the command the stick sends, and v_f of (4.10), the part of it that
        the feedback force alone caused."""
        scale = np.asarray(self.u_scale)
        v_stick = self.deflection(intended, force) * scale
        v_hand = self.deflection(intended, np.zeros(2)) * scale
        return v_stick, v_stick - v_hand
