"""Projection sharing (4.7): the user's command projected on the null space of the active
feature rows, plus the task's correction; the passive-haptics form (4.10).

The analytic blend and its QP recast side by side: :func:`projection_blend` with the
continuous inverse (4.4), and :func:`qp_projection`, the feature rows as a level above the user,
mixed over the subsets of (4.4). They agree away from the bounds (tests/test_blend_qp.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..hqp import DEFAULT_SOLVER, HQPResult, solve_hqp
from ..inverse import continuous_pinv, subsets
from ..task import equality, track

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


def qp_projection(v_op: Array, J: Array, e: Array, h: Array, lam: float, lo: Array, hi: Array,
                  metric: Array | None = None, solver: str = DEFAULT_SOLVER, warm=(),
                  velocity_box: tuple[Array, Array] | None = None) -> HQPResult:
    """(4.7) as two levels, the active feature rows J_P u = -lambda e_P above the user, blended
    over the subsets P of rows with the weights of (4.4).

    For binary activations one subset has weight 1 and the result is that two-level QP: the
    user's command projected on the null space of the active rows plus the task's correction,
    exactly (4.7) when no bound is active. For fractional ones the commands of the subsets are
    mixed as J^(+H) mixes their pseudo-inverses, which is (4.7) with the continuous inverse
    again (the blend is linear in J^(+H)), and continuous in h; a strict hierarchy with the
    fractional rows in it would instead jump as a row's activation leaves 0. The user level
    uses ``metric``.

    ``velocity_box`` (the velocity bounds alone) is where the subsets are solved when given; the
    mixture is then put into level 0 (lo, hi). Solving each subset in the rate box instead
    clips each one differently, and the mixture of clipped commands is no longer (4.7): in
    closed loop it settles into a limit cycle (seen in the assisted-corridor runs).
    """
    user = track("user", v_op, None if metric is None else np.asarray(metric, dtype=float))
    target = -lam * np.asarray(e, dtype=float)
    u = np.zeros(np.size(v_op))
    levels_out, spent, warm_out = None, 0.0, ()
    sub_lo, sub_hi = velocity_box if velocity_box is not None else (lo, hi)
    S = np.ones(np.size(v_op)) if metric is None else 1.0 / np.sqrt(np.asarray(metric, dtype=float))
    for weight, rows in subsets(np.asarray(h, dtype=float)):
        free = _unconstrained(v_op, J[rows], target[rows], S)
        if np.all(free >= sub_lo) and np.all(free <= sub_hi):
            u += weight * free  # the bounds do not bind: this is the two-level optimum itself
            continue
        feature = equality("features", J[rows], target[rows]) if rows.size else None
        r = solve_hqp(([[feature]] if feature is not None else []) + [[user]], sub_lo, sub_hi, solver, warm=warm)
        spent += r.solve_time
        if not r.ok:
            return r
        u += weight * r.u
        if levels_out is None or weight > 0.5:
            levels_out, warm_out = r.levels, r.warm
    return HQPResult(np.clip(u, lo, hi), levels_out or (), "optimal", spent, warm_out, unclipped=u)


def _unconstrained(v_op: Array, J: Array, b: Array, S: Array) -> Array:
    """The two-level optimum without bounds: J u = b in least squares, then ||u - v_op||_M with
    M = S^-2, i.e. v_op + S pinv(J S) (b - J v_op). When it lies in the box it is the QP's
    solution (the bounds are inactive at it), so no solver call is needed."""
    if J.shape[0] == 0:
        return np.asarray(v_op, dtype=float)
    return v_op + S * (np.linalg.pinv(J * S, rcond=1e-10) @ (b - J @ v_op))
