"""The QP recasts of the analytic blends, solved by the prioritised QP of :mod:`qpctl.hqp`.

Every form has the velocity box and the rate bounds as its hard level 0, so its output needs no
clamping afterwards; away from the bounds each reproduces its analytic counterpart (the
equivalences are tests in ``tests/test_blend_qp.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..hqp import DEFAULT_SOLVER, HQPResult, solve_hqp
from ..inverse import subsets
from ..task import Task, equality, interval, track

Array = NDArray[np.float64]

# weights below this drop a row: a zero weight leaves its slack free, the row does nothing
_ZERO_WEIGHT = 1e-12


def weighted_track(name: str, target: Array, weights: Array) -> Task | None:
    """u_j = target_j with weight w_j, for the components whose weight is not zero (None when
    none is left: a zero weight leaves its slack free, the row would do nothing)."""
    b = np.asarray(target, dtype=float)
    w = np.asarray(weights, dtype=float)
    if w.shape != b.shape:
        w = np.broadcast_to(w, b.shape)
    keep = w > _ZERO_WEIGHT
    if keep.all():
        return Task(name, np.eye(b.size), b, b, w)
    if not keep.any():
        return None
    return Task(name, np.eye(b.size)[keep], b[keep], b[keep], w[keep])


def blend_tasks(v_op: Array, v_r: Array, A: Array, metric: Array | None = None) -> list[Task]:
    """(7.7) as the tasks of one level: ||u - v_op||^2_(M (I - A)) + ||u - v_r||^2_(M A), whose
    unconstrained optimum is (I - A) v_op + A v_r for any metric M > 0; M only says how v and
    omega trade off when a higher level binds. The two tracks must share a level: a weighted
    track of v_r above the user's would be met exactly for any A > 0, and the command would
    jump as A leaves 0."""
    A = np.minimum(np.maximum(np.asarray(A, dtype=float), 0.0), 1.0)
    M = np.ones(A.size) if metric is None else np.asarray(metric, dtype=float)
    tasks = [t for t in (weighted_track("user", v_op, M * (1.0 - A)), weighted_track("robot", v_r, M * A))
             if t is not None]
    return tasks or [track("user", v_op)]  # empty only for a zero metric, which configs refuse


def qp_linear(v_op: Array, v_r: Array, A: Array, lo: Array, hi: Array, solver: str = DEFAULT_SOLVER,
              warm=()) -> HQPResult:
    """(7.7) as one level: min ||u - v_op||^2_(I - A) + ||u - v_r||^2_A under level 0, whose
    unconstrained optimum is exactly (I - A) v_op + A v_r."""
    return solve_hqp([blend_tasks(v_op, v_r, A)], lo, hi, solver, warm=warm)


def qp_guideline(safety: list[Task], task: list[Task], v_op: Array, v_r: Array, A: Array, lo: Array, hi: Array,
                 metric: Array | None = None, solver: str = DEFAULT_SOLVER, warm=()) -> HQPResult:
    """The order of chapter 8's guidelines as levels: (0) the robot's limits lo <= u <= hi;
    (1) ``safety``, the distance constraints to obstacles and social spaces; (2) ``task``, the
    task's own constraints (feature intervals); (3) the sharing (7.7) of :func:`blend_tasks`,
    v_r weighted by A (already scaled by the confidence P_g) and v_op by I - A. An empty
    level is skipped, so with nothing active the user's command is met within level 0."""
    levels = [lv for lv in (safety, task) if lv] + [blend_tasks(v_op, v_r, A, metric)]
    return solve_hqp(levels, lo, hi, solver, warm=warm)


def qp_doorway(v_op: Array, omega_r: float, alpha: float, lo: Array, hi: Array, solver: str = DEFAULT_SOLVER,
               warm=()) -> HQPResult:
    """(4.13) as (7.7)'s QP: v_r = (0, omega_r) with A = diag(1 - exp(-alpha), alpha) gives
    v = exp(-alpha) v_op and omega = (1 - alpha) omega_op + alpha omega_r away from the bounds."""
    A = np.array([1.0 - np.exp(-alpha), alpha])
    return qp_linear(v_op, np.array([0.0, omega_r]), A, lo, hi, solver, warm)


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


def qp_interval(v_op: Array, J: Array, s: Array, lower: Array, upper: Array, lam: float, lo: Array, hi: Array,
                metric: Array | None = None, solver: str = DEFAULT_SOLVER, warm=()) -> HQPResult:
    """The corridor features as interval tasks above the user, no activation function at all:
    lambda (s- - s) <= J u <= lambda (s+ - s), so no feature may leave [s-, s+]; below that
    the user's command, as closely as the intervals allow."""
    s = np.asarray(s, dtype=float)
    keep = interval("features", J, lam * (np.asarray(lower) - s), lam * (np.asarray(upper) - s), gain=lam)
    user = track("user", v_op, None if metric is None else np.asarray(metric, dtype=float))
    return solve_hqp([[keep], [user]], lo, hi, solver, warm=warm)
