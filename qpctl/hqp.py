"""Lexicographic (strict-priority) QP over qpsolvers: the cascade of Kanoun et al. 2011.

Level 0 is the hard box lo <= u <= hi (the velocity bounds intersected with the rate bounds
around u_prev, :meth:`qpctl.robot.Limits.level0_box`, never empty). Level p >= 1 is a list of
tasks; with one slack w_i per row it solves

    min  sum_i rho_i w_i^2 + eps ||u||^2        (rho scaled so that its largest is 1)
    s.t. lo <= u <= hi,  lower_i <= a_i u - w_i <= upper_i   (rows of level p),
         every row of a higher level kept within its optimal slack (plus a tolerance),

so a lower level can never make a higher one worse: a higher row that was met stays met (as an
inequality, not an equality, which leaves lower levels the freedom an interval allows), and
one that could not be met keeps the violation it had. The holds carry a tolerance for the
solvers' accuracy; a level whose solution still raises a higher level's residual r by more
than PRIORITY_ABS + PRIORITY_REL r is rejected and the cascade keeps the higher command. ``eps`` (REGULARISATION) only makes each
level's solution unique: it acts only on the directions the level leaves free (curvature
below WEAK_CURVATURE), so a level that fixes u is solved without bias.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import qpsolvers
import quadprog
from qpsolvers.warnings import SparseConversionWarning
from numpy.typing import ArrayLike, NDArray

from .task import Task

Array = NDArray[np.float64]

REGULARISATION = 1e-11
WEAK_CURVATURE = 1e-10  # a level's curvature below this (weights scaled to 1) counts as free
SOLVERS = ("daqp", "quadprog", "osqp", "proxqp", "clarabel")
DEFAULT_SOLVER = "quadprog"
FALLBACK_SOLVERS = ("daqp", "quadprog", "clarabel")
# how far a higher level's row may move beyond its optimal slack: the solvers' accuracy
SLACK_ABS_TOL = 1e-10
SLACK_REL_TOL = 1e-8
# the guarantee: a lower level never raises a higher one's residual r by more than this
PRIORITY_ABS = 5e-10
PRIORITY_REL = 5e-8
# tightened tolerances: OSQP at its defaults can call an infeasible point solved (osqp#273)
SOLVER_OPTIONS = {
    # DAQP's default primal tolerance (1e-6) lets a held row move by that much
    "daqp": dict(primal_tol=1e-12),
    "osqp": dict(eps_abs=1e-10, eps_rel=1e-10, polishing=True, max_iter=20000, verbose=False),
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
    status: str  # "optimal", or "failed: <why>" (u is then the last good level's, or the box point nearest 0)
    solve_time: float  # seconds spent inside the solver calls
    warm: tuple[Array, ...] = ()  # each level's primal solution, to warm-start the next tick
    unclipped: Array | None = None  # for a mixture of solutions: the mixture before level 0
    truncated_at: int | None = None  # a level no solver could solve within the holds: from it on, kept

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


class SolverError(RuntimeError):
    """Every solver tried refused a level."""


@dataclass(frozen=True)
class _Stack:
    """Every row of every level, one level after another (a level's arrays are views), so that
    the checks on all levels at once cost one product instead of one per level."""

    A: Array
    lower: Array
    upper: Array
    rho: Array  # the tasks' weights
    starts: Array  # first row of each level
    names: tuple[tuple[str, ...], ...]

    @classmethod
    def of(cls, levels: Sequence[Sequence[Task]]) -> _Stack | None:
        """The stack of ``levels`` (read once: any iterable of task lists), None without rows."""
        tasks, starts, names, rows = [], [], [], 0
        for lv in levels:
            k = sum(t.A.shape[0] for t in lv)
            if k:  # a level without rows does nothing: dropped
                tasks += lv
                starts.append(rows)
                names.append(tuple(t.name for t in lv))
                rows += k
        if not tasks:
            return None
        if len(tasks) == 1:
            t = tasks[0]
            return cls(t.A, t.lower, t.upper, t.weights, np.array(starts), tuple(names))
        return cls(np.vstack([t.A for t in tasks]), np.concatenate([t.lower for t in tasks]),
                   np.concatenate([t.upper for t in tasks]), np.concatenate([t.weights for t in tasks]),
                   np.array(starts), tuple(names))

    def level(self, p: int) -> tuple[Array, Array, Array, Array]:
        s, e = self.bounds(p)
        return self.A[s:e], self.lower[s:e], self.upper[s:e], self.rho[s:e]

    def bounds(self, p: int) -> tuple[int, int]:
        return int(self.starts[p]), int(self.starts[p + 1]) if p + 1 < len(self.starts) else len(self.rho)

    def slack(self, u: Array) -> Array:
        """Every row's slack at u: its distance outside its interval."""
        y = self.A @ u
        return y - np.minimum(np.maximum(y, self.lower), self.upper)

    def residuals(self, w: Array) -> Array:
        """Each level's weighted residual sqrt(sum rho w^2) for the slacks w."""
        return np.sqrt(np.add.reduceat(self.rho * w * w, self.starts))

    def results(self, w: Array) -> tuple[LevelResult, ...]:
        res = self.residuals(w)
        return tuple(LevelResult(self.names[p], w[slice(*self.bounds(p))], float(res[p])) for p in range(len(res)))


@contextmanager
def quiet_stdout():
    """OSQP 1.x prints a polishing note from C whatever its ``verbose``: hide fd 1 meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _solve(P, q, G, h, solver: str, initvals) -> Array:
    if solver == "quadprog":
        return _quadprog(P, q, G, h)
    problem = qpsolvers.Problem(P, q, G, h)
    kwargs = dict(SOLVER_OPTIONS.get(solver, {}))
    if initvals is not None and solver in ("osqp", "proxqp", "daqp"):  # quadprog and clarabel have none
        kwargs["initvals"] = initvals
    if solver in ("daqp", "proxqp"):
        sol = qpsolvers.solve_problem(problem, solver=solver, **kwargs)
    else:
        # (the redirection costs about as much as a small solve: only OSQP needs it)
        with warnings.catch_warnings(), quiet_stdout() if solver == "osqp" else nullcontext():
            # dense matrices are what these problems are; qpsolvers converts them for osqp and
            # clarabel, and says so
            warnings.simplefilter("ignore", SparseConversionWarning)
            warnings.simplefilter("ignore", UserWarning)  # clarabel's "AlmostSolved": sol.found says it
            sol = qpsolvers.solve_problem(problem, solver=solver, **kwargs)
    if sol.x is None or not sol.found or not np.all(np.isfinite(sol.x)):
        raise SolverError(f"{solver} found no solution")
    return np.asarray(sol.x, dtype=float)


def _quadprog(P, q, G, h) -> Array:
    """quadprog called as qpsolvers calls it (min 1/2 x'Px + q'x s.t. G x <= h is its
    max -1/2 x'Px - q'x s.t. -G x >= -h), without the checks and conversions around the call,
    which cost as much as the solve on these small problems."""
    try:
        x = quadprog.solve_qp(P, -q, -G.T, -h)[0]
    except ValueError as exc:  # "constraints are inconsistent", "matrix G is not positive definite"
        raise SolverError(f"quadprog found no solution: {exc}") from None
    if not np.isfinite(x.sum()):
        raise SolverError("quadprog found no solution")
    return x


def _solve_robustly(P, q, G, h, solver: str, initvals) -> Array:
    """``solver`` first; an active-set solver can refuse a level whose feasible set is a sliver
    (a higher level held at a vertex of the box), so the other dense solver and then an
    interior-point one get a try before the level counts as failed."""
    errors = []
    for name in dict.fromkeys((solver,) + FALLBACK_SOLVERS):
        try:
            return _solve(P, q, G, h, name, initvals if name == solver else None)
        except Exception as exc:  # noqa: BLE001 - a solver's own exception is one more failure
            errors.append(f"{name}: {exc}")
    raise SolverError("; ".join(errors))


def _regularised(H: Array, eps: float) -> tuple[Array, bool]:
    """H + eps on the directions H leaves (nearly) free only: a uniform eps I would bias a
    level whose rows fix u, by eps / sigma_min^2 along a weak direction, for nothing. Also
    says whether H leaves no direction free."""
    lam, V = np.linalg.eigh(H)
    weak = lam < WEAK_CURVATURE
    if not weak.any():
        return H, True
    return (V * (lam + np.where(weak, eps, 0.0))) @ V.T, False


def _level_problem(A, l_, h_, rho, held_G, held_h, lo, hi, regularisation, diagonal=None):
    """The QP of one level over x = (u, w): w are the slacks of its interval rows; its equality
    rows enter the objective directly (their slack is a u - b), so the problem has no equality
    constraints, which an active-set solver finds degenerate next to a tiny regularisation.
    G is filled in place: stacking blocks costs more than the solve on problems this small.
    ``diagonal`` = (num, den) gives the objective of a level of per-component tracking rows
    (:func:`_separable`) directly: its curvature is diagonal, no eigen-decomposition needed."""
    n = lo.size
    eq = l_ == h_
    inter = ~eq
    k = 0 if diagonal is not None else int(inter.sum())
    idx = np.arange(n)
    if k == 0:
        G = np.empty((held_G.shape[0] + 2 * n, n))
        G[:held_G.shape[0]] = held_G
        G[held_G.shape[0]:] = np.vstack([np.eye(n), -np.eye(n)]) if n != 2 else _BOX2
        h = np.concatenate([held_h, hi, -lo])
    else:
        Ai, li, hi_ = A[inter], l_[inter], h_[inter]
        up, dn = np.isfinite(hi_), np.isfinite(li)
        n_up, n_dn, n_held = int(up.sum()), int(dn.sum()), held_G.shape[0]
        G = np.zeros((n_held + n_up + n_dn + 2 * n, n + k))
        G[:n_held, :n] = held_G
        r = n_held
        # l <= a u - w <= h: a u - w <= h and -a u + w <= -l, for the finite sides
        G[r:r + n_up, :n] = Ai[up]
        G[r + np.arange(n_up), n + np.flatnonzero(up)] = -1.0
        r += n_up
        G[r:r + n_dn, :n] = -Ai[dn]
        G[r + np.arange(n_dn), n + np.flatnonzero(dn)] = 1.0
        r += n_dn
        # the box as rows (the slacks are unbounded): cheaper than qpsolvers' bound conversion
        G[r + idx, idx] = 1.0
        G[r + n + idx, idx] = -1.0
        h = np.concatenate([held_h, hi_[up], -li[dn], hi, -lo])
    P = np.zeros((n + k, n + k))
    q = np.zeros(n + k)
    if diagonal is not None:
        num, den = diagonal
        weak = den < WEAK_CURVATURE
        P[idx, idx] = den + regularisation * weak
        q[:n] = -num
        full_rank = not weak.any()
    elif eq.any():
        Ae, be, re = A[eq], l_[eq], rho[eq]
        P[:n, :n], full_rank = _regularised((Ae.T * re) @ Ae, regularisation)
        q[:n] = -(Ae.T * re) @ be
    else:
        P[idx, idx], full_rank = regularisation, False
    if k:
        P[n + np.arange(k), n + np.arange(k)] = rho[inter]
    # equalities alone that fix every component: the levels below cannot move u (but within
    # the hold tolerance), so they need not be solved
    return P, q, G, h, full_rank and k == 0


_BOX2 = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
_NO_PRIMAL = np.zeros(0)  # the warm start of a level that needed no solve


def solve_hqp(
    levels: Sequence[Sequence[Task]],
    lo: ArrayLike,
    hi: ArrayLike,
    solver: str = DEFAULT_SOLVER,
    regularisation: float = REGULARISATION,
    warm: Sequence[Array] = (),
    trace: list | None = None,
) -> HQPResult:
    """Solve the levels in order under the box lo <= u <= hi (level 0).

    Empty levels are skipped. Components the box pins (lo == hi, as when level 0 collapses to
    the fallback point) are substituted before solving. The returned u is always inside the
    box: on a solver failure it is the box point nearest the origin, or the last level's
    solution, and ``status`` says what failed (the controller then falls back to its safe
    command). ``trace``, when given, receives (P, q, G, h, solved) for each level the cascade
    reaches: the problem of each solver call (solved True), and the problem a plain cascade
    would solve at a level the second shortcut below skips (False), so that a benchmark can
    time the bare solves of the very same problems (the first shortcut records nothing).

    Two exact shortcuts skip solver calls. The last level's own optimum in the box, when it is
    per-component tracking and meets every higher row, is the lexicographic optimum. And a
    level of interval rows (not the last) that the current command already meets has optimal
    slack 0: its rows are held as they are, with no solve (any zero-slack point is as good as
    another to the levels below, which are solved under the same holds).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r} is not one of {', '.join(SOLVERS)}")
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    u = np.minimum(np.maximum(0.0, lo), hi)
    stack = _Stack.of(levels)
    if stack is None:
        return HQPResult(u, (), "optimal", 0.0)
    last = len(stack.starts) - 1
    upper_rows = stack.bounds(last)[0]  # the rows above the last level
    has_eq = np.logical_or.reduceat(stack.lower == stack.upper, stack.starts)
    diagonal = _separable(stack.level(last))
    # (an equality row above is met by the last level's optimum only by chance: not worth trying)
    if diagonal is not None and not has_eq[:last].any():
        u_sep = np.minimum(np.maximum(diagonal[0] / (diagonal[1] + regularisation), lo), hi)
        w = stack.slack(u_sep)
        if not w[:upper_rows].any():
            # each higher level is at its best (zero residual) and the last at its optimum over
            # a larger set (the usual tick: nothing is near its limit)
            return HQPResult(u_sep, stack.results(w), "optimal", 0.0)
    free = hi - lo > 1e-12
    all_free = bool(free.all())
    if all_free:
        n, lo_f, hi_f = lo.size, lo, hi
    else:
        pinned = np.where(free, 0.0, lo)
        n, lo_f, hi_f = int(free.sum()), lo[free], hi[free]
    held_G, held_h = np.zeros((0, n)), np.zeros(0)
    best = np.zeros(last + 1)  # each solved level's own optimal residual
    truncated = None
    primal: list[Array] = []
    spent = 0.0
    w_u = stack.slack(u)  # every row's slack at the current command

    def rows(s: int, e: int) -> tuple[Array, Array, Array]:
        A, l_, h_ = stack.A[s:e], stack.lower[s:e], stack.upper[s:e]
        if all_free:
            return A, l_, h_
        shift = A @ pinned
        return A[:, free], l_ - shift, h_ - shift

    unheld = None  # first row of the levels met as they came, whose rows are not held yet
    for p in range(last + 1):
        s, e = stack.bounds(p)
        if p < last and not has_eq[p] and not w_u[s:e].any():
            primal.append(_NO_PRIMAL)
            if trace is not None:  # what a plain cascade would solve here, for the benchmarks' floor
                above = (held_G, held_h) if unheld is None else _hold(*rows(unheld, s), stack.rho[unheld:s], None,
                                                                      held_G, held_h)
                rho = stack.rho[s:e]
                trace.append(_level_problem(*rows(s, e), rho / rho.max(), *above, lo_f, hi_f, regularisation)[:4]
                             + (False,))
            unheld = s if unheld is None else unheld
            continue
        if unheld is not None:  # held together: one call for consecutive met levels
            held_G, held_h = _hold(*rows(unheld, s), stack.rho[unheld:s], None, held_G, held_h)
            unheld = None
        A, l_, h_ = rows(s, e)
        rho = stack.rho[s:e]
        if n:
            P, q, G, h, determined = _level_problem(A, l_, h_, rho / rho.max(), held_G, held_h, lo_f, hi_f,
                                                    regularisation, diagonal if p == last and all_free else None)
            if trace is not None:
                trace.append((P, q, G, h, True))
            init = warm[p] if p < len(warm) and warm[p].shape == q.shape else None
            t0 = time.perf_counter()
            try:
                x = _solve_robustly(P, q, G, h, solver, init)
            except SolverError as exc:
                if p == 0:
                    return HQPResult(u, (), f"failed: level 1: {exc}", spent + time.perf_counter() - t0)
                # every solver refused a level whose feasible set is a sliver of the holds (a
                # degenerate vertex): the higher levels' command satisfies all of them, keep it
                spent += time.perf_counter() - t0
                truncated = p + 1
                break
            spent += time.perf_counter() - t0
            cand = np.minimum(np.maximum(x[:n], lo_f), hi_f)
            if not all_free:
                full = pinned.copy()
                full[free] = cand
                cand = full
            w = stack.slack(cand)
            if p and (stack.residuals(w)[:p] > best[:p] * (1.0 + PRIORITY_REL) + PRIORITY_ABS).any():
                # the solver's accuracy let this level push a higher one past its hold: keep
                # the higher levels' command, so that priorities stay strict
                break
            u, w_u = cand, w
            primal.append(x)
            if determined:
                break
        if p == last:
            break
        slack = w_u[s:e]
        best[p] = float(np.sqrt(rho @ (slack * slack)))
        held_G, held_h = _hold(A, l_, h_, rho, slack, held_G, held_h)
    return HQPResult(u, stack.results(w_u), "optimal", spent, tuple(primal), truncated_at=truncated)


