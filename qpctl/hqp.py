"""Lexicographic (strict-priority) QP over qpsolvers: the cascade of Kanoun et al. 2011 with
levels held by elimination, as in Escande, Mansard and Wieber (IJRR 2014).

Level 0 is hard: the box lo <= u <= hi (the velocity bounds intersected with the rate bounds
around u_prev, :meth:`qpctl.robots.Limits.level0_box`), plus optional coupled rows G u <= h of
the robot (wheel speeds, curvature). Level p >= 1 is a list of tasks; with one slack w_i per
interval row it solves

    min  sum_i rho_i w_i^2 (+ eps ||u||^2 on the directions the level leaves free)
    s.t. u = u_p + N z,  level 0,  held inequality rows,  lower_i <= a_i u - w_i <= upper_i

over (z, w) (rho scaled so that its largest is 1; an equality row's slack is a_i u - b_i,
in the objective). u_p is the command of the levels above and N an orthonormal basis of the
directions they leave free. After the level, its rows are held at the optimum:

- its equality rows exactly, by elimination: N <- N null(A_eq N), from an SVD (a
  rank-revealing factorisation). This is what keeps the cascade exact at every size: a met
  equality held as a thin slab of inequalities leaves the levels below a sliver that
  active-set solvers misjudge.
- its interval rows left outside their interval (by more than OUTSIDE_SLACK) exactly too:
  the slacks' least squares fixes their values over the level's optimal set;
- its other interval rows as inequalities at the value each has (l <= a u <= max(h, a u)):
  no row can get worse, and since the level's slacks were the least it allows, none can get
  better at another's expense. Such a slab is at least h - l wide.

A level whose curvatures spread widely (weights over orders of magnitude) is polished on its
objective's rows (:func:`_polish_rows`: least squares on sqrt(rho) A in the null space of the
constraints active there), which has the conditioning of A where the solvers' P = A' rho A
has its square; a solver whose point lies
outside the held rows by more than FEASIBLE_TOL is refused for the next (``fallbacks``).

A level whose smallest weight is far below its largest and that is left with a slack is
solved again with proximal iterations and an active-set polish (:func:`_proximal`): the regularisation that makes each QP strictly
convex would otherwise trade that weight's slack for a smaller command, or, made small enough
not to, leave the solve ill-conditioned. A level above the last left with a slack is polished
on its unregularised objective (:func:`_polish`). The polishes are primal active-set steps
(:func:`_descend`): each goes as far as the first row it meets, which joins the active set.

A level's solution may lie HOLD_TOL outside the box (its rows' room); it is brought back by a
move in the free directions that keeps the level's rows and the held rows (:func:`_into_box`),
not by a clip across them.

z = 0 (the higher levels' command) is always feasible, so a level can only fail numerically.
A level whose solution still raises a higher level's residual r by more than
PRIORITY_ABS s + PRIORITY_REL r (s: that level's scale, see PRIORITY_ABS) is refused: the
cascade keeps the higher command and says so in ``status``.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from contextlib import contextmanager, nullcontext, redirect_stdout
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Sequence

import numpy as np
import qpsolvers
import quadprog
from numpy.typing import ArrayLike, NDArray
from qpsolvers.warnings import SparseConversionWarning

from .task import Task

Array = NDArray[np.float64]

REGULARISATION = 1e-11
WEAK_CURVATURE = 1e-10  # a level's curvature below this (weights scaled to 1) counts as free
HOLD_TOL = 1e-11  # a held inequality row (unit norm) may move this far: active-set solvers refuse
# a feasible set that is a single point of many active rows, which exact holds can leave
POLISH_BELOW = 1e-2  # a level whose smallest weight is below this goes through _proximal
POLISH_ACTIVE = 1e-9  # a row within this of its bound counts as active when polishing
PROX_SLACK = 1e-12  # (rows at unit norm) a level whose rows all have less slack is met: not iterated
PROX_MU, PROX_ITERS = 1e-7, 8  # proximal-point weight (curvature at most 1) and iterations
ZERO_ROW = 1e-12  # a task row of smaller norm is a zero row: it constrains and holds nothing
RANK_TOL = 1e-9  # held rows (unit norm) in the free directions: singular values below this are zero
OUTSIDE_SLACK = 1e-6  # (unit rows) an interval row this far outside is held as an equality: not
# a solver's rounding (1e-12 to 1e-7 on ill-conditioned levels), which must stay free to vanish
# the guarantee: a lower level never raises a higher one's residual r by more than
# PRIORITY_ABS s + PRIORITY_REL r, s = sqrt(sum rho |a|^2) over the higher level's rows
PRIORITY_ABS = 1e-9
PRIORITY_REL = 5e-8
POLISH_SPREAD = 1e-4  # a level whose curvatures (largest 1) spread wider is polished on its rows
POLISH_FROM = 3  # ... and every level from this many commands (:func:`_widely_spread`)
FAINT_CURVATURE = 1e-14  # curvatures below this are rounding: the level leaves that direction free
KEEP_WEIGHT = 1e6  # how much more a move back into the box costs on the rows it should keep than in u
BOX_REACH = 1e-3  # a component that the free directions move less than this per unit move is left to
# the clip: bringing it back along them would move u 1e3 times further than the clip does
FEASIBLE_TOL = PRIORITY_ABS  # a solver's point may lie this far outside a held row (unit norm)


@dataclass(frozen=True)
class SolverSpec:
    """How the cascade calls one solver: its options (tolerances tightened from the defaults,
    which let a held row move by 1e-6 or call an infeasible point solved, osqp#273), whether
    it takes a warm start, and whether it meets the exact-hierarchy tests (``bench/qp_fuzz.py``); one that does not is refused for more than one level."""

    options: dict = field(default_factory=dict)
    warm_start: bool = False
    strict: bool = True


SOLVER_SPECS: dict[str, SolverSpec] = {
    "quadprog": SolverSpec(),
    # DAQP stops on the objective, whose 1e-12 is a slack of 1e-6, unless its proximal
    # iterations run to a tight tolerance; it ignores a warm start (qpsolvers says so)
    "daqp": SolverSpec(dict(primal_tol=1e-12, eps_prox=1e-6, eta_prox=1e-12)),
    "osqp": SolverSpec(dict(eps_abs=1e-10, eps_rel=1e-10, polishing=True, max_iter=20000, verbose=False),
                       warm_start=True),
    "proxqp": SolverSpec(dict(eps_abs=1e-10, eps_rel=0.0, verbose=False), warm_start=True),
    "clarabel": SolverSpec(dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, verbose=False)),
}
SOLVERS = tuple(SOLVER_SPECS)
SOLVER_OPTIONS = {name: spec.options for name, spec in SOLVER_SPECS.items()}
DEFAULT_SOLVER = "quadprog"
FALLBACK_SOLVERS = ("daqp", "quadprog", "clarabel")


@dataclass(frozen=True)
class LevelResult:
    names: tuple[str, ...]
    slack: Array  # the optimal slack of each row of the level
    residual: float  # sqrt(sum rho w^2): the level's weighted residual


@dataclass(frozen=True)
class HQPResult:
    u: Array
    levels: tuple[LevelResult, ...]
    # "optimal": every level solved to its tolerance; "truncated: level k: <why>": level k and
    # those below could not be solved, u is the levels above's command; "failed: level k:
    # <why>" (k = 0 or 1): u is the box point nearest 0 (the controller's safe command then)
    status: str
    solve_time: float  # seconds spent inside the solver calls
    warm: tuple[Array, ...] = ()  # each level's primal solution (u, w), to warm-start the next tick
    unclipped: Array | None = None  # for a mixture of solutions: the mixture before level 0
    truncated_at: int | None = None  # the first level (1-based) not solved, when truncated
    solved_by: tuple[str, ...] = ()  # per level: the solver that solved it, or how it was skipped
    fallbacks: tuple[str, ...] = ()  # each refusal of a solver that another solver then made good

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
        # (a task's A is two-dimensional: concatenate is vstack without its per-array checks)
        return cls(np.concatenate([t.A for t in tasks]), np.concatenate([t.lower for t in tasks]),
                   np.concatenate([t.upper for t in tasks]), np.concatenate([t.weights for t in tasks]),
                   np.array(starts), tuple(names))

    @cached_property
    def square_norms(self) -> Array:
        """Each row's |a|^2 (the unit rows, their weights and the guarantee's scale read it)."""
        return np.einsum("ij,ij->i", self.A, self.A)

    @cached_property
    def _unit(self) -> tuple[Array, Array, Array, Array]:
        """Every row at unit norm (bounds scaled alike), and which rows are not zero: computed
        once for all levels, as the cascade reads most of them."""
        norm = np.sqrt(self.square_norms)
        live = norm > ZERO_ROW
        if live.all():
            return self.A / norm[:, None], self.lower / norm, self.upper / norm, live
        norm = np.where(live, norm, 1.0)
        return np.where(live[:, None], self.A / norm[:, None], 0.0), self.lower / norm, self.upper / norm, live

    def unit_rows(self, s: int, e: int) -> tuple[Array, Array, Array, Array]:
        """Rows s to e at unit norm (bounds scaled alike), and which rows are not zero."""
        A, lower, upper, live = self._unit
        return A[s:e], lower[s:e], upper[s:e], live[s:e]

    def unit_weights(self, s: int, e: int, live: Array) -> Array:
        """The weights of rows s to e for those rows at unit norm, the largest 1 (the cascade)."""
        rho = self.rho[s:e] * np.where(live, self.square_norms[s:e], 1.0)
        return rho / rho.max()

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
    """OSQP 1.x prints a polishing note from C whatever its ``verbose``, through Python's
    ``sys.stdout`` (PySys_WriteStdout): hide it and fd 1 meanwhile (fd 1 alone leaves the note
    wherever sys.stdout is not fd 1: a notebook, a captured or redirected run)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null, redirect_stdout(null):
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _solve(P, q, G, h, solver: str, initvals) -> Array:
    if solver == "quadprog":
        return _quadprog(P, q, G, h)
    spec = SOLVER_SPECS[solver]
    problem = qpsolvers.Problem(P, q, G, h)
    kwargs = dict(spec.options)
    if initvals is not None and spec.warm_start:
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


