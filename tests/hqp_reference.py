"""Independent references for the strict-priority QP, written apart from ``qpctl.hqp`` (plain,
no shortcuts, no shared helpers) so that tests and ``bench/qp_fuzz.py`` judge it against code
it did not write.

- :func:`elimination_optimum`: the closed-form lexicographic optimum of equality levels with
  no bound binding: solve level 1 by least squares, parametrise its solution set as
  u = u_1 + N_1 z (N_1 an orthonormal null-space basis from an SVD), solve level 2 in z, and
  so on. Each level's residual is then unique.
- :func:`reference_cascade`: any levels (equalities and intervals) in a box: each level solved
  in the coordinates z of the levels above held by elimination, with a solver other than the
  one under test; rows met inside their interval are held as inequalities.
- :func:`lexicographically_worse`: the comparison of two residual sequences.
- :func:`first_worse_level`: the comparison of two commands level by level, each level's
  difference of objectives computed exactly enough to tell which is better.
- :func:`exact_objective`: a level's objective at a command in rational arithmetic, with no
  rounding at all, to settle a comparison that :func:`first_worse_level` leaves to its noise.
"""

from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import qpsolvers

RANK_TOL = 1e-9  # singular values of unit rows in orthonormal free directions below this are zero
SLACK_ATOL = 1e-9  # a slack below this (rows at unit norm) counts as met
REFERENCE_OPTIONS = {
    "proxqp": dict(eps_abs=1e-12, eps_rel=0.0),
    "clarabel": dict(tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12, verbose=False),
    "daqp": dict(primal_tol=1e-12, eps_prox=1e-6, eta_prox=1e-12),
}


def _rows(level):
    A = np.vstack([t.A for t in level])
    lower = np.concatenate([t.lower for t in level])
    upper = np.concatenate([t.upper for t in level])
    rho = np.concatenate([t.weights for t in level])
    return A, lower, upper, rho


def residual_of(level, u) -> float:
    """sqrt(sum rho w^2) of the rows' distances outside their intervals at u."""
    A, lower, upper, rho = _rows(level)
    y = A @ u
    w = y - np.clip(y, lower, upper)
    return float(np.sqrt(rho @ (w * w)))


def _null_basis(M, N):
    """N times an orthonormal basis of the null space of M (in the coordinates of N)."""
    if M.shape[0] == 0 or N.shape[1] == 0:
        return N
    _, s, vt = np.linalg.svd(M)
    # absolute: M's rows are unit rows seen in the orthonormal directions N, so a singular
    # value is how much of them is left there (relative to the largest, a row almost
    # orthogonal to N would still count as holding a direction)
    rank = int(np.sum(s > RANK_TOL)) if s.size else 0
    return N @ vt[rank:].T


def elimination_optimum(levels, n: int) -> tuple[np.ndarray, list[float]]:
    """u and each level's residual for levels of equality rows, bounds ignored."""
    u, N = np.zeros(n), np.eye(n)
    for level in levels:
        A, b, _, rho = _rows(level)
        sq = np.sqrt(rho)
        M, c = (A * sq[:, None]) @ N, sq * (b - A @ u)
        if N.shape[1]:
            z = np.linalg.lstsq(M, c, rcond=RANK_TOL)[0]
            u = u + N @ z
        unit = A / np.linalg.norm(A, axis=1, keepdims=True).clip(1e-300)
        N = _null_basis(unit @ N, N)
    return u, [residual_of(lv, u) for lv in levels]