def _hold(A, l_, h_, rho, slack, held_G, held_h) -> tuple[Array, Array]:
    """The held rows with this level added at its optimum: each bound relaxed by the slack it
    needed, no more (plus the solvers' accuracy); ``slack`` None for a level met exactly. A row
    that does not touch the free components constrains nothing; rows are scaled to unit norm,
    which keeps a tiny row from making the next problem badly conditioned.

    The absolute tolerance of row i shrinks with its weight rho_i among the k rows: the rows
    moving by all of it cost the level at most PRIORITY_ABS / 2 of residual, so a heavily
    weighted level cannot reject every level below it for a move the holds allow."""
    norm = np.sqrt(np.einsum("ij,ij->i", A, A))
    live = norm > 1e-12
    if not live.all():
        A, l_, h_, rho, norm = A[live], l_[live], h_[live], rho[live], norm[live]
        slack = None if slack is None else slack[live]
    tol = SLACK_ABS_TOL * np.minimum(1.0, 0.5 * PRIORITY_ABS / (SLACK_ABS_TOL * np.sqrt(rho * max(rho.size, 1))))
    if slack is None:
        below = above = 0.0
    else:
        tol = tol + SLACK_REL_TOL * np.abs(slack)
        below, above = np.minimum(slack, 0.0), np.maximum(slack, 0.0)
    upper, lower = (h_ + above + tol) / norm, (l_ + below - tol) / norm
    A = A / norm[:, None]
    up, dn = np.isfinite(upper), np.isfinite(lower)
    return np.concatenate([held_G, A[up], -A[dn]]), np.concatenate([held_h, upper[up], -lower[dn]])


def _separable(level: tuple[Array, Array, Array, Array]) -> tuple[Array, Array] | None:
    """A single level of equalities on single components (tracking tasks such as (7.7)'s)
    splits per component: with num_j = sum rho a b and den_j = sum rho a^2 over its rows,
    u_j = clip(num_j / (den_j + eps), lo_j, hi_j) is its exact solution in the box, with no
    solver call, and (num, den) its objective. None when the level is not of that form."""
    A, l_, h_, rho = level
    # (lists compare faster than arrays this small; one nonzero in each row, and as many
    # nonzeros as rows, is one nonzero per row)
    if l_.tolist() != h_.tolist() or np.count_nonzero(A) != A.shape[0] or not A.any(axis=1).all():
        return None
    rho = rho / rho.max()
    # with one nonzero a per row, A' (rho b) and (A * A)' rho are those per-column sums
    return A.T @ (rho * l_), (A * A).T @ rho