def _solve_robustly(P, q, G, h, solver: str, initvals, fallback: Sequence[str],
                    must_hold: Array | None = None) -> tuple[Array, str, list[str]]:
    """``solver`` first, then each of ``fallback``: an active-set solver can refuse a level
    whose feasible set is a sliver (a vertex of the box), which another solver may still
    solve, or return a point outside the rows ``must_hold`` of G (unit rows) by more than
    FEASIBLE_TOL on an ill-conditioned level (quadprog by 1.5e-9 with cond P = 1e11), which
    is a refusal too unless no solver does better: then the least violating point is
    returned. Returns the solution, the solver that found it and the refusals before it."""
    errors, outside = [], []
    for name in dict.fromkeys((solver, *fallback)):
        try:
            x = _solve(P, q, G, h, name, initvals if name == solver else None)
        except Exception as exc:  # noqa: BLE001 - a solver's own exception is one more refusal
            errors.append(f"{name}: {exc}")
            continue
        gap = 0.0 if must_hold is None else float((G[must_hold] @ x - h[must_hold]).max(initial=0.0))
        if gap <= FEASIBLE_TOL:
            return x, name, errors
        errors.append(f"{name}: its solution lies {gap:.1e} outside the held rows")
        outside.append((gap, len(outside), x, name))
    if outside:
        _, _, x, name = min(outside)
        return x, name, [e for e in errors if not e.startswith(f"{name}: its solution")]
    raise SolverError("; ".join(errors))


