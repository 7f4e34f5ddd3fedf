"""Lexicographic (strict-priority) QP over qpsolvers: the cascade of Kanoun et al. 2011.

Level 0 is the hard box lo <= u <= hi (the velocity bounds intersected with the rate bounds
around u_prev, :meth:`qpctl.robot.Limits.level0_box`, never empty). Level p >= 1 is a list of
tasks; with one slack w_i per row it solves

    min  sum_i rho_i w_i^2 + eps ||u||^2        (rho scaled so that its largest is 1)
    s.t. lo <= u <= hi,  lower_i <= a_i u - w_i <= upper_i   (rows of level p),
         every row of a higher level kept within its optimal slack (plus a tolerance),

so a lower level can never make a higher one worse: a higher row that was met stays met (as an
inequality, not an equality, which leaves lower levels the freedom an interval allows), and
one that could not be met keeps the violation it had. ``eps`` (REGULARISATION) only makes each
level's solution unique: it acts only on the directions the level leaves free (curvature
below WEAK_CURVATURE), so a level that fixes u is solved without bias.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import qpsolvers
from numpy.typing import ArrayLike, NDArray

from .task import Task

Array = NDArray[np.float64]

REGULARISATION = 1e-9
WEAK_CURVATURE = 1e-6  # a level's curvature below this (weights scaled to 1) counts as free
SOLVERS = ("daqp", "quadprog", "osqp", "proxqp", "clarabel")
DEFAULT_SOLVER = "quadprog"
FALLBACK_SOLVERS = ("daqp", "quadprog", "clarabel")
# how far a higher level's row may move beyond its optimal slack: the solvers' accuracy
SLACK_ABS_TOL = 1e-10
SLACK_REL_TOL = 1e-8
# tightened tolerances: OSQP at its defaults can call an infeasible point solved (osqp#273)
_SOLVER_OPTIONS = {
    "osqp": dict(eps_abs=1e-10, eps_rel=1e-10, polish=True, max_iter=20000, verbose=False),
    "proxqp": dict(eps_abs=1e-10, eps_rel=0.0, verbose=False),
    "clarabel": dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, verbose=False),
}


@dataclass(frozen=True)
class LevelResult:
    names: tuple[str, ...]
    slack: Array  # the optimal slack of each row of the level
    residual: float  # sqrt(sum rho w^2): the level's weighted residual


@dataclass(frozen=True)
class HQPResult:
    u: Array
    levels: tuple[LevelResult, ...]
    status: str  # "optimal", or "failed: <why>" (u is then the box point nearest u_ref)
    solve_time: float  # seconds spent inside the solver calls
    warm: tuple[Array, ...] = ()  # each level's primal solution, to warm-start the next tick
    unclipped: Array | None = None  # for a mixture of solutions: the mixture before level 0

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


class SolverError(RuntimeError):
    pass


def _rows(tasks: Sequence[Task]) -> tuple[Array, Array, Array, Array, tuple[str, ...]]:
    A = np.vstack([t.A for t in tasks])
    lo = np.concatenate([t.lower for t in tasks])
    hi = np.concatenate([t.upper for t in tasks])
    w = np.concatenate([t.weights for t in tasks])
    return A, lo, hi, w, tuple(t.name for t in tasks)


def _two_sided(A: Array, lo: Array, hi: Array) -> tuple[Array, Array]:
    """G x <= h rows for lo <= A x <= hi, dropping the infinite sides."""
    up, dn = np.isfinite(hi), np.isfinite(lo)
    return np.vstack([A[up], -A[dn]]), np.concatenate([hi[up], -lo[dn]])


def _solve(P, q, G, h, lb, ub, solver: str, initvals) -> Array:
    problem = qpsolvers.Problem(P, q, G if G.size else None, h if h.size else None, lb=lb, ub=ub)
    kwargs = dict(_SOLVER_OPTIONS.get(solver, {}))
    if initvals is not None and solver in ("osqp", "proxqp"):
        kwargs["initvals"] = initvals
    sol = qpsolvers.solve_problem(problem, solver=solver, **kwargs)
    if sol.x is None or not sol.found or not np.all(np.isfinite(sol.x)):
        raise SolverError(f"{solver} found no solution")
    return np.asarray(sol.x, dtype=float)


def _solve_robustly(P, q, G, h, lb, ub, solver: str, initvals) -> Array:
    """``solver`` first; an active-set solver can refuse a level whose feasible set is a sliver
    (a higher level held at a vertex of the box), so the other dense solver and then an
    interior-point one get a try before the level counts as failed."""
    errors = []
    for name in dict.fromkeys((solver,) + FALLBACK_SOLVERS):
        try:
            return _solve(P, q, G, h, lb, ub, name, initvals if name == solver else None)
        except Exception as exc:  # noqa: BLE001 - a solver's own exception is one more failure
            errors.append(f"{name}: {exc}")
    raise SolverError("; ".join(errors))


def _regularised(H: Array, eps: float) -> Array:
    """H + eps on the directions H leaves (nearly) free only: a uniform eps I would bias a
    level whose rows fix u, by eps / sigma_min^2 along a weak direction, for nothing."""
    lam, V = np.linalg.eigh(H)
    return (V * (lam + np.where(lam < WEAK_CURVATURE, eps, 0.0))) @ V.T


def _level_problem(A, l_, h_, rho, fixed_G, fixed_h, lo, hi, regularisation):
    """The QP of one level over x = (u, w): w are the slacks of its interval rows; its equality
    rows enter the objective directly (their slack is a u - b), so the problem has no equality
    constraints, which an active-set solver finds degenerate next to a tiny regularisation."""
    n = lo.size
    eq = l_ == h_
    Ae, be, re = A[eq], l_[eq], rho[eq]
    Ai = A[~eq]
    k = Ai.shape[0]
    Gc, hc = _two_sided(np.hstack([Ai, -np.eye(k)]), l_[~eq], h_[~eq])
    G = np.vstack([np.hstack([fixed_G, np.zeros((fixed_G.shape[0], k))]), Gc])
    h = np.concatenate([fixed_h, hc])
    P = np.zeros((n + k, n + k))
    P[:n, :n] = _regularised((Ae.T * re) @ Ae, regularisation)
    P[n:, n:] = np.diag(rho[~eq])
    q = np.concatenate([-(Ae.T * re) @ be, np.zeros(k)])
    lb = np.concatenate([lo, np.full(k, -np.inf)])
    ub = np.concatenate([hi, np.full(k, np.inf)])
    return P, q, G, h, lb, ub


def solve_hqp(
    levels: Sequence[Sequence[Task]],
    lo: ArrayLike,
    hi: ArrayLike,
    solver: str = DEFAULT_SOLVER,
    regularisation: float = REGULARISATION,
    warm: Sequence[Array] = (),
) -> HQPResult:
    """Solve the levels in order under the box lo <= u <= hi (level 0).

    Empty levels are skipped. Components the box pins (lo == hi, as when level 0 collapses to
    the fallback point) are substituted before solving. The returned u is always inside the
    box: on a solver failure it is the box point nearest the origin, or the last level's
    solution, and ``status`` says what failed (the controller then falls back to its safe
    command).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r} is not one of {', '.join(SOLVERS)}")
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    free = hi - lo > 1e-12
    pinned = np.where(free, 0.0, lo)
    n = int(free.sum())
    fixed_G, fixed_h = np.zeros((0, n)), np.zeros(0)
    results: list[LevelResult] = []
    primal: list[Array] = []
    u = np.clip(np.zeros(lo.size), lo, hi)
    spent = 0.0
    for p, tasks in enumerate(t for t in levels if len(t)):
        A_full, l_full, h_full, rho_raw, names = _rows(tasks)
        shift = A_full @ pinned
        A, l_, h_ = A_full[:, free], l_full - shift, h_full - shift
        if n:
            P, q, G, h, lb, ub = _level_problem(A, l_, h_, rho_raw / rho_raw.max(), fixed_G, fixed_h,
                                                lo[free], hi[free], regularisation)
            init = warm[p] if p < len(warm) and warm[p].shape == q.shape else None
            t0 = time.perf_counter()
            try:
                x = _solve_robustly(P, q, G, h, lb, ub, solver, init)
            except SolverError as exc:
                return HQPResult(u, tuple(results), f"failed: level {p + 1}: {exc}", spent + time.perf_counter() - t0)
            spent += time.perf_counter() - t0
            u = pinned.copy()
            u[free] = np.clip(x[:n], lo[free], hi[free])
            primal.append(x)
        y = A_full @ u
        slack = y - np.clip(y, l_full, h_full)
        tol = SLACK_ABS_TOL + SLACK_REL_TOL * np.abs(slack)
        # hold this level at its optimum: relax each bound by the slack it needed, no more
        # (a row that does not touch the free components constrains nothing)
        # (a row that does not touch the free components constrains nothing); rows are scaled to
        # unit norm, which keeps a tiny row from making the next problem badly conditioned
        norm = np.linalg.norm(A, axis=1)
        live = norm > 1e-12
        s_ = norm[live]
        Gf, hf = _two_sided(A[live] / s_[:, None], (l_ + np.minimum(slack, 0.0) - tol)[live] / s_,
                            (h_ + np.maximum(slack, 0.0) + tol)[live] / s_)
        fixed_G, fixed_h = np.vstack([fixed_G, Gf]), np.concatenate([fixed_h, hf])
        results.append(LevelResult(names, slack, float(np.sqrt(rho_raw @ slack**2))))
    return HQPResult(u, _at(levels, u), "optimal", spent, tuple(primal))


def _at(levels: Sequence[Sequence[Task]], u: Array) -> tuple[LevelResult, ...]:
    """Every level's slacks and residual at the final command (a lower level may move a higher
    one within its tolerance)."""
    out = []
    for tasks in (t for t in levels if len(t)):
        _, _, _, rho, names = _rows(tasks)
        slack = np.concatenate([t.violation(u) for t in tasks])
        out.append(LevelResult(names, slack, float(np.sqrt(rho @ slack**2))))
    return tuple(out)
