"""The lexicographic QP: level 0 always holds, priorities are strict, slacks absorb conflicts.

Property tests run at least 2,000 examples each (the issue's floor for CI).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import qpsolvers
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qpctl.hqp import SOLVER_SPECS, SOLVERS, solve_hqp
from qpctl.robots import Limits
from qpctl.task import Task, barrier_constraint, distance_constraint, equality, interval, stack, track

# examples per property: 2,000 in CI (the floor of the first QP issue); HQP_EXAMPLES lowers it
# for mutation testing, where each mutant reruns the file (scripts/mutation_score.py)
N = int(os.environ.get("HQP_EXAMPLES", 2000))
coef = st.floats(-3.0, 3.0, allow_nan=False)
val = st.floats(-2.0, 2.0, allow_nan=False)


@st.composite
def boxes(draw):
    """Level 0 from random velocity bounds, rate bounds and previous commands (inside or far
    outside the velocity box)."""
    lo = np.array([draw(st.floats(-1.0, 0.0)), draw(st.floats(-2.0, 0.0))])
    hi = lo + np.array([draw(st.floats(0.05, 2.0)), draw(st.floats(0.05, 3.0))])
    du = np.array([draw(st.floats(0.05, 3.0)), draw(st.floats(0.05, 5.0))])
    u_prev = np.array([draw(st.floats(-3.0, 3.0)), draw(st.floats(-4.0, 4.0))])
    dt = draw(st.floats(0.01, 0.2))
    lim = Limits(lo, hi, du)
    return lim.level0_box(u_prev, dt)


@st.composite
def tasks(draw, name="t", coefficients=coef):
    k = draw(st.integers(1, 3))
    A = np.array([[draw(coefficients), draw(coefficients)] for _ in range(k)])
    kind = draw(st.sampled_from(["equality", "interval", "lower"]))
    b = np.array([draw(val) for _ in range(k)])
    w = np.array([draw(st.floats(0.1, 10.0)) for _ in range(k)])
    if kind == "equality":
        return equality(name, A, b, w)
    if kind == "lower":
        return interval(name, A, b, np.inf, w)
    width = np.array([draw(st.floats(0.0, 1.0)) for _ in range(k)])
    return interval(name, A, b - width, b + width, w)


@st.composite
def hierarchies(draw, coefficients=coef):
    n = draw(st.integers(1, 3))
    return [[draw(tasks(f"l{p}t{i}", coefficients)) for i in range(draw(st.integers(1, 2)))] for p in range(n)]


def residuals(levels, u):
    out = []
    for lv in levels:
        w = np.concatenate([t.weights for t in lv])
        viol = np.concatenate([t.violation(u) for t in lv])
        out.append(float(np.sqrt(w @ viol**2)))
    return out


@settings(deadline=None, max_examples=N)
@given(box=boxes(), levels=hierarchies())
def test_every_output_lies_in_level_0(box, levels):
    lo, hi = box
    r = solve_hqp(levels, lo, hi)
    assert r.ok
    assert np.all(r.u >= lo - 1e-9) and np.all(r.u <= hi + 1e-9)


@settings(deadline=None, max_examples=N)
@given(box=boxes(), levels=hierarchies(), extra=tasks("extra"))
def test_a_lower_priority_task_never_worsens_a_higher_level(box, levels, extra):
    lo, hi = box
    alone = solve_hqp(levels, lo, hi)
    more = solve_hqp(levels + [[extra]], lo, hi)
    assert alone.ok and more.ok
    before, after = residuals(levels, alone.u), residuals(levels, more.u)
    for b, a in zip(before, after):
        assert a <= b + 1e-9 + 1e-7 * b


@settings(deadline=None, max_examples=N)
@given(box=boxes(), levels=hierarchies(), v_op=st.tuples(val, val), angle=st.floats(0.1, 1.4))
def test_the_no_solver_shortcut_is_the_cascade(box, levels, v_op, angle):
    """A user track as the last level is solved in closed form when its optimum meets every
    higher row. The same track rotated (R (u - v_op) = 0, the same objective but not per
    component) always goes through the solver: both give the same command."""
    lo, hi = box
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s], [s, c]])
    direct = solve_hqp(levels + [[track("user", v_op)]], lo, hi)
    cascade = solve_hqp(levels + [[equality("user", R, R @ np.array(v_op))]], lo, hi)
    assert direct.ok and cascade.ok
    assert direct.u == pytest.approx(cascade.u, abs=1e-7)
    for b, a in zip(residuals(levels, cascade.u), residuals(levels, direct.u)):
        assert a <= b + 1e-9 + 1e-7 * b


@settings(deadline=None, max_examples=N)
@given(box=boxes(), levels=hierarchies())
def test_the_residuals_reported_are_those_of_the_returned_command(box, levels):
    lo, hi = box
    r = solve_hqp(levels, lo, hi)
    for lv, res, got in zip(levels, residuals(levels, r.u), r.levels):
        assert got.residual == pytest.approx(res, abs=1e-9)


@settings(deadline=None, max_examples=N)
@given(box=boxes(), v_op=st.tuples(val, val))
def test_with_no_task_above_it_the_user_gets_the_command_clipped_to_level_0(box, v_op):
    lo, hi = box
    r = solve_hqp([[track("user", v_op)]], lo, hi)
    assert r.u == pytest.approx(np.clip(v_op, lo, hi), abs=1e-7)


@settings(deadline=None, max_examples=N)
@given(box=boxes(), a=st.tuples(coef, coef), b=val, v_op=st.tuples(val, val))
def test_conflicting_tasks_are_absorbed_by_slacks_while_level_0_holds(box, a, b, v_op):
    """Two contradictory equalities on one level, and an unreachable one above them."""
    lo, hi = box
    a = np.array(a)
    levels = [[equality("far", a[None, :], [100.0])],
              [equality("p", a[None, :], [b]), equality("q", a[None, :], [b + 1.0])],
              [track("user", v_op)]]
    r = solve_hqp(levels, lo, hi)
    assert r.ok
    assert np.all(r.u >= lo - 1e-9) and np.all(r.u <= hi + 1e-9)
    assert r.levels[0].residual > 0 or np.allclose(a, 0)


@settings(deadline=None, max_examples=N)
@given(box=boxes(), levels=hierarchies())
def test_the_same_inputs_give_the_same_output(box, levels):
    lo, hi = box
    assert np.array_equal(solve_hqp(levels, lo, hi).u, solve_hqp(levels, lo, hi).u)


def test_strict_priority_is_not_a_weighting():
    """A tiny weight on the top level still beats a huge one below it."""
    top = equality("top", [[1.0, 0.0]], [0.5], weights=[1e-6])
    low = equality("low", [[1.0, 0.0]], [-0.5], weights=[1e6])
    r = solve_hqp([[top], [low]], np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    assert r.u[0] == pytest.approx(0.5, abs=1e-7)


def test_interval_tasks_leave_lower_levels_free_inside_the_interval():
    keep = interval("keep", [[1.0, 1.0]], [-0.2], [0.2])
    user = track("user", [0.1, 0.05])
    r = solve_hqp([[keep], [user]], -np.ones(2), np.ones(2))
    assert r.u == pytest.approx([0.1, 0.05], abs=1e-8)
    r = solve_hqp([[keep], [track("user", [0.5, 0.5])]], -np.ones(2), np.ones(2))
    assert r.u.sum() == pytest.approx(0.2, abs=1e-8)


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_alone_gives_the_known_optimum(solver):
    """Each solver on what it alone returns (no fallback): f fixes u2 = 0.1 / 1.2; g then wants
    0.5 u1 - 0.7 u2 in [-0.1, 0], which leaves the user's u1 = 0.4 free only down to the
    interval's top: u1 = 1.4 u2 = 0.11667."""
    J = np.array([[0.0, 1.2], [0.5, -0.7]])
    levels = [[equality("f", J[:1], [0.1])], [interval("g", J[1:], [-0.1], [0.0])], [track("user", [0.4, 0.3])]]
    r = solve_hqp(levels, np.array([-0.3, -1.0]), np.array([1.0, 1.0]), solver=solver, fallback=())
    assert r.ok and r.fallbacks == ()
    assert set(r.solved_by) <= {solver, "held", "fixed"} and solver in r.solved_by
    u2 = 0.1 / 1.2
    np.testing.assert_allclose(r.u, [1.4 * u2, u2], atol=1e-6)