class _Held:
    """What the levels above leave to the ones below: u = u + N z (N None: the identity) and
    the held inequality rows C u <= d (unit rows, kept as blocks until a solve needs them)."""

    def __init__(self, u: Array, N: Array | None, C: Array, d: Array):
        self.u, self.N = u, N
        self._C, self._d = [C], [d]

    @property
    def free(self) -> int:
        return self.u.size if self.N is None else self.N.shape[1]

    def rows(self) -> tuple[Array, Array]:
        if len(self._C) > 1:
            self._C, self._d = [np.concatenate(self._C)], [np.concatenate(self._d)]
        return self._C[0], self._d[0]

    def add_inequalities(self, A: Array, lower: Array, upper: Array) -> None:
        """Hold l <= a u <= h for met rows (unit norm), at the value they have if the solver
        left them a rounding error outside, so that z = 0 stays feasible, plus HOLD_TOL."""
        y = A @ self.u
        up, dn = np.isfinite(upper), np.isfinite(lower)
        if up.all() and dn.all():  # (the usual case: the masks would copy everything)
            self._C += [A, -A]
            self._d += [np.maximum(upper, y) + HOLD_TOL, -np.minimum(lower, y) + HOLD_TOL]
            return
        self._C += [A[up], -A[dn]]
        self._d += [np.maximum(upper[up], y[up]) + HOLD_TOL, -np.minimum(lower[dn], y[dn]) + HOLD_TOL]

    def add_equalities(self, A: Array) -> None:
        """Hold a u at its value for the rows A (unit norm): restrict N to their null space."""
        M = A if self.N is None else A @ self.N
        if not M.size:
            return
        _, s, vt = np.linalg.svd(M)
        # absolute: the rows are unit and N orthonormal, so s says how much of each row is left
        # in the free directions; a row almost orthogonal to them (s ~ 1e-12) holds nothing
        rank = int(np.count_nonzero(s > RANK_TOL))
        basis = vt[rank:].T
        self.N = basis if self.N is None else self.N @ basis


def _regularised(H: Array, eps: float, weak_below: float) -> tuple[Array, Array | None, Array]:
    """H + eps on the directions H leaves (nearly) free only, the projector on those
    directions (None when there are none), and H's curvatures: a uniform eps I would bias a
    level whose rows fix u, by eps / sigma_min^2 along a weak direction, for nothing."""
    lam, V = np.linalg.eigh(H)
    weak = lam < weak_below
    if not weak.any():
        return H, None, lam
    Vw = V[:, weak]
    # (a weak eigenvalue may come out of the rounding slightly negative)
    return (V * np.where(weak, np.maximum(lam, 0.0) + eps, lam)) @ V.T, Vw @ Vw.T, lam


def _widely_spread(curvatures: Array, commands: int) -> bool:
    """Whether the solvers' answer, computed on P (the square of the rows' conditioning), is
    worth polishing on the rows: always from POLISH_FROM commands (where the fuzz found
    levels whose like weights still left 1e-9 residuals that should be 0), and for fewer when
    a level's curvatures above rounding spread wider than POLISH_SPREAD (on a wheelchair's
    two commands the polish would cost the qp tick half again, for levels the solvers already
    meet: the equivalences to the analytic blends hold at 1e-7)."""
    if commands >= POLISH_FROM:
        return True
    c = [x for x in curvatures.tolist() if x > FAINT_CURVATURE]  # (a few: lists are faster)
    return bool(c) and min(c) < POLISH_SPREAD * max(c)


_BOX2 = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
_NO_PRIMAL = np.zeros(0)  # the warm start of a level that needed no solve