def reference_cascade(levels, lo, hi, solver: str) -> tuple[np.ndarray, list[float]]:
    """u and each level's residual: the levels in order, each solved over (z, w) with
    u = u_p + N z, the box and the held inequality rows written in z, by ``solver``."""
    n = lo.size
    u, N = np.clip(np.zeros(n), lo, hi), np.eye(n)
    C, d = np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([hi, -lo])  # held: C u <= d
    for level in levels:
        A, lower, upper, rho = _rows(level)
        norm = np.linalg.norm(A, axis=1)
        A, lower, upper = A / norm[:, None], lower / norm, upper / norm
        rho = rho * norm**2
        eq = lower == upper
        r, k = N.shape[1], int((~eq).sum())
        if r:
            Ai, li, ui = A[~eq], lower[~eq], upper[~eq]
            ai = Ai @ u
            fin_u, fin_l = np.isfinite(ui), np.isfinite(li)
            # l <= a (u + N z) - w <= h  ->  rows in (z, w)
            Gz = np.vstack([C @ N, (Ai @ N)[fin_u], -(Ai @ N)[fin_l]])
            Gw = np.vstack([np.zeros((C.shape[0], k)), -np.eye(k)[fin_u], np.eye(k)[fin_l]])
            h = np.concatenate([np.maximum(d - C @ u, 0.0), (ui - ai)[fin_u], (ai - li)[fin_l]])
            Ae, be, re = A[eq] @ N, lower[eq] - A[eq] @ u, rho[eq]
            P = np.zeros((r + k, r + k))
            q = np.zeros(r + k)
            # a tiny curvature on the directions the level leaves free only: a uniform one
            # would bias a weak direction, and residuals (square roots) magnify such a bias
            top = rho.max()  # the objective scaled so that its largest weight is 1
            lam, V = np.linalg.eigh((Ae.T * re) @ Ae / top)
            P[:r, :r] = (V * np.where(lam < 1e-10, 1e-12, lam)) @ V.T
            q[:r] = -(Ae.T * re) @ be / top
            P[r:, r:] = np.diag(rho[~eq] / top)
            keep = np.linalg.norm(np.hstack([Gz, Gw]), axis=1) > 1e-12
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # qpsolvers' notes on converting to sparse matrices
                x = qpsolvers.solve_qp(P, q, np.hstack([Gz, Gw])[keep], h[keep], solver=solver,
                                       **REFERENCE_OPTIONS.get(solver, {}))
            if x is None:
                raise RuntimeError(f"reference: {solver} found no solution")
            u = u + N @ x[:r]
        y = A @ u
        w = y - np.clip(y, lower, upper)
        fixed = eq | (np.abs(w) > SLACK_ATOL)
        N = _null_basis(A[fixed] @ N, N)
        met = ~fixed
        up, dn = met & np.isfinite(upper), met & np.isfinite(lower)
        C = np.vstack([C, A[up], -A[dn]])
        d = np.concatenate([d, np.maximum(upper[up], y[up]), -np.minimum(lower[dn], y[dn])])
    return u, [residual_of(lv, u) for lv in levels]


def level_scale(level, u) -> float:
    """What a residual of the level is measured against: sqrt(sum rho |a_i|^2) max(1, |u|),
    the change of the residual when u moves by its own size (plus one)."""
    A, _, _, rho = _rows(level)
    return float(np.sqrt(rho @ np.sum(A * A, axis=1)) * max(1.0, np.linalg.norm(u)))


def lexicographically_worse(got, ref, scales, rtol: float = 1e-6, atol: float = 1e-9,
                            strict_rtol: float = 1e-9, strict_atol: float = 1e-12) -> int | None:
    """The first level (1-based) where ``got`` is worse than ``ref`` by more than
    rtol max(got, ref) + atol scale while ``ref`` is nowhere above it worse than ``got`` by
    more than strict_rtol max + strict_atol scale; else None.

    The second condition is strict priority applied to the reference: a reference that gives
    up even a rounding error at a higher level may gain any amount below it (an ill-conditioned
    hierarchy has a lower optimum with a huge Lipschitz constant in the higher residuals), and
    that gain says nothing against ``got``."""
    for p, (g, r, sc) in enumerate(zip(got, ref, scales)):
        if r > g + strict_atol * sc + strict_rtol * max(r, g):
            return None  # the reference is worse here: below, it may be better for that reason
        if g > r + atol * sc + rtol * max(r, g):
            return p + 1
    return None


