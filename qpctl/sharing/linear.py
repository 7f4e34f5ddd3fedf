"""Linear sharing (7.7): u = (I - A) v_op + A v_r, with A from the distance to danger (7.8)-(7.9).

The analytic blend and its QP recast side by side: :func:`linear_blend` and :func:`qp_linear`
give the same command away from the bounds (tests/test_blend_qp.py). :func:`blend_tasks` is the
(7.7) level that every QP form with a reference ends with.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ..activation import danger_activation, translational_assistance
from ..hqp import DEFAULT_SOLVER, HQPResult, solve_hqp
from ..references.reference import weigh
from ..task import Task, track

Array = NDArray[np.float64]

# weights below this drop a row: a zero weight leaves its slack free, the row does nothing
_ZERO_WEIGHT = 1e-12


UNICYCLE = (True, False)  # which of (v, omega) is a translation


def danger_assistance(d: float, d_min: float, d_max: float, uniform: bool = False, confidence: float = 1.0,
                      translational=UNICYCLE) -> Array:
    """diag(A) from the distance to danger d, (7.8)-(7.9): alpha_v of (7.9) on the components
    that are translations (``translational``, one flag per command component: the robot's),
    alpha_omega of (7.8) on the others; (alpha_v, alpha_omega) for the unicycle.

    ``uniform`` gives alpha_v = alpha_omega (the comparison of 7.3.1); ``confidence`` is P_g of
    7.2.3, which scales A so that the robot assists only when it trusts the predicted goal (the
    controller applies P_g itself, :meth:`qpctl.references.Reference.weigh`, and leaves it 1).
    """
    a_w = float(danger_activation(d, d_min, d_max))
    a_v = a_w if uniform else float(translational_assistance(a_w))
    return weigh(confidence, np.where(translational, a_v, a_w))


def linear_blend(v_op: Array, v_r: Array, A: Array) -> Array:
    """(7.7): u = (I - A) v_op + A v_r for a diagonal A given by its diagonal."""
    A = np.asarray(A, dtype=float)
    return (1.0 - A) * v_op + A * v_r


def weighted_track(name: str, target: Array, weights: Array, rows: Array | None = None) -> Task | None:
    """u_j = target_j with weight w_j, for the components whose weight is not zero (None when
    none is left: a zero weight leaves its slack free, the row would do nothing); ``rows``: the
    rows selecting each target's component (default the identity: target_j is u_j's)."""
    b = np.asarray(target, dtype=float)
    w = np.asarray(weights, dtype=float)
    if w.shape != b.shape:
        w = np.broadcast_to(w, b.shape)
    E = np.eye(b.size) if rows is None else rows
    keep = w > _ZERO_WEIGHT
    if keep.all():
        return Task(name, E, b, b, w)
    if not keep.any():
        return None
    return Task(name, E[keep], b[keep], b[keep], w[keep])


def _per_component(x: Array, shape: tuple[int, ...]) -> Array:
    """A scalar A or metric stands for every component, as in linear_blend (broadcast only when
    needed: ``np.broadcast_to`` costs more than the rest of the level's arithmetic)."""
    return x if x.shape == shape else np.broadcast_to(x, shape)


@lru_cache(maxsize=8)
def _stacked_identity(m: int) -> Array:
    """[I; I] (2m, m), read-only: each target's row of (7.7)'s level (a Task copies its rows)."""
    E = np.tile(np.eye(m), (2, 1))
    E.setflags(write=False)
    return E


def blend_tasks(v_op: Array, v_r: Array, A: Array, metric: Array | None = None) -> list[Task]:
    """(7.7) as the tasks of one level: ||u - v_op||^2_(M (I - A)) + ||u - v_r||^2_(M A), whose
    unconstrained optimum is (I - A) v_op + A v_r for any metric M > 0; M only says how v and
    omega trade off when a higher level binds. The two tracks must share a level: a weighted
    track of v_r above the user's would be met exactly for any A > 0, and the command would
    jump as A leaves 0."""
    v_op = np.asarray(v_op, dtype=float)
    A = _per_component(np.minimum(np.maximum(np.asarray(A, dtype=float), 0.0), 1.0), v_op.shape)
    M = np.ones(A.size) if metric is None else _per_component(np.asarray(metric, dtype=float), v_op.shape)
    # the user's rows then the robot's, as one task: the same rows in the same order as two
    # weighted tracks, for one task's checks a tick instead of two
    target = np.concatenate([v_op, np.asarray(v_r, dtype=float)])
    blend = weighted_track("blend", target, np.concatenate([M * (1.0 - A), M * A]), _stacked_identity(A.size))
    return [blend] if blend is not None else [track("user", v_op)]  # None only for a zero metric, which configs refuse


def qp_linear(v_op: Array, v_r: Array, A: Array, lo: Array, hi: Array, solver: str = DEFAULT_SOLVER,
              warm=(), coupled=None) -> HQPResult:
    """(7.7) as one level: min ||u - v_op||^2_(I - A) + ||u - v_r||^2_A under level 0 (the box
    and the robot's ``coupled`` rows (G, h), when it has them), whose unconstrained optimum is
    exactly (I - A) v_op + A v_r, for any number of command components."""
    return solve_hqp([blend_tasks(v_op, v_r, A)], lo, hi, solver, warm=warm, coupled=coupled)