def _level_problem(A, l_, h_, rho, held: _Held, lo, hi, regularisation, diagonal=None, above=False):
    """The QP of one level over x = (z, w), u = held.u + N z; w are the slacks of its
    interval rows. Equality rows enter the objective directly (their slack is a u - b), so the
    problem has no equality constraints, which an active-set solver finds degenerate next to a
    tiny regularisation. ``diagonal`` = (num, den) gives the objective of a level of
    per-component tracking rows (:func:`_separable`, N the identity) with no eigen-decomposition.
    The regularisation is eps ||u||^2, not eps ||z||^2: among equal optima, the least command.
    For a level whose smallest weight is below POLISH_BELOW, whose slack the regularisation
    could buy, the unregularised (P, q) come next, for :func:`_proximal`, then the objective as
    rows (R, c), f = |R x - c|^2 / 2, for :func:`_polish_rows` (None for a level whose
    curvatures are alike, :func:`_widely_spread`), and last which rows of G are
    not the box's (those the solution must meet: the box's are clipped)."""
    u, N = held.u, held.N
    least = float(rho.min())
    eps, weak_below = regularisation, WEAK_CURVATURE
    n, r = u.size, held.free
    C, d = held.rows()
    if N is None:
        box = np.vstack([np.eye(n), -np.eye(n)]) if n != 2 else _BOX2
        CN, AN = C, A
    else:
        box = np.vstack([N, -N])
        CN, AN = C @ N, A @ N
    # (the box too gets HOLD_TOL, for the same reason; the level's solution is then clipped)
    box_h = np.concatenate([hi - u, u - lo]) + HOLD_TOL
    y = A @ u
    eq = l_ == h_
    inter = ~eq
    k = 0 if diagonal is not None else int(np.count_nonzero(inter))
    if k:
        Ai, li, hi_, yi = AN[inter], l_[inter], h_[inter], y[inter]
        up, dn = np.isfinite(hi_), np.isfinite(li)
        n_up, n_dn = int(up.sum()), int(dn.sum())
        # l <= a u - w <= h: (a N) z - w <= h - a u and -(a N) z + w <= a u - l, finite sides
        rows = np.zeros((n_up + n_dn, r + k))
        rows[:n_up, :r] = Ai[up]
        rows[np.arange(n_up), r + np.flatnonzero(up)] = -1.0
        rows[n_up:, :r] = -Ai[dn]
        rows[n_up + np.arange(n_dn), r + np.flatnonzero(dn)] = 1.0
        G = np.vstack([np.hstack([CN, np.zeros((CN.shape[0], k))]), rows,
                       np.hstack([box, np.zeros((box.shape[0], k))])])
        h = np.concatenate([np.maximum(d - C @ u, 0.0), (hi_ - yi)[up], (yi - li)[dn], box_h])
    else:
        G = np.concatenate([CN, box]) if CN.shape[0] else box
        h = np.concatenate([np.maximum(d - C @ u, 0.0), box_h]) if CN.shape[0] else box_h
    held_rows = np.zeros(G.shape[0], dtype=bool)
    held_rows[:G.shape[0] - box.shape[0]] = True  # (the box's rows come last)
    if N is not None:
        # rows at unit norm: a box row nearly orthogonal to the free directions (norm 1e-8) is
        # otherwise taken for a violated one by the solvers; a zero one constrains nothing.
        # (einsum's sums depend on G's memory alignment: G filled in place instead of stacked
        # changed the norms in the last bit, and 25 of the fuzz's 101,500 results, one level's
        # residual by 7e-6: rerun the fuzz after changing how G is built)
        norm = np.sqrt(np.einsum("ij,ij->i", G, G))
        live = norm > 1e-12
        G, h, held_rows = G[live] / norm[live, None], h[live] / norm[live], held_rows[live]
    P = np.zeros((r + k, r + k))
    q = np.zeros(r + k)
    idx = np.arange(r)
    rows, curvatures = None, np.zeros(0)
    Nu = u if N is None else N.T @ u  # for eps ||u||^2 = eps ||u_p + N z||^2
    if diagonal is not None:
        num, den = diagonal
        curv = den + eps * (den < weak_below)
        P[idx, idx] = curv
        q[:r] = curv * u - num
        if _widely_spread(den, n):  # the objective as rows, sqrt(den) z - (num - den u) / sqrt(den)
            sq = np.sqrt(den)
            rows = (np.diag(sq), np.divide(num - den * u, sq, out=np.zeros_like(sq), where=sq > 0))
    elif eq.any():
        Ae, be, re = AN[eq], l_[eq] - y[eq], rho[eq]
        P[:r, :r], weak, curvatures = _regularised((Ae.T * re) @ Ae, eps, weak_below)
        q[:r] = -(Ae.T * re) @ be
        if weak is not None:
            q[:r] += eps * (weak @ Nu)
    else:
        P[idx, idx] = eps
        q[:r] = eps * Nu
    if diagonal is None and _widely_spread(np.concatenate([curvatures, rho[inter]]), n):
        # the objective as rows: sqrt(rho) (a u - b) and sqrt(rho) w
        sq = np.sqrt(rho)
        R = np.zeros((rho.size, r + k))
        R[np.flatnonzero(eq), :r] = AN[eq] * sq[eq, None]
        R[np.flatnonzero(inter), r + np.arange(k)] = sq[inter]
        rows = (R, np.where(eq, sq * (l_ - y), 0.0))
    if k:
        P[r + np.arange(k), r + np.arange(k)] = rho[inter]
    unregularised = None
    if least < POLISH_BELOW or above:
        P0, q0 = P.copy(), q.copy()
        if diagonal is not None:
            P0[idx, idx], q0[:r] = den, den * u - num
        elif eq.any():
            P0[:r, :r], q0[:r] = (Ae.T * re) @ Ae, -(Ae.T * re) @ be
        else:
            P0[idx, idx], q0[:r] = 0.0, 0.0
        unregularised = (P0, q0)
    return P, q, G, h, unregularised, rows, held_rows