ROUNDING = 64 * np.finfo(float).eps  # what evaluating a level's slacks at a command can be off by


def first_worse_level(levels, u, u_ref, scales, rtol: float = 1e-6, atol: float = 1e-9) -> int | None:
    """The first level (1-based) where ``u`` is worse than ``u_ref`` by more than
    rtol max(r, r_ref) + atol scale in the residual r = sqrt(f), f = sum rho w^2, unless
    ``u_ref`` is worse at a level above it; else None.

    "Worse above" is read from the difference of the objectives computed row by row,
    f - f_ref = sum rho (w - w_ref)(w + w_ref), with w - w_ref = a (u - u_ref) where both
    slacks lie on the same side of the row's interval: accurate to the rounding of that
    difference (:func:`_difference`), not to that of f. A level whose residual is large (rows
    far from their targets) hides in f a small row that one command meets and the other
    leaves at 1e-4, but not in the difference. A reference that gives up anything measurable
    at a level is lexicographically worse there, whatever it gains below (an ill-conditioned
    hierarchy can trade 1e-14 of a level for 1e-5 of the next).

    It is also worse there when it leaves some row further outside than ``u`` does and none
    nearer, each beyond the rounding of that row's slack (:func:`_dominated`): f_ref > f then
    for any positive weights. The difference cannot show that when a large row's rounding
    swamps it: fuzz case 68717's level 2 has a row of value 391 whose one ulp moves f by
    2.3e-10, and the reference left two weak rows 1.4e-5 outside (3.5e-11 of f) where ``u``
    meets them, and used that room at level 3."""
    for p, level in enumerate(levels):
        A, lower, upper, rho = _rows(level)
        rows = _row_differences(A, lower, upper, u, u_ref)  # (read by both tests below)
        diff, noise, w, w_ref = _difference(rho, rows)
        if diff < -noise or _dominated(rows):
            return None
        r, r_ref = float(np.sqrt(rho @ (w * w))), float(np.sqrt(rho @ (w_ref * w_ref)))
        if r > r_ref + atol * scales[p] + rtol * max(r, r_ref):
            return p + 1
    return None


def exact_objective(level, u) -> Fraction:
    """sum rho w^2 of one level at ``u``, exactly: the float rows, bounds, weights and command
    are exact binary fractions, and so is everything computed from them here."""
    A, lower, upper, rho = _rows(level)
    x = [Fraction(float(c)) for c in u]
    total = Fraction(0)
    for a, lo, hi, r in zip(A, lower, upper, rho):
        y = sum((Fraction(float(c)) * xc for c, xc in zip(a, x)), Fraction(0))
        w = Fraction(0)
        if np.isfinite(hi) and y > Fraction(float(hi)):
            w = y - Fraction(float(hi))
        elif np.isfinite(lo) and y < Fraction(float(lo)):
            w = y - Fraction(float(lo))
        total += Fraction(float(r)) * w * w
    return total


def _row_differences(A, lower, upper, u, u_ref):
    """Both slacks w and w_ref of each row, w - w_ref (a (u - u_ref) where both lie on the same
    side of the interval: accurate to the rounding of a du, not of a u) and a bound on each
    difference's rounding, before the factor ROUNDING."""
    y, y_ref = A @ u, A @ u_ref
    w, w_ref = y - np.clip(y, lower, upper), y_ref - np.clip(y_ref, lower, upper)
    same = np.sign(w) == np.sign(w_ref)  # both above, both below, or both inside (0 - 0)
    du = u - u_ref
    dw = np.where(same & (w != 0), A @ du, w - w_ref)
    bound = np.abs(np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper, 0.0)))
    err = np.where(same, np.abs(A) @ np.abs(du), np.abs(A) @ np.maximum(np.abs(u), np.abs(u_ref)) + bound)
    return w, w_ref, dw, err