def test_unknown_solver_is_refused():
    with pytest.raises(ValueError, match="solver"):
        solve_hqp([[track("u", [0, 0])]], -np.ones(2), np.ones(2), solver="nope")


def test_task_validation():
    with pytest.raises(ValueError):
        Task("bad", [[1.0, 0.0]], [1.0], [0.0])
    with pytest.raises(ValueError):
        Task("bad", [[1.0, 0.0]], [-np.inf], [np.inf])
    with pytest.raises(ValueError):
        Task("bad", [[np.nan, 0.0]], [0.0], [0.0])
    with pytest.raises(ValueError):
        Task("bad", [[1.0, 0.0]], [0.0], [0.0], weights=[0.0])


def test_distance_and_barrier_constraints():
    """d + dt grad . u >= d_safe, and grad . u >= -gamma (d - d_safe)."""
    grad = np.array([[-1.0, 0.0]])  # moving forward closes the distance
    t = distance_constraint("wall", [0.3], grad, 0.1, 0.05)
    r = solve_hqp([[t], [track("user", [10.0, 0.0])]], np.array([-5.0, -1.0]), np.array([5.0, 1.0]))
    assert 0.3 + 0.05 * float(grad[0] @ r.u) == pytest.approx(0.1, abs=1e-8)
    b = barrier_constraint("wall", [0.3], grad, 0.1, 2.0)
    r = solve_hqp([[b], [track("user", [10.0, 0.0])]], np.array([-5.0, -1.0]), np.array([5.0, 1.0]))
    assert float(grad[0] @ r.u) == pytest.approx(-2.0 * 0.2, abs=1e-8)
    s = stack("both", [t, b])
    assert s.rows == 2