def _proximal(P0, q0, G, h, x, solver: str) -> Array:
    """The level without the regularisation's bias: proximal-point iterations
    x_{k+1} = argmin f(x) + mu/2 ||x - x_k||^2 (f the unregularised objective), each polished.
    A regularisation eps ||u||^2 small enough not to trade a level's smallest weight for a
    smaller command leaves P so ill-conditioned that a dual active-set solve goes wrong; mu
    keeps each solve well conditioned, and on a QP the iterations reach the exact optimum in
    a few steps once the active set settles."""
    f = lambda v: 0.5 * v @ P0 @ v + q0 @ v  # noqa: E731
    x = _polish(P0, q0, G, h, x)
    P = P0 + PROX_MU * np.eye(x.size)
    for _ in range(PROX_ITERS):
        try:
            nxt = _polish(P0, q0, G, h, _solve(P, q0 - PROX_MU * x, G, h, solver, x))
        except Exception:  # noqa: BLE001 - a solver's own exception: keep the point we have
            break
        if not f(nxt) < f(x) - 1e-15 * (1.0 + abs(f(x))):
            break
        x = nxt
    return x


def _polish(P0, q0, G, h, x) -> Array:
    """The level's solution without the regularisation's bias, from the active set the solver
    found (as OSQP polishes): a regularisation far below the level's smallest weight makes a
    dual active-set solve inaccurate, one near it trades that weight's slack for a smaller u.
    On the rows active at x, the unregularised objective is minimised exactly (least squares
    in their null space, the least move), as far as the other rows let (:func:`_descend`)."""
    f = lambda v: 0.5 * v @ P0 @ v + q0 @ v  # noqa: E731
    return _descend(x, G, h, f, lambda v, Z: Z @ np.linalg.lstsq(Z.T @ P0 @ Z, -Z.T @ (P0 @ v + q0),
                                                                 rcond=RANK_TOL)[0])


def _polish_rows(R, c, G, h, x) -> Array:
    """:func:`_polish` on the objective's rows: least squares on R Z (Z the null space of the
    rows active at x) has the conditioning of R, where R'R (the solvers' P) has its square, so
    a direction whose curvature the solvers take for free (a weight 1e-11 below the level's
    largest) still gets its own optimum instead of the regularisation's."""
    f = lambda v: float(np.sum(np.square(R @ v - c)))  # noqa: E731
    return _descend(x, G, h, f, lambda v, Z: Z @ np.linalg.lstsq(R @ Z, c - R @ v, rcond=RANK_TOL)[0])


def _descend(x, G, h, f, step) -> Array:
    """Primal active-set steps from x: ``step`` (x, Z) moves to the minimiser of f on the rows
    of G u <= h active at x (Z: their null space); the move goes as far as the first other row
    it meets, which joins the active set for the next step, until a step is whole. Taken
    whole or not at all, a step that crosses a row was lost: on a level whose weights spread
    over ten orders of magnitude, the solver's point (its active set that of the regularised
    problem) was then all there was, a weak row left unmet that the level meets exactly.
    Each step adds a row to the active set, so at most x.size steps; a step is kept only if
    feasible (HOLD_TOL) and no worse."""
    for _ in range(x.size):
        gap = G @ x - h
        active = gap > -POLISH_ACTIVE
        Ga = G[active]
        if Ga.shape[0]:
            _, s, vt = np.linalg.svd(Ga)
            Z = vt[int(np.count_nonzero(s > RANK_TOL * s[0])):].T
        else:
            Z = np.eye(x.size)
        if not Z.shape[1]:
            break
        d = step(x, Z)
        Gd = G @ d
        block = ~active & (Gd > 0)  # (inactive rows have room: gap <= -POLISH_ACTIVE)
        with np.errstate(over="ignore"):  # a row the step barely approaches: inf, never the first met
            t = min(1.0, float(np.min(-gap[block] / Gd[block], initial=1.0)))
        nxt = x + t * d
        if not ((G @ nxt - h).max(initial=0.0) <= HOLD_TOL and f(nxt) <= f(x)):  # (NaN: not kept)
            break
        x = nxt
        if t == 1.0:
            break
    return x


def _hold(held: _Held, A, l_, h_, live) -> None:
    """Hold a level at its optimum (rows at unit norm): its equality rows exactly, by
    elimination, and so its interval rows left outside their interval by more than
    OUTSIDE_SLACK (their value is then unique over the level's optimal set: the slacks' least
    squares is strictly convex in them); its other interval rows each at the value it has, as
    inequalities l <= a u <= y (or y <= a u <= h): no row may then get worse, and as the
    level's slacks were the least it allows, none gets better at another's expense. Held this
    way an interval row is a slab at least h - l wide, never the sliver an equality held as
    two inequalities is. A row held outside its interval as the inequality a u <= y made
    that sliver with the box or another such row: quadprog and daqp then called the next
    level's constraints inconsistent although z = 0 meets them. ``live``: the rows that are not
    zero rows (:meth:`_Stack.unit_rows`)."""
    y = A @ held.u
    outside = np.abs(y - np.minimum(np.maximum(y, l_), h_)) > OUTSIDE_SLACK
    eq = live & ((l_ == h_) | outside)
    met = live & ~eq
    held.add_inequalities(A[met], l_[met], h_[met])
    if eq.any():
        held.add_equalities(A[eq])