def _difference(rho, rows):
    """f(u) - f(u_ref) for one level and a bound on its rounding error, and both slacks, from
    the level's :func:`_row_differences`."""
    w, w_ref, dw, err = rows
    sums = w + w_ref
    diff = float(np.sum(rho * dw * sums))
    return diff, ROUNDING * (float(np.sum(rho * err * np.abs(sums))) + abs(diff)), w, w_ref


def _dominated(rows) -> bool:
    """Whether ``u_ref`` leaves some row of the level further outside its interval than ``u``
    does and none nearer, each beyond the rounding of that row's difference (``rows``: the
    level's :func:`_row_differences`)."""
    w, w_ref, dw, err = rows
    # |w_ref| - |w|: -sign(w) (w - w_ref) on the same side (exact to err), else as computed
    gap = np.where(np.sign(w) == np.sign(w_ref), -np.sign(w) * dw, np.abs(w_ref) - np.abs(w))
    tol = ROUNDING * err
    return bool((gap > tol).any() and not (gap < -tol).any())


SIZES = (2, 3, 6, 7, 12)


def random_case(rng: np.random.Generator):
    """A random hierarchy as the issue on exact priorities draws them: m in SIZES commands,
    1 to 4 levels of equality rows, interval rows or both, of full or deficient rank (rows
    that combine fewer random rows, or repeat a higher level's), each level scaled by a
    factor in [1e-2, 1e2] and its rows by 0.1, 1 or 10 at random, and a box that is far away (inactive) or tight (active). Returns
    (levels, lo, hi, kind): kind "equality_free" when every row is an equality and the box is
    far (the elimination optimum applies), else "general"."""
    from qpctl.task import Task

    m = int(rng.choice(SIZES))
    far = rng.uniform() < 0.5
    only_eq = rng.uniform() < 0.5
    seen_rows = []
    levels = []
    for p in range(int(rng.integers(1, 5))):
        k = int(rng.integers(1, min(m, 4) + 2))
        if rng.uniform() < 0.3:  # deficient rank: combinations of fewer rows
            base = rng.normal(size=(max(1, k - int(rng.integers(1, k + 1))), m))
            A = rng.normal(size=(k, base.shape[0])) @ base
        else:
            A = rng.normal(size=(k, m))
        if seen_rows and rng.uniform() < 0.2:  # a row of a higher level again
            A[0] = seen_rows[int(rng.integers(len(seen_rows)))] * rng.uniform(-2, 2)
        # a scale per level over four orders of magnitude, and rows within it by 0.1, 1 or 10
        A *= 10.0 ** rng.uniform(-2, 2) * rng.choice([0.1, 1.0, 10.0], size=(k, 1))
        seen_rows += list(A)
        b = A @ rng.normal(size=m) + rng.normal(size=k) * rng.uniform(0, 1)
        kind = "eq" if only_eq else str(rng.choice(["eq", "interval", "both"]))
        lower, upper = b.copy(), b.copy()
        if kind != "eq":
            width = np.abs(A).sum(axis=1) * rng.uniform(0, 0.5, k)
            is_int = np.ones(k, bool) if kind == "interval" else rng.uniform(size=k) < 0.5
            one_sided = rng.uniform(size=k) < 0.3
            lower = np.where(is_int, b - width, b)
            upper = np.where(is_int, np.where(one_sided, np.inf, b + width), b)
        levels.append([Task(f"l{p}", A, lower, upper, rng.uniform(0.1, 10, k))])
    if far:
        lo, hi = -1000.0 * np.ones(m), 1000.0 * np.ones(m)
    else:
        lo = -rng.uniform(0.05, 1.5, m)
        hi = lo + rng.uniform(0.05, 2.0, m)
    return levels, lo, hi, "equality_free" if (far and only_eq) else "general"