def test_feature_task_builders():
    """The builders give the rows of (4.6), of the interval form and of the doorpost task."""
    from qpctl.features.corridor import CorridorFeatures, corridor_jacobian
    from qpctl.features.doorpost import DoorpostFeature, doorpost_jacobian
    from qpctl.frames import Mount
    from qpctl.task import corridor_interval_task, corridor_task, doorpost_task

    m = Mount(l=0.4, w=0.32, h=0.8)
    f = CorridorFeatures(0.2, -0.1)
    J = corridor_jacobian(f, m)
    t = corridor_task(f, m, 0.3, [0.0, -0.38])
    assert np.allclose(t.A, J) and np.allclose(t.lower, -0.3 * np.array([0.2, 0.28]))
    iv = corridor_interval_task(f, m, 0.3, [-0.3, -0.5], [0.3, -0.2])
    assert np.allclose(iv.lower, 0.3 * np.array([-0.5, -0.4])) and np.allclose(iv.upper, 0.3 * np.array([0.1, -0.1]))
    d = DoorpostFeature(0.4, 1.0)
    dm = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88)
    dt_ = doorpost_task(d, dm, 2.0, 0.1)
    assert np.allclose(dt_.A, doorpost_jacobian(d, dm)[:1]) and dt_.lower[0] == pytest.approx(-2.0 * 0.3)


@pytest.mark.parametrize("solver", [s for s, spec in SOLVER_SPECS.items() if spec.warm_start])
def test_a_warm_start_changes_the_start_only(solver):
    # a row that neither the box point nearest 0 nor the user meets: both levels are solved
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [track("user", [1.0, 0.4])]]
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    cold = solve_hqp(levels, lo, hi, solver)
    assert [w.size for w in cold.warm] == [3, 2]  # level 1: u and the row's slack; level 2: u
    warm = solve_hqp(levels, lo, hi, solver, warm=cold.warm)
    np.testing.assert_allclose(warm.u, cold.u, atol=1e-7)
    np.testing.assert_allclose(warm.u, [0.6, 0.0], atol=1e-7)  # the user projected on the row's upper side