def solve_hqp(
    levels: Sequence[Sequence[Task]],
    lo: ArrayLike,
    hi: ArrayLike,
    solver: str = DEFAULT_SOLVER,
    regularisation: float = REGULARISATION,
    warm: Sequence[Array] = (),
    trace: list | None = None,
    coupled: tuple[ArrayLike, ArrayLike] | None = None,
    fallback: Sequence[str] = FALLBACK_SOLVERS,
) -> HQPResult:
    """Solve the levels in order under level 0: the box lo <= u <= hi and, when given, the
    coupled rows ``coupled`` = (G, h), G u <= h (their intersection must not be empty).

    Empty levels are skipped (statuses, ``levels`` and ``solved_by`` count the others). The
    returned u is always in the box; the coupled rows hold to the solvers' accuracy (1e-9),
    except on ``failed: level 0``, where u is the box point nearest 0. ``status`` is "optimal"
    only when every level was solved to its tolerance (see :class:`HQPResult`); ``solved_by``
    names the solver of each level ("held": met as it was, "shortcut": closed form, "fixed":
    the levels above leave it no freedom, "": not solved), and ``fallbacks`` each refusal of
    ``solver`` that a solver of ``fallback`` made good (pass ``fallback=()`` to use ``solver``
    alone). ``trace``, when given, receives (P, q, G, h, solved) for each level the cascade
    reaches: the problem of each solver call (solved True), and the problem a plain cascade
    would solve at a level the second shortcut below skips (False), so that a benchmark can
    time the bare solves of the very same problems (the first shortcut records nothing).

    Two exact shortcuts skip solver calls. The last level's own optimum in the box, when it is
    per-component tracking and meets every higher row (and the coupled rows), is the
    lexicographic optimum. And a level of interval rows (not the last) that the current command
    already meets has optimal slack 0: its rows are held as they are, with no solve (any
    zero-slack point is as good as another to the levels below, which are solved under the
    same holds).
    """
    if not (math.isfinite(regularisation) and regularisation > 0):
        raise ValueError(f"regularisation must be positive and finite, got {regularisation!r}")
    spec = SOLVER_SPECS.get(solver)
    if spec is None:
        raise ValueError(f"solver {solver!r} is not one of {', '.join(SOLVERS)}")
    unknown = [f for f in fallback if f not in SOLVER_SPECS]
    if unknown:
        raise ValueError(f"fallback solvers {unknown} are not among {', '.join(SOLVERS)}")
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    stack = _Stack.of(levels)
    if not spec.strict and stack is not None and len(stack.starts) > 1:
        raise ValueError(f"solver {solver!r} does not keep strict priorities exact (bench/qp_fuzz.py): "
                         f"use one of {', '.join(s for s, v in SOLVER_SPECS.items() if v.strict)}")
    C0, d0 = _level0_rows(coupled, lo.size)
    u = np.minimum(np.maximum(0.0, lo), hi)
    spent = 0.0
    if C0.shape[0] and (C0 @ u > d0).any():
        try:
            t0 = time.perf_counter()
            u = _nearest_in_level0(lo, hi, C0, d0, solver, fallback)
        except SolverError as exc:
            return HQPResult(u, (), f"failed: level 0: {exc}", time.perf_counter() - t0)
        spent = time.perf_counter() - t0
    if stack is None:
        return HQPResult(u, (), "optimal", spent)
    last = len(stack.starts) - 1
    has_eq = np.logical_or.reduceat(stack.lower == stack.upper, stack.starts)
    diagonal = _separable(stack.level(last))
    # (an equality row above is met by the last level's optimum only by chance: not worth trying)
    if diagonal is not None and not has_eq[:last].any():
        num, den = diagonal  # exact: a column no row touches takes 0, the least command
        u_sep = np.minimum(np.maximum(np.divide(num, den, out=np.zeros_like(num), where=den > 0), lo), hi)
        w = stack.slack(u_sep)
        if not w[:stack.bounds(last)[0]].any() and not (C0.shape[0] and (C0 @ u_sep > d0).any()):
            # each higher level is at its best (zero residual) and the last at its optimum over
            # a larger set (the usual tick: nothing is near its limit)
            return HQPResult(u_sep, stack.results(w), "optimal", spent, solved_by=("held",) * last + ("shortcut",))
    return _cascade(stack, has_eq, lo, hi, C0, d0, u, solver, fallback, regularisation, warm, trace, diagonal, spent)


def _cascade(stack, has_eq, lo, hi, C0, d0, u, solver, fallback, regularisation, warm, trace, diagonal,
             spent) -> HQPResult:
    """The levels one after another (see the module's docstring); ``has_eq``: which levels
    hold an equality row."""
    free = hi - lo > 1e-12
    # components the box pins (level 0 collapsed to the fallback point) are held from the start
    held = _Held(u, None if free.all() else np.eye(lo.size)[:, free], C0, d0)
    last = len(stack.starts) - 1
    best = np.zeros(last + 1)  # each solved level's own optimal residual
    primal: list[Array] = []
    solved_by: list[str] = []
    refusals: list[str] = []
    w_u = stack.slack(u)  # every row's slack at the current command
    status, truncated = "optimal", None
    scale = None  # the guarantee's absolute part per level, once a solved level needs it
    first = _held_prefix(stack, has_eq, w_u, held, trace)
    primal += [_NO_PRIMAL] * first
    solved_by += ["held"] * first
    for p in range(first, last + 1):
        s, e = stack.bounds(p)
        # rows at unit norm, weights scaled so that the largest is 1: the level's curvature is
        # then at most 1 whatever the rows' scale, which the regularisation and the solvers'
        # tolerances are measured against
        A, l_, h_, live = stack.unit_rows(s, e)
        if held.free == 0:
            solved_by += ["fixed"] * (last + 1 - p)
            break
        if p < last and not has_eq[p] and not w_u[s:e].any():
            if trace is not None:  # what a plain cascade would solve here, for the benchmarks' floor
                trace.append(_level_problem(A, l_, h_, stack.unit_weights(s, e, live), held, lo, hi,
                                            regularisation)[:4] + (False,))
            _hold(held, A, l_, h_, live)
            primal.append(_NO_PRIMAL)
            solved_by.append("held")
            continue
        rho = stack.unit_weights(s, e, live)
        P, q, G, h, unregularised, rows, held_rows = _level_problem(A, l_, h_, rho, held, lo, hi, regularisation,
                                                   diagonal if p == last and held.N is None else None, p < last)
        if trace is not None:
            trace.append((P, q, G, h, True))
        t0 = time.perf_counter()
        try:
            x, by, errors = _solve_robustly(P, q, G, h, solver, _warm_start(warm, p, held, q.size), fallback,
                                            held_rows)
        except SolverError as exc:
            spent += time.perf_counter() - t0
            if p == 0:
                return HQPResult(u, (), f"failed: level 1: {exc}", spent, solved_by=("",) * (last + 1))
            status, truncated = f"truncated: level {p + 1}: {exc}", p + 1
            break
        r = held.free
        step = (lambda x: x[:r]) if held.N is None else (lambda x: held.N @ x[:r])
        if unregularised is not None:
            # the regularisation can only have bought a slack: a level met exactly needs no more.
            # Above the last level that slack (eps |u| / rho, 1e-11) is held and, where a level
            # below meets the held row at a small angle, costs that level 1e3 times as much
            y = A @ (held.u + step(x))
            if np.abs(y - np.minimum(np.maximum(y, l_), h_)).max() > PROX_SLACK:
                x = _proximal(*unregularised, G, h, x, by) if rho.min() < POLISH_BELOW else _polish(*unregularised, G, h, x)
        if rows is not None:
            x = _polish_rows(*rows, G, h, x)
        spent += time.perf_counter() - t0
        refusals += [f"level {p + 1}: {err}" for err in errors]
        cand = _into_box(held.u + step(x), held, A[live], lo, hi)
        w = stack.slack(cand)
        # (with no slack in the rows above, no residual above can have risen)
        if p and scale is None and w[:s].any():
            scale = _guarantee_scale(stack, lo, hi)
        if scale is not None and (raised := stack.residuals(w)[:p] > best[:p] * (1.0 + PRIORITY_REL) + scale[:p]).any():
            status = (f"truncated: level {p + 1}: {by}'s solution raises level {int(np.argmax(raised)) + 1}'s "
                      "residual beyond the guarantee")
            truncated = p + 1
            break
        u, w_u = cand, w
        held.u = u
        primal.append(np.concatenate([u, x[r:]]))
        solved_by.append(by)
        if p < last:
            best[p] = float(np.sqrt(stack.rho[s:e] @ (w_u[s:e] * w_u[s:e])))
            _hold(held, A, l_, h_, live)
    solved_by += [""] * (last + 1 - len(solved_by))
    return HQPResult(u, stack.results(w_u), status, spent, tuple(primal), truncated_at=truncated,
                     solved_by=tuple(solved_by), fallbacks=tuple(refusals))


def _into_box(u: Array, held: _Held, A: Array, lo: Array, hi: Array) -> Array:
    """A level's solution u, which may lie HOLD_TOL outside the box, back in it by the least
    move in the free directions N that moves the held inequality rows at their hold and the
    level's own rows A (unit norm) least and takes no held row further out, then clipped (for
    the rounding). A clip alone moves u across the held equality rows and the level's rows, by
    up to HOLD_TOL per component at the box: a level's row of norm 1e2 then loses 1e-8 of its
    optimum, which a weak row of the same level (a thousand times smaller norm, met exactly) no
    longer makes up for below. The move: min |dz|^2 + KEEP_WEIGHT |M dz|^2 over
    lo <= u + N dz <= hi and C (u + N dz) <= max(d, C u) (M: the held rows at their hold and A,
    in N), a small well-conditioned QP, over the components and the held rows that the free
    directions reach (BOX_REACH). Without the held rows as constraints, a move of 1e-9 crossed
    a held row 1e-11 from its hold, and the clip that replaced it cost the level above 8e-15
    (fuzz case 27363). Kept only if no held row ends further outside than at u or clipped;
    else, or where quadprog finds no such move, the clip."""
    clipped = np.minimum(np.maximum(u, lo), hi)
    if clipped.tolist() == u.tolist():  # (lists compare faster than arrays this small)
        return clipped
    C, d = held.rows()
    Cu = C @ u
    M = np.concatenate([C[Cu - d > -HOLD_TOL], A])
    if held.N is None:
        F = np.eye(u.size)
        G = np.concatenate([F, -F, C])
    else:  # (the rows in the free directions)
        F = held.N
        M, G = M @ F, np.concatenate([F, -F, C @ F])
    h = np.concatenate([hi - u, u - lo, np.maximum(d - Cu, 0.0)])
    norm = np.sqrt(np.einsum("ij,ij->i", G, G))
    live = norm > BOX_REACH
    try:
        dz = _quadprog(np.eye(F.shape[1]) + KEEP_WEIGHT * (M.T @ M), np.zeros(F.shape[1]),
                       G[live] / norm[live, None], h[live] / norm[live])
    except SolverError:
        return clipped
    out = np.minimum(np.maximum(u + F @ dz, lo), hi)
    # (a row outside at u or clipped may stay as far outside, to the rounding of C u)
    allowed = np.maximum(np.maximum(Cu, C @ clipped) - d, 0.0) + 16 * np.finfo(float).eps * (1.0 + np.abs(u).max())
    return out if (C @ out - d <= allowed).all() else clipped