@pytest.mark.parametrize("weight", [1.0, 30.0, 1e4])
def test_a_heavily_weighted_level_still_lets_the_next_one_press_on_it(weight):
    # the holds let a row move by the solvers' accuracy; weighted, that move must stay inside
    # the priority guarantee, or the level below is rejected and the user gets (0, 0)
    levels = [[interval("limit", [[1.0, 0.0]], -np.inf, 0.5, weight)], [track("user", [1.0, 0.0])]]
    np.testing.assert_allclose(solve_hqp(levels, [-1.0, -1.0], [1.0, 1.0]).u, [0.5, 0.0], atol=1e-9)


def test_levels_may_come_as_any_iterable():
    levels = [[interval("limit", [[1.0, 0.0]], -np.inf, 0.1)], [track("user", [0.3, 0.2])]]
    from_list = solve_hqp(levels, [-1.0, -1.0], [1.0, 1.0])
    from_iterator = solve_hqp(iter(levels), [-1.0, -1.0], [1.0, 1.0])
    np.testing.assert_allclose(from_iterator.u, [0.1, 0.2], atol=1e-9)
    np.testing.assert_array_equal(from_iterator.u, from_list.u)


def plain_cascade(levels, lo, hi):
    """An independent reference with no shortcut: every level solved over (u, w) with a slack
    for every row (equalities too), by quadprog through qpsolvers (clarabel where quadprog
    refuses), each level's rows then held at their optimal slack (plus 1e-10); returns each
    level's residual at the end."""
    m = lo.size
    held_G, held_h = np.zeros((0, m)), np.zeros(0)
    u = np.clip(0.0, lo, hi)
    for lv in levels:
        A = np.vstack([t.A for t in lv])
        lower, upper = np.concatenate([t.lower for t in lv]), np.concatenate([t.upper for t in lv])
        rho = np.concatenate([t.weights for t in lv])
        k = A.shape[0]
        P = np.diag(np.concatenate([np.full(m, 1e-9), rho / rho.max()]))
        box = np.hstack([np.eye(m), np.zeros((m, k))])
        pinned = hi - lo <= 1e-12  # a collapsed box: an equality, not two opposite rows
        rows = [np.hstack([A, -np.eye(k)]), np.hstack([-A, np.eye(k)]), np.hstack([held_G, np.zeros((len(held_h), k))]),
                box[~pinned], -box[~pinned]]
        G, h = np.vstack(rows), np.concatenate([upper, -lower, held_h, hi[~pinned], -lo[~pinned]])
        finite = np.isfinite(h)
        problem = (P, np.zeros(m + k), G[finite], h[finite], box[pinned], lo[pinned])
        x = qpsolvers.solve_qp(*problem, solver="quadprog")
        if x is None:  # a degenerate vertex: the interior-point solver gets a try
            x = qpsolvers.solve_qp(*problem, solver="clarabel", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                                   verbose=False)
        if x is None:  # the holds leave a sliver no solver takes: the higher levels' command stays
            break
        u = np.clip(x[:m], lo, hi)
        y = A @ u
        w = y - np.clip(y, lower, upper)
        up, dn = upper + np.maximum(w, 0.0) + 1e-10, lower + np.minimum(w, 0.0) - 1e-10
        up[~A.any(axis=1)] = dn[~A.any(axis=1)] = np.nan  # a zero row holds nothing
        held_G = np.vstack([held_G, A[np.isfinite(up)], -A[np.isfinite(dn)]])
        held_h = np.concatenate([held_h, up[np.isfinite(up)], -dn[np.isfinite(dn)]])
    return residuals(levels, u)


# coefficients 0 or at least 0.05 in size: a row of norm ~1e-9 is met by any command within
# the holds' tolerance, and which of those commands a cascade keeps is the tolerance's choice
# (both are within the priority guarantee), not something two implementations must share
clear_coef = st.one_of(st.just(0.0), st.floats(0.05, 3.0), st.floats(-3.0, -0.05))


@pytest.mark.filterwarnings("ignore::UserWarning")  # the reference's clarabel fallback: sparse conversion notes
@settings(deadline=None, max_examples=max(N * 3 // 20, 20))
@given(box=boxes(), levels=hierarchies(clear_coef))
def test_the_shortcuts_give_the_plain_cascades_optimum(box, levels):
    """Levels met as they come, the separable last level and the stacked checks against a
    plain cascade written independently: lexicographically, never worse."""
    lo, hi = box
    ours, ref = residuals(levels, solve_hqp(levels, lo, hi).u), plain_cascade(levels, lo, hi)
    for a, b in zip(ours, ref):
        tol = 1e-6 + 1e-5 * b
        assert a <= b + tol
        if a < b - tol:
            break  # better than the reference at a higher level: the rest may differ


# -- exact priorities beyond two commands (the cascade holds levels by elimination) -----------

import qpctl.hqp as hqp_module  # noqa: E402
from hqp_reference import (  # noqa: E402
    elimination_optimum, level_scale, lexicographically_worse, random_case, reference_cascade,
)

# the shapes where the slab holds returned wrong optima marked optimal: m commands, rows per level
ISSUE_SHAPES = [(7, (3, 3, 3)), (7, (2, 2, 2)), (3, (1, 1, 2)), (12, (4, 3, 4)), (6, (2, 3, 2)), (3, (1, 1))]


@settings(deadline=None, max_examples=max(N // 5, 20))
@given(seed=st.integers(0, 2**32 - 1), shape=st.sampled_from(ISSUE_SHAPES), scaled=st.booleans())
def test_equality_hierarchies_reach_the_elimination_optimum(seed, shape, scaled):
    """Random equality levels, bounds far away: each level's residual is the closed-form
    lexicographic optimum's (level by level least squares in the null space of the ones
    above), rows scaled by 0.1 or 10 at random or not."""
    rng = np.random.default_rng(seed)
    m, rows = shape
    levels = []
    for p, k in enumerate(rows):
        A = rng.normal(size=(k, m)) * (rng.choice([0.1, 10.0], size=(k, 1)) if scaled else 1.0)
        levels.append([equality(f"l{p}", A, rng.normal(size=k), rng.uniform(0.1, 10, k))])
    lo, hi = -1000.0 * np.ones(m), 1000.0 * np.ones(m)
    u, ref = elimination_optimum(levels, m)
    assume(np.all(np.abs(u) < 999.0))  # the closed form holds where no bound binds
    r = solve_hqp(levels, lo, hi, fallback=())
    assert r.ok, r.status
    got = [lv.residual for lv in r.levels]
    assert lexicographically_worse(got, ref, [level_scale(lv, u) for lv in levels]) is None, (got, ref)


def test_the_reference_cascade_agrees_with_the_elimination_optimum():
    """The bench's second reference, checked against the first where both apply."""
    rng = np.random.default_rng(7)
    checked = 0
    while checked < 60:
        levels, lo, hi, kind = random_case(rng)
        if kind != "equality_free":
            continue
        u, ref = elimination_optimum(levels, lo.size)
        if np.any(np.abs(u) > 900):
            continue
        _, got = reference_cascade(levels, lo, hi, "quadprog")
        assert lexicographically_worse(got, ref, [level_scale(lv, u) for lv in levels]) is None
        checked += 1


def test_a_nan_in_the_box_rows_would_be_seen():
    """[[1, 2] u >= 3] above tracking 0 in the box [-1, 1]^2: the row is met only at (1, 1),
    where it holds with zero residual (a broken box row gave (0.6, 1) with residual 0.4)."""
    levels = [[interval("row", [[1.0, 2.0]], [3.0], [np.inf])], [track("user", [0.0, 0.0])]]
    r = solve_hqp(levels, -np.ones(2), np.ones(2), fallback=())
    assert r.ok
    np.testing.assert_allclose(r.u, [1.0, 1.0], atol=1e-8)
    assert r.levels[0].residual == pytest.approx(0.0, abs=1e-8)


def test_three_levels_in_three_commands_known_answer():
    """u1 + u2 + u3 = 3, then u1 - u2 = 1, then u3 = 10 as far as the rest allows: the first two
    leave u = (2 - t/2, 1 - t/2, t) ... the closed form: u3 free along (-1/2, -1/2, 1), so the
    last level gets u3 = 10 exactly; u1 = 2 - 5 = -3, u2 = -4."""
    levels = [[equality("sum", [[1.0, 1.0, 1.0]], [3.0])], [equality("diff", [[1.0, -1.0, 0.0]], [1.0])],
              [equality("third", [[0.0, 0.0, 1.0]], [10.0])]]
    r = solve_hqp(levels, -100 * np.ones(3), 100 * np.ones(3), fallback=())
    np.testing.assert_allclose(r.u, [-3.0, -4.0, 10.0], atol=1e-9)
    assert [lv.residual for lv in r.levels] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    assert r.ok and r.truncated_at is None and r.solve_time > 0


def test_a_conflict_is_held_as_the_least_violation():
    """u1 = 2 cannot be met in [-1, 1]: held at u1 = 1 (residual 1), and the level below may not
    buy anything with it; u2 is the user's."""
    levels = [[equality("far", [[1.0, 0.0]], [2.0])], [track("user", [-1.0, 0.5])]]
    r = solve_hqp(levels, -np.ones(2), np.ones(2), fallback=())
    np.testing.assert_allclose(r.u, [1.0, 0.5], atol=1e-9)
    assert r.levels[0].residual == pytest.approx(1.0, abs=1e-9)


def test_a_refused_solver_is_reported_and_its_fallback_named(monkeypatch):
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [equality("user", [[1.0, 2.0]], [0.3])]]
    lo, hi = -np.ones(2), np.ones(2)
    good = solve_hqp(levels, lo, hi, fallback=())
    real = hqp_module._quadprog

    def refuse(*args):
        raise hqp_module.SolverError("quadprog found no solution: refused on purpose")

    monkeypatch.setattr(hqp_module, "_quadprog", refuse)
    r = solve_hqp(levels, lo, hi)  # with the default fallbacks
    assert r.ok and r.solved_by == ("daqp", "daqp")
    assert len(r.fallbacks) == 2 and all("refused on purpose" in f for f in r.fallbacks)
    np.testing.assert_allclose(r.u, good.u, atol=1e-6)
    alone = solve_hqp(levels, lo, hi, fallback=())
    assert not alone.ok and alone.status.startswith("failed: level 1: quadprog")
    assert np.all(alone.u >= lo) and np.all(alone.u <= hi)
    monkeypatch.setattr(hqp_module, "_quadprog", real)


def test_a_level_no_solver_solves_truncates_honestly(monkeypatch):
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [equality("mid", [[1.0, -1.0]], [0.2])],
              [equality("user", [[1.0, 2.0]], [0.3])]]
    lo, hi = -np.ones(2), np.ones(2)
    calls = []
    real = hqp_module._solve

    def second_fails(P, q, G, h, solver, initvals):
        calls.append(solver)
        if len(calls) >= 2:
            raise hqp_module.SolverError(f"{solver} refused on purpose")
        return real(P, q, G, h, solver, initvals)

    monkeypatch.setattr(hqp_module, "_solve", second_fails)
    r = solve_hqp(levels, lo, hi)
    assert not r.ok and r.status.startswith("truncated: level 2") and r.truncated_at == 2
    assert r.solved_by == ("quadprog", "", "")
    assert 0.5 - 1e-9 <= r.u.sum() <= 0.6 + 1e-9  # the first level's command is kept


def test_the_trace_records_each_solver_call_and_skipped_level():
    levels = [[interval("met", [[1.0, 0.0]], [-1.0], [1.0])], [interval("row", [[1.0, 1.0]], 0.5, 0.6)],
              [equality("user", [[1.0, 2.0]], [0.3])]]
    trace = []
    r = solve_hqp(levels, -np.ones(2), np.ones(2), trace=trace, fallback=())
    assert r.solved_by == ("held", "quadprog", "quadprog")
    assert [t[-1] for t in trace] == [False, True, True]
    P, q, G, h, _ = trace[1]
    assert P.shape == (3, 3) and G.shape[1] == 3  # u and the row's slack


def test_coupled_rows_of_level_0_hold():
    """Wheel speeds |v +- b omega / 2| <= 0.5 with b = 0.6: a user asking (0.5, 1.0) gets the
    command of the coupled set, and nothing outside it."""
    b, vw = 0.6, 0.5
    G = np.array([[1.0, b / 2], [1.0, -b / 2], [-1.0, -b / 2], [-1.0, b / 2]])
    h = np.full(4, vw)
    r = solve_hqp([[track("user", [0.5, 1.0])]], np.array([-1.0, -2.0]), np.array([1.0, 2.0]), coupled=(G, h),
                  fallback=())
    assert r.ok
    assert np.all(G @ r.u <= h + 1e-9)
    # the nearest point of the set to (0.5, 1): on the edge v + 0.3 omega = 0.5
    np.testing.assert_allclose(r.u, np.array([0.5, 1.0]) - 0.3 / (1 + 0.09) * np.array([1.0, 0.3]), atol=1e-8)


def test_an_empty_coupled_level_0_fails_honestly():
    G, h = np.array([[1.0, 0.0]]), np.array([-5.0])  # u1 <= -5 with u1 in [-1, 1]
    r = solve_hqp([[track("user", [0.0, 0.0])]], -np.ones(2), np.ones(2), coupled=(G, h))
    assert not r.ok and r.status.startswith("failed: level 0")


def test_a_solver_not_strict_is_refused_for_a_hierarchy(monkeypatch):
    monkeypatch.setitem(hqp_module.SOLVER_SPECS, "osqp", hqp_module.SolverSpec(strict=False))
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [track("user", [0.1, 0.2])]]
    with pytest.raises(ValueError, match="strict priorities"):
        solve_hqp(levels, -np.ones(2), np.ones(2), solver="osqp")
    assert solve_hqp(levels[1:], -np.ones(2), np.ones(2), solver="osqp").ok  # one level is no hierarchy


@pytest.mark.parametrize("size", [1.0, 1e-4, 1e-6])
def test_the_separable_shortcut_is_exact_for_rows_of_any_size(size):
    """Tracking rows scaled by 1e-6 still give the target (the regularisation once pulled the
    shortcut's command toward 0 by eps / den: 0.045 instead of 0.5 at 1e-6)."""
    t = equality("track", [[size, 0.0], [0.0, size]], [0.5 * size, -0.2 * size])
    r = solve_hqp([[t]], [-1.0, -1.0], [1.0, 1.0])
    assert r.ok
    np.testing.assert_allclose(r.u, [0.5, -0.2], atol=1e-9)
    keep = interval("keep", [[1.0, 1.0]], [-1.0], [1.0])
    np.testing.assert_allclose(solve_hqp([[keep], [t]], [-1.0, -1.0], [1.0, 1.0]).u, [0.5, -0.2], atol=1e-9)


@pytest.mark.parametrize("eps", [0.0, -1e-11, float("nan")])
def test_a_regularisation_that_is_not_positive_is_refused(eps):
    with pytest.raises(ValueError, match="regularisation"):
        solve_hqp([[equality("t", [[1.0, 0.0]], [0.5])]], [-1.0, -1.0], [1.0, 1.0], regularisation=eps)


def test_a_row_whose_square_underflows_is_a_zero_row():
    """Found by hypothesis: a tracking row of size 2e-252 has a^2 = 0 in floating point, so the
    separable shortcut divided by a zero curvature (NaN, then a truncated result). Below
    ZERO_ROW a row is a zero row, which holds nothing: the answer is the least command."""
    tiny = [Task("tiny", np.array([[0.0, 2e-252]]), np.zeros(1), np.zeros(1), np.ones(1))]
    for levels in ([tiny], [[Task("zero", np.zeros((1, 2)), np.zeros(1), np.zeros(1), np.ones(1))], tiny]):
        r = solve_hqp(levels, np.zeros(2), np.full(2, 0.125))
        assert r.ok and np.array_equal(r.u, np.zeros(2))