def _held_prefix(stack: _Stack, has_eq: Array, w_u: Array, held: _Held, trace: list | None) -> int:
    """Hold at once the levels above the last that the starting command already meets with no
    equality rows (the cascade's second shortcut would hold each as it is, with no solve), up
    to the first that is not; returns how many. The command does not move while they are held,
    so holding their rows together holds the same set as holding them one by one. Holds none
    (returns 0) with a ``trace`` (its per-level problems are recorded one by one) or with no
    freedom left."""
    last = len(stack.starts) - 1
    p = 0
    while p < last and not has_eq[p] and not w_u[slice(*stack.bounds(p))].any():
        p += 1
    if p == 0 or trace is not None or held.free == 0:
        return 0
    e = stack.bounds(p)[0]
    A, l_, h_, live = stack.unit_rows(0, e)
    held.add_inequalities(A[live], l_[live], h_[live])  # (met: none lies outside its interval)
    return p


def _guarantee_scale(stack: _Stack, lo: Array, hi: Array) -> Array:
    """What a move of u by one unit does to each level's residual (the holds' tolerances are in
    u, so the guarantee's absolute part is too), plus what rows of norm below ZERO_ROW (held
    as zero rows, holding nothing) may move."""
    scale = np.sqrt(np.add.reduceat(stack.rho * stack.square_norms, stack.starts))
    reach = max(1.0, *map(abs, lo.tolist()), *map(abs, hi.tolist()))
    return PRIORITY_ABS * scale + ZERO_ROW * np.sqrt(np.add.reduceat(stack.rho, stack.starts)) * reach


def _warm_start(warm: Sequence[Array], p: int, held: _Held, size: int) -> Array | None:
    """Last tick's (u, w) of level p in this tick's coordinates (z, w), when the sizes agree."""
    if p >= len(warm) or warm[p].size != held.u.size + size - held.free:
        return None
    n = held.u.size
    du = warm[p][:n] - held.u
    return np.concatenate([du if held.N is None else held.N.T @ du, warm[p][n:]])


@lru_cache(maxsize=16)
def _no_rows(n: int) -> tuple[Array, Array]:
    """No coupled rows for n commands (read-only: shared by every call)."""
    C, d = np.zeros((0, n)), np.zeros(0)
    C.flags.writeable = d.flags.writeable = False
    return C, d


def _level0_rows(coupled, n: int) -> tuple[Array, Array]:
    """The coupled rows of level 0 at unit norm (none: empty)."""
    if coupled is None:
        return _no_rows(n)
    G, h = np.atleast_2d(np.asarray(coupled[0], dtype=float)), np.atleast_1d(np.asarray(coupled[1], dtype=float))
    if G.size == 0:
        return _no_rows(n)
    if G.shape != (h.size, n) or not (np.isfinite(G).all() and np.isfinite(h).all()):
        raise ValueError(f"coupled rows of level 0: need a finite G of shape (k, {n}) and h of shape (k,)")
    norm = np.linalg.norm(G, axis=1)
    live = norm > 1e-12
    if (h[~live] < 0).any():
        raise ValueError("coupled rows of level 0: a zero row with h < 0 makes level 0 empty")
    return G[live] / norm[live, None], h[live] / norm[live]


def _nearest_in_level0(lo, hi, C, d, solver, fallback) -> Array:
    """The point of level 0 (box and coupled rows) nearest the origin."""
    n = lo.size
    G = np.vstack([C, np.eye(n), -np.eye(n)])
    x, _, _ = _solve_robustly(np.eye(n), np.zeros(n), G, np.concatenate([d, hi, -lo]), solver, None, fallback)
    return np.minimum(np.maximum(x, lo), hi)


def _separable(level: tuple[Array, Array, Array, Array]) -> tuple[Array, Array] | None:
    """A single level of equalities on single components (tracking tasks such as (7.7)'s)
    splits per component: with num_j = sum rho a b and den_j = sum rho a^2 over its rows,
    u_j = clip(num_j / den_j, lo_j, hi_j) is its exact solution in the box, with no
    solver call, and (num, den) its objective. None when the level is not of that form."""
    A, l_, h_, rho = level
    # (lists compare faster than arrays this small; one nonzero in each row, and as many
    # nonzeros as rows, is one nonzero per row)
    # (a row whose entry is below ZERO_ROW is a zero row: its square can underflow to 0)
    if np.count_nonzero(A) != A.shape[0] or l_.tolist() != h_.tolist() or not (abs(A).max(axis=1) > ZERO_ROW).all():
        return None
    # with one nonzero a per row, A' (rho b) and (A * A)' rho are those per-column sums, scaled
    # so that the largest curvature is 1 whatever the rows' size (the regularisation's scale)
    num, den = A.T @ (rho * l_), (A * A).T @ rho
    top = den.max()
    return num / top, den / top
