"""The lexicographic QP: level 0 always holds, priorities are strict, slacks absorb conflicts.

Property tests run at least 2,000 examples each (the issue's floor for CI).
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
import qpsolvers
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qpctl.hqp import KEEP_WEIGHT, SOLVER_SPECS, SOLVERS, _descend, _Held, _into_box, solve_hqp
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
    """Each bad task is refused with the message that names its fault, wherever the bad row is."""
    two = [[1.0, 0.0], [0.0, 1.0]]
    for bad, message in [
        (lambda: Task("bad", [[1.0, 0.0]], [1.0], [0.0]), "need lower <= upper"),
        (lambda: Task("bad", two, [0.0, np.nan], [1.0, 1.0]), "need lower <= upper"),
        (lambda: Task("bad", [[1.0, 0.0]], [-np.inf], [np.inf]), "at least one finite bound"),
        (lambda: Task("bad", two, [0.0, -np.inf], [1.0, np.inf]), "at least one finite bound"),
        (lambda: Task("bad", [[np.nan, 0.0]], [0.0], [0.0]), "must be finite"),
        (lambda: Task("bad", [[1.0, 0.0], [0.0, np.inf]], [0.0, 0.0], [0.0, 0.0]), "must be finite"),
        (lambda: Task("bad", two, [0.0, 0.0], [0.0, 0.0], weights=[1.0, np.inf]), "must be finite"),
        (lambda: Task("bad", [[1.0, 0.0]], [0.0], [0.0], weights=[0.0]), "weights must be positive"),
        (lambda: Task("bad", two, [0.0, 0.0], [0.0, 0.0], weights=[1.0, -2.0]), "weights must be positive"),
    ]:
        with pytest.raises(ValueError, match=message):
            bad()
    ok = Task("ok", two, [0.0, -np.inf], [np.inf, 1.0], weights=[1.0, 2.0])  # one finite side per row is enough
    assert ok.rows == 2 and ok.weights.tolist() == [1.0, 2.0]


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
    elimination_optimum, exact_objective, first_worse_level, level_scale, lexicographically_worse, random_case,
    reference_cascade,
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


def test_the_judge_flags_a_loss_below_an_equal_level():
    """Level 1 u1 = 1, level 2 u2 = 0: (1, 1e-3) keeps level 1 and loses 1e-3 at level 2,
    far beyond 1e-6 relative + 1e-9 of scale; (1, 1e-12) is within it."""
    levels = [[equality("a", [[1.0, 0.0]], [1.0])], [equality("b", [[0.0, 1.0]], [0.0])]]
    opt, scales = np.array([1.0, 0.0]), [1.0, 1.0]
    assert first_worse_level(levels, np.array([1.0, 1e-3]), opt, scales) == 2
    assert first_worse_level(levels, np.array([1.0, 1e-12]), opt, scales) is None
    assert first_worse_level(levels, np.array([1.0 + 1e-3, 0.0]), opt, scales) == 1


def test_the_judge_sees_a_small_row_that_a_large_residual_hides():
    """Level 1: a row 1e4 away from its target that nothing can meet (weight 1) and a row
    u2 <= 0 that u2 = 0 meets; level 2: u2 = 1. A reference at u2 = 1e-4 gives up 1e-4 on
    the small row, invisible in level 1's residual (1e4 to 17 digits), and gains at level 2:
    it is worse at level 1, so the optimum is not wrong at level 2 against it, although the
    residuals alone say so (lexicographically_worse)."""
    levels = [[equality("far", [[1.0, 0.0]], [1e4]), interval("small", [[0.0, 1.0]], [-np.inf], [0.0])],
              [equality("b", [[0.0, 1.0]], [1.0])]]
    opt, ref = np.array([0.0, 0.0]), np.array([0.0, 1e-4])
    scales = [level_scale(lv, opt) for lv in levels]
    residuals = lambda u: [float(np.sqrt(sum(t.weights @ np.square(t.A @ u - np.clip(t.A @ u, t.lower, t.upper))
                                             for t in lv))) for lv in levels]  # noqa: E731
    assert lexicographically_worse(residuals(opt), residuals(ref), scales) == 2  # blind to "small"
    assert first_worse_level(levels, opt, ref, scales) is None
    # the other way round, the issue's tolerance (1e-6 of level 1's residual 1e4) covers it ...
    assert first_worse_level(levels, ref, opt, scales) is None
    assert first_worse_level(levels, np.array([0.0, 200.0]), opt, scales) == 1  # ... not this


def test_the_judge_sees_a_reference_worse_row_by_row_where_the_difference_cannot():
    """Level 1: u1 + u2 = 1e4 (never met) and u3 <= 0; level 2: u3 = 1. The reference moves
    along the big row (0.5, -0.5), which leaves its slack as it is but its rounding at 1.4e-14
    times 2e4 in f, and leaves u3 <= 0 at 3e-6 (9e-12 of f) to gain 3e-6 at level 2: the
    difference of f cannot tell, the rows can (fuzz case 68717). Ours is then not wrong at
    level 2. A reference also nearer on the big row, by 1e-3, is not worse row by row, and ours
    is wrong at level 2 against it."""
    levels = [[equality("far", [[1.0, 1.0, 0.0]], [1e4]), interval("small", [[0.0, 0.0, 1.0]], [-np.inf], [0.0])],
              [equality("b", [[0.0, 0.0, 1.0]], [1.0])]]
    ours = np.zeros(3)
    scales = [level_scale(lv, ours) for lv in levels]
    assert first_worse_level(levels, ours, np.array([0.5, -0.5, 3e-6]), scales) is None
    assert first_worse_level(levels, ours, np.array([0.5, -0.5 + 1e-3, 3e-6]), scales) == 2


def test_the_exact_objective_settles_what_rounding_cannot():
    """Level 1: a row 1e8 from its target, weight 1, and u2 <= 0; u2 = 1e-9 adds 1e-18 to f,
    which is lost in f = 1e16 computed in floats but not in rationals."""
    from fractions import Fraction

    level = [equality("far", [[1.0, 0.0]], [1e8]), interval("small", [[0.0, 1.0]], [-np.inf], [0.0])]
    at, off = np.array([0.0, 0.0]), np.array([0.0, 1e-9])
    assert exact_objective(level, at) == Fraction(10**16)
    assert exact_objective(level, off) - exact_objective(level, at) == Fraction(1e-9) ** 2
    w = [t.A @ off - np.clip(t.A @ off, t.lower, t.upper) for t in level]
    assert sum(float(t.weights @ (x * x)) for t, x in zip(level, w)) == 1e16  # floats: no difference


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
    assert all(len(t) == 5 for t in trace)  # (P, q, G, h, solved)
    for P, q, G, h, _ in trace[:2]:
        assert P.shape == (3, 3) and q.shape == (3,) and G.shape == (h.size, 3)  # u and the row's slack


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


# -- known answers for the cascade's paths and the result's fields ----------------------------

import re  # noqa: E402

import quadprog  # noqa: E402
from qpsolvers.warnings import SparseConversionWarning  # noqa: E402

BOX = (-np.ones(2), np.ones(2))


def test_a_single_tracking_level_is_solved_in_closed_form():
    """Per-component tracking in the box: its clipped target, with no solver call; a component
    no row touches takes 0 (the least command), and a target outside the box is clipped."""
    r = solve_hqp([[equality("t", [[1.0, 0.0], [0.0, 2.0]], [0.25, -0.5])]], *BOX)
    assert r.ok and r.solved_by == ("shortcut",) and r.fallbacks == () and r.truncated_at is None
    np.testing.assert_array_equal(r.u, [0.25, -0.25])
    assert r.levels[0].names == ("t",) and r.levels[0].residual == 0.0
    np.testing.assert_array_equal(r.levels[0].slack, [0.0, 0.0])
    far = solve_hqp([[track("user", [3.0, -0.5])]], *BOX)
    assert far.ok and far.solved_by == ("shortcut",)
    np.testing.assert_array_equal(far.u, [1.0, -0.5])
    assert far.levels[0].residual == pytest.approx(2.0)
    np.testing.assert_allclose(far.levels[0].slack, [-2.0, 0.0])
    for target in (0.4, -0.7, 0.1, 0.9):  # (each time: the untouched component is exactly 0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # and no warning
            one = solve_hqp([[equality("one", [[1.0, 0.0]], [target])]], *BOX)
        assert one.solved_by == ("shortcut",)
        np.testing.assert_array_equal(one.u, [target, 0.0])


def test_levels_the_tracked_command_meets_are_held_and_the_last_is_the_closed_form():
    """Two levels of interval rows the tracked command meets: held, then the closed form."""
    levels = [[interval("a", [[1.0, 1.0]], -1.0, 1.0)], [interval("b", [[1.0, -1.0]], -1.0, 1.0)],
              [track("user", [0.3, 0.2])]]
    r = solve_hqp(levels, *BOX)
    assert r.ok and r.solved_by == ("held", "held", "shortcut")
    np.testing.assert_array_equal(r.u, [0.3, 0.2])
    assert [lv.names for lv in r.levels] == [("a",), ("b",), ("user",)]


def test_rows_that_are_not_per_component_tracking_go_to_the_solver():
    """A row on two components, an interval row on one component, and a tracking level one of
    whose rows is below ZERO_ROW (a zero row: it holds nothing, so its component takes 0)."""
    r = solve_hqp([[equality("sum", [[1.0, 1.0]], [1.0])]], *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog",)
    # (the least command along the direction the row leaves free is the regularisation's, whose
    # curvature is 1e-11 of the row's: accurate to the solver's 1e-16 / 1e-11)
    assert r.u.sum() == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(r.u, [0.5, 0.5], atol=1e-4)
    # the least command in [-0.6, -0.2] is its top (its bottom would be the target of a track)
    r = solve_hqp([[interval("iv", [[1.0, 0.0]], [-0.6], [-0.2])]], *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog",)
    np.testing.assert_allclose(r.u, [-0.2, 0.0], atol=1e-9)
    r = solve_hqp([[equality("t", [[1.0, 0.0], [0.0, 1e-13]], [0.5, 0.7e-13])]], *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog",)
    np.testing.assert_allclose(r.u, [0.5, 0.0], atol=1e-9)


def test_a_last_level_the_command_already_meets_is_still_solved():
    """Only a level above the last is held as met without a solve: the last one is solved
    (its optimum is then the least command that meets it)."""
    r = solve_hqp([[interval("wide", [[1.0, 0.0]], -0.5, 0.5)]], *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog",)
    np.testing.assert_allclose(r.u, [0.0, 0.0], atol=1e-12)
    assert [w.size for w in r.warm] == [3]  # u and the row's slack


def test_an_equality_with_a_free_direction_takes_the_least_command():
    """u2 >= 0.5 is met at (0, 0.5) and held as an inequality; u1 + u2 = 2 then leaves the
    direction (1, -1) free, along which the least command of the line above u2 = 0.5 is (1, 1)."""
    levels = [[interval("up", [[0.0, 1.0]], 0.5, np.inf)], [equality("sum", [[1.0, 1.0]], [2.0])]]
    r = solve_hqp(levels, -2 * np.ones(2), 2 * np.ones(2), fallback=())
    assert r.ok and r.solved_by == ("quadprog", "quadprog")
    # (along the free direction, the regularisation's curvature is 1e-11 of the row's: the
    # least command is accurate to the solver's 1e-16 / 1e-11)
    assert r.u.sum() == pytest.approx(2.0, abs=1e-9)
    np.testing.assert_allclose(r.u, [1.0, 1.0], atol=1e-4)


def test_a_lower_bound_binds_in_three_commands():
    """u1 + 0.1 u2 = -1.5 in [-1, 1]^3: the least value of u1 + 0.1 u2 is -1.1 at u1 = u2 = -1
    (residual 0.4), and u3, which no row touches, takes 0."""
    r = solve_hqp([[equality("low", [[1.0, 0.1, 0.0]], [-1.5])]], -np.ones(3), np.ones(3), fallback=())
    assert r.ok and r.solved_by == ("quadprog",)
    np.testing.assert_allclose(r.u, [-1.0, -1.0, 0.0], atol=1e-9)
    assert r.levels[0].residual == pytest.approx(0.4, abs=1e-9)
    np.testing.assert_allclose(r.levels[0].slack, [0.4], atol=1e-9)


def test_a_level_left_no_freedom_is_fixed():
    """Two equalities fix u = (0.3, -0.2): the levels below are "fixed", unsolved but optimal,
    with the residuals of that command."""
    levels = [[equality("pin", [[1.0, 0.0], [0.0, 1.0]], [0.3, -0.2])], [track("user", [0.5, 0.5])],
              [interval("row", [[1.0, 1.0]], 0.5, 0.6)]]
    r = solve_hqp(levels, *BOX, fallback=())
    assert r.ok and r.truncated_at is None and r.solved_by == ("quadprog", "fixed", "fixed")
    np.testing.assert_allclose(r.u, [0.3, -0.2], atol=1e-12)
    np.testing.assert_allclose([lv.residual for lv in r.levels], [0.0, np.hypot(0.2, 0.7), 0.4], atol=1e-12)


def test_a_box_that_pins_every_component_fixes_every_level():
    lo = hi = np.array([0.2, 0.3])
    levels = [[equality("sum", [[1.0, 1.0]], [1.0])], [equality("diff", [[1.0, -1.0]], [0.4])]]
    r = solve_hqp(levels, lo, hi, fallback=())
    assert r.ok and r.solved_by == ("fixed", "fixed")
    np.testing.assert_array_equal(r.u, [0.2, 0.3])
    np.testing.assert_allclose([lv.residual for lv in r.levels], [0.5, 0.5], atol=1e-12)


def test_a_held_interval_row_leaves_the_levels_below_its_whole_interval():
    """u1 <= 0.5 (or u1 >= -0.5) held: the user pressing on it gets to the bound itself."""
    cap = solve_hqp([[interval("cap", [[1.0, 0.0]], -np.inf, 0.5)], [track("user", [1.0, 0.2])]], *BOX)
    assert cap.ok and 0.5 <= cap.u[0] <= 0.5 + 1e-9 and cap.u[1] == pytest.approx(0.2, abs=1e-12)
    floor = solve_hqp([[interval("floor", [[1.0, 0.0]], -0.5, np.inf)], [track("user", [-1.0, 0.2])]], *BOX)
    assert floor.ok and -0.5 - 1e-9 <= floor.u[0] <= -0.5 and floor.u[1] == pytest.approx(0.2, abs=1e-12)


def test_rows_almost_parallel_to_a_held_equality_hold_nothing_more():
    """u1 = 0.5 and (u1 + 1e-10 u2) = 0.5: the second row has 1e-10 of itself left in the
    direction the first leaves free (below RANK_TOL): it holds nothing, and the user's u2 = 0.8
    is the level below's (it moves the second row by 8e-11, within the guarantee)."""
    levels = [[equality("pin", [[1.0, 0.0], [1.0, 1e-10]], [0.5, 0.5])], [track("user", [0.0, 0.8])]]
    r = solve_hqp(levels, *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog", "quadprog")
    np.testing.assert_allclose(r.u, [0.5, 0.8], atol=1e-9)


def test_a_zero_row_holds_nothing():
    """0 u = 0.5 cannot be met (residual 0.5 whatever u) and constrains nothing below it."""
    levels = [[equality("zero", [[0.0, 0.0]], [0.5])], [track("user", [0.4, 0.4])]]
    r = solve_hqp(levels, *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog", "quadprog")
    np.testing.assert_allclose(r.u, [0.4, 0.4], atol=1e-9)
    np.testing.assert_allclose([lv.residual for lv in r.levels], [0.5, 0.0], atol=1e-9)


def test_the_warm_start_of_a_level_is_its_command_and_its_slacks():
    """Rows of unit norm (and a zero row): the slack of each interval row in the level's primal
    solution is the one reported, violations above the interval positive, below negative."""
    rows = [interval("zero", [[0.0, 0.0]], [1.0], [2.0]), interval("floor", [[1.0, 0.0]], [2.0], [np.inf]),
            interval("cap", [[0.0, 1.0]], [-np.inf], [-3.0])]
    r = solve_hqp([rows], *BOX, fallback=())
    assert r.ok and r.solved_by == ("quadprog",)
    np.testing.assert_allclose(r.u, [1.0, -1.0], atol=1e-9)
    np.testing.assert_allclose(r.levels[0].slack, [-1.0, -1.0, 2.0], atol=1e-9)
    assert len(r.warm) == 1
    np.testing.assert_allclose(r.warm[0], np.concatenate([r.u, r.levels[0].slack]), atol=1e-9)


def test_a_held_level_has_no_primal_and_the_result_warm_starts_the_next_tick():
    levels = [[interval("met", [[1.0, 0.0]], [-1.0], [1.0])], [interval("row", [[1.0, 1.0]], 0.5, 0.6)],
              [equality("user", [[1.0, 2.0]], [0.3])]]
    lo, hi = BOX
    for solver in ("quadprog", "osqp"):
        cold = solve_hqp(levels, lo, hi, solver, fallback=())
        assert cold.solved_by == ("held", solver, solver)
        assert [w.size for w in cold.warm] == [0, 3, 2]
        warm = solve_hqp(levels, lo, hi, solver, warm=cold.warm, fallback=())
        assert warm.ok and warm.solved_by == cold.solved_by
        np.testing.assert_allclose(warm.u, cold.u, atol=1e-7)


def test_a_warm_start_reaches_the_solvers_that_take_one_in_the_levels_coordinates(monkeypatch):
    """Solved again with its own result as warm start, each level hands the solver its previous
    solution in (z, w) (below an equality level, z is in the directions it leaves free); a
    solver that takes no warm start (daqp) is given none, nor is any solver on a cold start."""
    levels = [[equality("sum", [[1.0, 1.0, 1.0]], [1.0])], [interval("row", [[1.0, -1.0, 0.0]], 0.5, 0.6)],
              [track("user", [0.9, 0.1, 0.3])]]
    lo, hi = -np.ones(3), np.ones(3)
    real = qpsolvers.solve_problem
    calls = []

    def spy(problem, solver, **kwargs):
        sol = real(problem, solver=solver, **kwargs)
        calls.append((solver, kwargs.get("initvals"), None if sol.x is None else np.array(sol.x)))
        return sol

    monkeypatch.setattr(qpsolvers, "solve_problem", spy)
    for solver in ("osqp", "proxqp"):
        calls.clear()
        cold = solve_hqp(levels, lo, hi, solver, fallback=())
        assert cold.ok and cold.solved_by == (solver,) * 3 and cold.fallbacks == ()
        assert len(calls) == 3 and all(c[1] is None for c in calls)
        first = [c[2] for c in calls]
        calls.clear()
        warm = solve_hqp(levels, lo, hi, solver, warm=cold.warm, fallback=())
        assert warm.ok and warm.fallbacks == () and len(calls) == 3
        for (_, initvals, _), x in zip(calls, first):
            assert initvals is not None and initvals.shape == x.shape
            np.testing.assert_allclose(initvals, x, atol=1e-9)
        np.testing.assert_allclose(warm.u, cold.u, atol=1e-7)
    calls.clear()
    cold = solve_hqp(levels, lo, hi, "daqp", fallback=())
    warm = solve_hqp(levels, lo, hi, "daqp", warm=cold.warm, fallback=())
    assert warm.ok and len(calls) == 6 and all(c[1] is None for c in calls)
    # a warm start of another size (last tick's hierarchy was another one) is not used
    calls.clear()
    other = solve_hqp(levels, lo, hi, "osqp", warm=(np.zeros(7), np.zeros(1)), fallback=())
    assert other.ok and all(c[1] is None for c in calls)


class _Clock:
    """A clock that advances only inside the solvers: one second per call."""

    def __init__(self, monkeypatch):
        self.now, self.calls = 0.0, 0
        monkeypatch.setattr(hqp_module, "time", self)
        real_qp, real_problem = quadprog.solve_qp, qpsolvers.solve_problem

        def qp(*args, **kwargs):
            self.now += 1.0
            self.calls += 1
            return real_qp(*args, **kwargs)

        def problem(*args, **kwargs):
            self.now += 1.0
            self.calls += 1
            return real_problem(*args, **kwargs)

        monkeypatch.setattr(quadprog, "solve_qp", qp)
        monkeypatch.setattr(qpsolvers, "solve_problem", problem)

    def perf_counter(self):
        return self.now


def test_the_solve_time_is_the_time_inside_the_solvers(monkeypatch):
    clock = _Clock(monkeypatch)
    lo, hi = BOX
    # the closed form and levels held as met: no solver time at all
    assert solve_hqp([[track("user", [0.3, 0.2])]], lo, hi).solve_time == 0.0
    assert solve_hqp([], lo, hi).solve_time == 0.0
    assert clock.calls == 0
    # a command on a coupled row's boundary meets it: no search for a point of level 0
    r = solve_hqp([[track("user", [0.5, 0.2])]], lo, hi, coupled=([[1.0, 0.0]], [0.5]))
    assert r.ok and r.solved_by == ("shortcut",) and r.solve_time == 0.0
    np.testing.assert_array_equal(r.u, [0.5, 0.2])
    r = solve_hqp([], lo, hi, coupled=([[1.0, 0.0]], [0.0]))
    assert r.ok and r.solve_time == 0.0 and clock.calls == 0
    # every solver call counts, and only those: the levels' and level 0's
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [equality("user", [[1.0, 2.0]], [0.3])]]
    for coupled in (None, ([[-1.0, 0.0]], [-0.25])):
        before = clock.calls
        r = solve_hqp(levels, lo, hi, coupled=coupled, fallback=())
        assert r.ok and clock.calls - before >= 2 + (coupled is not None)
        assert r.solve_time == clock.calls - before
    before = clock.calls
    r = solve_hqp([], lo, hi, coupled=([[-1.0, 0.0]], [-0.25]))
    assert r.ok and r.solve_time == clock.calls - before == 1.0
    np.testing.assert_allclose(r.u, [0.25, 0.0], atol=1e-12)
    # and so do those that fail: level 0 empty, every solver tried
    before = clock.calls
    r = solve_hqp([[track("user", [0.0, 0.0])]], lo, hi, coupled=([[1.0, 0.0]], [-5.0]))
    assert not r.ok and clock.calls - before == 3 and r.solve_time == 3.0


def test_a_level_refused_by_every_solver_times_its_tries(monkeypatch):
    clock = _Clock(monkeypatch)
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [equality("mid", [[1.0, -1.0]], [0.2])],
              [equality("user", [[1.0, 2.0]], [0.3])]]
    real = hqp_module._solve

    def second_level_fails(P, q, G, h, solver, initvals):
        if clock.calls >= 1:
            clock.now += 1.0
            clock.calls += 1
            raise hqp_module.SolverError(f"{solver} refused on purpose")
        return real(P, q, G, h, solver, initvals)

    monkeypatch.setattr(hqp_module, "_solve", second_level_fails)
    r = solve_hqp(levels, *BOX, fallback=("daqp",))
    assert r.status == ("truncated: level 2: quadprog: quadprog refused on purpose; daqp: daqp refused on purpose")
    assert r.truncated_at == 2 and r.solved_by == ("quadprog", "", "") and r.fallbacks == ()
    assert r.solve_time == 3.0 == clock.calls
    assert [lv.names for lv in r.levels] == [("row",), ("mid",), ("user",)]


def test_a_level_0_nearer_than_the_box_point_is_searched():
    """u1 >= 0.5 (a coupled row) leaves (0, 0) out: the command starts from the point of level 0
    nearest 0, also with no level at all; rows of any norm are the same rows."""
    lo, hi = BOX
    for scale in (1.0, 0.01, 40.0):
        r = solve_hqp([], lo, hi, coupled=(scale * np.array([[-1.0, 0.0]]), [-0.5 * scale]), fallback=())
        assert r.ok and r.levels == () and r.solved_by == ()
        np.testing.assert_allclose(r.u, [0.5, 0.0], atol=1e-12)
    r = solve_hqp([[interval("row", [[0.0, 1.0]], 0.2, 0.3)]], lo, hi, coupled=([[-1.0, -1.0]], [-1.2]), fallback=())
    assert r.ok and np.all(r.u >= lo) and np.all(r.u <= hi) and r.u.sum() >= 1.2 - 1e-9
    np.testing.assert_allclose(r.u, [0.9, 0.3], atol=1e-8)
    r = solve_hqp([], lo, np.full(2, 0.6), coupled=([[-1.0, -1.0]], [-1.2]), fallback=())
    np.testing.assert_allclose(r.u, [0.6, 0.6], atol=1e-12)
    assert np.all(r.u <= 0.6)


def test_an_empty_set_of_coupled_rows_is_no_coupled_rows():
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [equality("user", [[1.0, 2.0]], [0.3])]]
    none = solve_hqp(levels, *BOX, fallback=())
    for coupled in ((np.zeros((0, 2)), np.zeros(0)), ([], [])):
        r = solve_hqp(levels, *BOX, coupled=coupled, fallback=())
        assert r.ok and r.solved_by == none.solved_by
        np.testing.assert_array_equal(r.u, none.u)


def test_coupled_rows_in_one_command():
    """2 u <= 1 is u <= 0.5; a zero row with h >= 0 holds nothing."""
    r = solve_hqp([[equality("e", [[1.0]], [0.8])], [track("user", [0.0])]], [-1.0], [1.0],
                  coupled=([[2.0], [0.0]], [1.0, 0.0]), fallback=())
    assert r.ok
    np.testing.assert_allclose(r.u, [0.5], atol=1e-9)
    r = solve_hqp([[equality("e", [[1.0]], [0.8])], [track("user", [0.0])]], [-1.0], [1.0],
                  coupled=([[0.0]], [0.5]), fallback=())
    np.testing.assert_allclose(r.u, [0.8], atol=1e-9)


def test_bad_coupled_rows_are_refused_with_what_is_wrong():
    shape = "coupled rows of level 0: need a finite G of shape (k, 2) and h of shape (k,)"
    empty = "coupled rows of level 0: a zero row with h < 0 makes level 0 empty"
    levels = [[track("user", [0.1, 0.2])]]
    for G, h, message in [([[1.0, 0.0, 0.0]], [1.0], shape), ([[1.0, 0.0]], [1.0, 2.0], shape),
                          ([[np.nan, 0.0]], [1.0], shape), ([[1.0, 0.0]], [np.inf], shape),
                          ([[0.0, 0.0], [1.0, 0.0]], [-1.0, 1.0], empty)]:
        with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
            solve_hqp(levels, *BOX, coupled=(G, h))
    for h0 in (0.0, 0.5):  # a zero row that 0 <= h0 holds: it holds nothing
        r = solve_hqp(levels, *BOX, coupled=([[0.0, 0.0]], [h0]))
        assert r.ok and r.solved_by == ("shortcut",)
        np.testing.assert_array_equal(r.u, [0.1, 0.2])


def test_bad_arguments_are_refused_with_what_is_allowed(monkeypatch):
    names = "quadprog, daqp, osqp, proxqp, clarabel"
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [track("user", [0.1, 0.2])]]
    with pytest.raises(ValueError, match=f"^{re.escape(f'solver {chr(39)}nope{chr(39)} is not one of {names}')}$"):
        solve_hqp(levels, *BOX, solver="nope")
    with pytest.raises(ValueError, match=f"^{re.escape(f'fallback solvers {[chr(110) + chr(111)]} are not among {names}')}$"):
        solve_hqp(levels, *BOX, fallback=("daqp", "no"))
    monkeypatch.setitem(hqp_module.SOLVER_SPECS, "osqp", hqp_module.SolverSpec(strict=False))
    strict = ("solver 'osqp' does not keep strict priorities exact (bench/qp_fuzz.py): "
              "use one of quadprog, daqp, proxqp, clarabel")
    with pytest.raises(ValueError, match=f"^{re.escape(strict)}$"):
        solve_hqp(levels, *BOX, solver="osqp")


def test_each_solver_says_when_level_0_is_empty():
    G, h = [[1.0, 0.0]], [-5.0]  # u1 <= -5 with u1 in [-1, 1]
    levels = [[track("user", [0.0, 0.0])]]
    for solver in SOLVERS:
        r = solve_hqp(levels, *BOX, solver=solver, coupled=(G, h), fallback=())
        why = "quadprog found no solution: constraints are inconsistent, no solution" if solver == "quadprog" else \
            f"{solver} found no solution"
        assert r.status == f"failed: level 0: {solver}: {why}"
        assert r.levels == () and r.truncated_at is None
        np.testing.assert_array_equal(r.u, [0.0, 0.0])  # the box point nearest 0
    r = solve_hqp(levels, *BOX, coupled=(G, h))
    assert r.status == ("failed: level 0: quadprog: quadprog found no solution: constraints are inconsistent, "
                        "no solution; daqp: daqp found no solution; clarabel: clarabel found no solution")


def test_a_solution_that_is_not_finite_is_a_refusal(monkeypatch):
    monkeypatch.setattr(quadprog, "solve_qp", lambda P, q, G, h: (np.full(q.size, np.nan),))
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [track("user", [0.1, 0.2])]]
    alone = solve_hqp(levels, *BOX, fallback=())
    assert alone.status == "failed: level 1: quadprog: quadprog found no solution"
    assert isinstance(alone.solve_time, float) and alone.solve_time >= 0.0
    assert alone.levels == () and alone.solved_by == ("", "") and alone.truncated_at is None
    np.testing.assert_array_equal(alone.u, [0.0, 0.0])
    r = solve_hqp(levels, *BOX)
    assert r.ok and r.solved_by == ("daqp", "daqp")
    assert r.fallbacks == ("level 1: quadprog: quadprog found no solution", "level 2: quadprog: quadprog found no solution")


def test_osqp_prints_nothing_wherever_stdout_goes(capfd):
    """OSQP's polishing note ("Polishing not needed ...") goes through Python's sys.stdout, which
    here (as in a notebook) is not fd 1: it was printed until sys.stdout was hidden too."""
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)], [equality("user", [[1.0, 2.0]], [0.3])]]
    capfd.readouterr()
    r = solve_hqp(levels, *BOX, solver="osqp", fallback=())
    print("after")  # and what the caller prints afterwards is not hidden
    out, _ = capfd.readouterr()
    assert r.ok and r.solved_by == ("osqp", "osqp") and out == "after\n"


@pytest.mark.parametrize("solver", ["osqp", "clarabel"])
def test_only_the_solvers_notes_are_silenced(monkeypatch, solver):
    """qpsolvers' sparse-conversion notes and clarabel's UserWarnings are hidden; any other
    warning from inside a solve (here an overflow) reaches the caller."""
    real = qpsolvers.solve_problem

    def noisy(problem, solver, **kwargs):
        warnings.warn("dense matrix converted", SparseConversionWarning)
        warnings.warn("AlmostSolved", UserWarning)
        warnings.warn("overflow in the solver", RuntimeWarning)
        return real(problem, solver=solver, **kwargs)

    monkeypatch.setattr(qpsolvers, "solve_problem", noisy)
    levels = [[interval("row", [[1.0, 1.0]], 0.5, 0.6)]]
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        r = solve_hqp(levels, *BOX, solver=solver, fallback=())
    assert r.ok
    assert [(w.category, str(w.message)) for w in seen if w.category is not PendingDeprecationWarning] == [
        (RuntimeWarning, "overflow in the solver")]


HI1 = 100.0 - 5e-4
WEAK_LEVEL = [interval("strong", [[0.0, 1.0]], -np.inf, 0.0, 1.0), interval("weak", [[1.0, 0.0]], 100.0, np.inf, 1e-6)]


@pytest.mark.parametrize("cap", ["box", "level above"])
def test_a_weak_interval_row_is_not_traded_for_a_smaller_command(cap):
    """A row of weight 1e-6 beside one of weight 1 wants u1 >= 100, and the box (or a level
    above, met and held) stops u1 at 100 - 5e-4: the optimum is u1 there. The regularisation
    alone (eps ||u||^2 against 1e-6 w^2) would stop at u1 = 100 (1 - 1e-5), 5e-4 short of it:
    the proximal iterations move u1 onto the bound."""
    if cap == "box":
        r = solve_hqp([WEAK_LEVEL], -np.ones(2), np.array([HI1, 1.0]), fallback=())
        assert r.ok and r.solved_by == ("quadprog",) and r.fallbacks == ()
    else:
        above = [interval("cap", [[1.0, 0.0]], -np.inf, HI1)]
        r = solve_hqp([above, WEAK_LEVEL], -np.ones(2), np.array([200.0, 1.0]), fallback=())
        assert r.ok and r.solved_by == ("held", "quadprog") and r.fallbacks == ()
    np.testing.assert_allclose(r.u, [HI1, 0.0], atol=1e-9)
    assert r.levels[-1].residual == pytest.approx(1e-3 * 5e-4, rel=1e-6)


def test_a_proximal_step_the_solver_refuses_keeps_the_point_it_has(monkeypatch):
    """As above, with every solve after the level's first refused: the level keeps the point
    it has, and is solved. That point is the polish of the regularised optimum u1 = 100 rho /
    (rho + eps) (rho = 1e-6, eps = 1e-11) on its active set, which goes on to the box where
    the unregularised minimiser lies beyond it: the exact optimum u1 = HI1."""
    real, calls = hqp_module._solve, []

    def only_the_first(P, q, G, h, solver, initvals):
        calls.append(solver)
        if len(calls) > 1:
            raise hqp_module.SolverError(f"{solver} refused on purpose")
        return real(P, q, G, h, solver, initvals)

    monkeypatch.setattr(hqp_module, "_solve", only_the_first)
    r = solve_hqp([WEAK_LEVEL], -np.ones(2), np.array([HI1, 1.0]), fallback=())
    assert len(calls) == 2  # the level, then the first proximal step
    assert r.ok and r.solved_by == ("quadprog",) and r.fallbacks == ()
    np.testing.assert_allclose(r.u, [HI1, 0.0], atol=1e-9)


@pytest.mark.parametrize("n", [2, 3])
def test_a_weak_tracking_row_reaches_its_target(n):
    """The last level tracks u1 = 5 (weight 1), which the held u1 <= 0.8 stops, and u2 = 0.1
    with weight 1e-11 (and, for n = 3, leaves u3 to 0): the regularisation alone would give
    u2 = 0.05; the polish on the rows active at that point gives the target."""
    e = np.eye(n)
    levels = [[interval("cap", e[:1], -np.inf, 0.8)],
              [equality("strong", e[:1], [5.0], [1.0]), equality("weak", e[1:2], [0.1], [1e-11])]]
    r = solve_hqp(levels, -np.ones(n), np.ones(n), fallback=())
    assert r.ok and r.solved_by == ("held", "quadprog") and r.fallbacks == ()
    np.testing.assert_allclose(r.u, [0.8, 0.1, 0.0][:n], atol=1e-9)


def test_a_box_row_almost_orthogonal_to_the_free_directions_is_no_obstacle():
    """u1 + 1e-9 u2 = 1 with u1 at its bound: the free direction is (-1e-9, 1), along which the
    box row u1 <= 1 has norm 1e-9 (at unit norm, the solvers see it). The user's u2 = -0.9 would
    push u1 past 1: u2 stays within HOLD_TOL / 1e-9 = 0.01 of 0, and quadprog solves it all."""
    levels = [[equality("e", [[1.0, 1e-9]], [1.0])], [track("user", [0.3, -0.9])]]
    r = solve_hqp(levels, *BOX)
    assert r.ok and r.solved_by == ("quadprog", "quadprog") and r.fallbacks == ()
    assert r.u[0] == pytest.approx(1.0, abs=1e-11) and -0.01 - 1e-9 <= r.u[1] <= 0.0
    assert r.levels[0].residual <= 1e-9 + 1e-12  # within the guarantee


@pytest.mark.parametrize("c, rho, M, reach", [
    (1.0, 1.0, 1.0, True),  # a level met exactly (r = 0): PRIORITY_ABS s + ZERO_ROW
    (10.0, 1.0, 1.0, True),  # s is the rows' size,
    (1e-3, 100.0, 1.0, True),  # the zero-row part grows as sqrt(weights)
    (1e-3, 1.0, 50.0, True),  # and as the box's size
    (1.0, 1.0, 1.0, False),  # a level left with r = 1: PRIORITY_REL r on top
])
@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_a_lower_level_may_raise_a_higher_one_by_the_guarantee_and_no_more(monkeypatch, c, rho, M, reach, factor):
    """Level 1 is met as it is, level 2 (c u1 >= c M, or c (M + 1) out of the box [-M, M]^2)
    ends at u1 = M with residual r, and level 3's solver is made to move u1 down: by 0.9 of
    the guarantee PRIORITY_ABS s + PRIORITY_REL r + ZERO_ROW sqrt(sum rho) max(1, |bounds|)
    (s = sqrt(sum rho |a|^2)) its command is kept, by 1.1 refused (u stays level 2's)."""
    best = 0.0 if reach else np.sqrt(rho) * c
    bound = (hqp_module.PRIORITY_ABS * np.sqrt(rho) * c + hqp_module.PRIORITY_REL * best
             + hqp_module.ZERO_ROW * np.sqrt(rho) * max(1.0, M))
    d = factor * bound / (np.sqrt(rho) * c)  # the move of u1 that raises level 2 by factor * bound
    levels = [[interval("side", [[0.0, 1.0]], -0.5, 0.5)],
              [interval("far", [[c, 0.0]], c * (M if reach else M + 1.0), np.inf, rho)],
              [track("user", [0.0, 0.2])]]
    real, calls = hqp_module._solve, []

    def third_level_moved(P, q, G, h, solver, initvals):
        x = real(P, q, G, h, solver, initvals)
        calls.append(solver)
        if len(calls) == 2:  # level 1 is held without a solve: this is level 3's
            x = x.copy()
            x[0] -= d
        return x

    monkeypatch.setattr(hqp_module, "_solve", third_level_moved)
    if not reach:
        # level 2's row, left outside its interval, is held as an equality, so no level below
        # can move u1 at all; the guarantee is the net for rounding: held as an inequality here
        monkeypatch.setattr(hqp_module, "OUTSIDE_SLACK", np.inf)
    r = solve_hqp(levels, -M * np.ones(2), M * np.ones(2), fallback=())
    if factor < 1:
        assert r.ok and r.truncated_at is None and r.solved_by == ("held", "quadprog", "quadprog")
        np.testing.assert_allclose(r.u, [M - d, 0.2], atol=1e-9)
    else:
        assert r.status == "truncated: level 3: quadprog's solution raises level 2's residual beyond the guarantee"
        assert r.truncated_at == 3 and r.solved_by == ("held", "quadprog", "")
        np.testing.assert_allclose(r.u, [M, 0.0], atol=1e-9)
        assert r.levels[1].residual == pytest.approx(best, abs=1e-9)


def test_a_zero_row_changes_no_problem_below_it():
    """A zero row added to a level (met as it is, so held without a solve) holds nothing: the
    problem of the level below is the very same."""
    row, zero = interval("row", [[1.0, 1.0]], -0.5, 0.5), interval("zero", [[0.0, 0.0]], -1.0, 1.0)
    below = [equality("user", [[1.0, 2.0]], [0.3])]
    traces = []
    for level in ([row], [row, zero]):
        trace = []
        r = solve_hqp([level, below], *BOX, trace=trace, fallback=())
        assert r.ok and r.solved_by == ("held", "quadprog") and [t[-1] for t in trace] == [False, True]
        traces.append(trace[1])
    for a, b in zip(*traces):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("weight", [1e-11, 1e-13])
@pytest.mark.parametrize("rotated", [False, True])
@pytest.mark.parametrize("solver", SOLVERS)
def test_a_weight_far_below_the_levels_largest_is_still_a_weight(solver, rotated, weight):
    """u3 >= 0.5 held, then u1 = 0.5 (weight 1) and u2 = 0.1 (weight 1e-11 or 1e-13, a
    curvature the solvers take for free): the exact optimum is u1 = 0.5, u2 = 0.1, whatever
    the weight; the regularisation gave u2 = 0.05 (1e-11) and 0.001 (1e-13). The rows per
    component (the separable path) and rotated by 45 degrees (the general path)."""
    A = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    if rotated:
        A = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0]]) / np.sqrt(2.0)
    levels = [[interval("u3", [[0.0, 0.0, 1.0]], [0.5], [np.inf])],
              [equality("e", A, A @ np.array([0.5, 0.1, 0.0]), [1.0, weight])]]
    r = solve_hqp(levels, -np.ones(3), np.ones(3), solver, fallback=())
    assert r.ok, r.status
    np.testing.assert_allclose(r.u[:2], [0.5, 0.1], atol=1e-7)


def test_a_row_held_outside_its_interval_leaves_no_sliver():
    """Level 1: two nearly parallel rows that the box [-0.387, -0.377] x [-1, 0.154] keeps
    outside their intervals (u1 at its upper bound), and a third row of norm 1e-9; level 2
    two equalities. Held as the inequalities a u <= y, the two rows and the box left a sliver
    that quadprog and daqp called inconsistent (truncated at level 2, a random case found);
    held as equalities they leave u2 free: every active-set solver solves both levels."""
    lo, hi = np.array([-0.38727943, -1.0]), np.array([-0.37727943, 0.15436362])
    level1 = [interval("near_parallel", [[-2.629847180581433, 9.313225746154785e-10],
                                         [-2.9717122682953154, 3.637978807091713e-12],
                                         [9.313225746154785e-10, 0.0]],
                       [0.37669240890004796, -0.5389686006475826, -0.30331862162227585],
                       [0.623307591099952, 0.5389686006475826, 0.30331862162227585],
                       [3.89485236145581, 3.894629047069927, 9.362527059337653])]
    level2 = [equality("two", [[0.5, -1.0], [-1.0, -0.912541613852162]],
                       [-0.3626166517123819, -0.007164048820779811], [0.6721168907059982, 3.48809250269351])]
    for solver in ("quadprog", "daqp"):
        r = solve_hqp([level1, level2], lo, hi, solver, fallback=())
        assert r.ok, (solver, r.status)
        assert r.u[0] == pytest.approx(hi[0], abs=1e-9)  # both rows want u1 as high as it goes


def test_a_point_outside_the_held_rows_is_refused_for_a_better_one():
    """Level 2 ends on its interval's lower bound; level 3 (rows of norm 0.008 whose level
    leaves a curvature of 1e-11, cond P = 1e11) comes back from quadprog 1.5e-9 outside that
    held row, which raised level 2's residual from 0 to 1.6e-9 (a random case of
    bench/qp_fuzz.py). The point is refused for daqp's, which holds it, and the refusal is
    reported; quadprog alone keeps its own point, the least outside of those it has."""
    A1 = [[15.364398661928929, -41.116157701809705], [-14.288365906268332, 28.84360962041298],
          [-27.246744718658743, 61.351142890983745]]
    levels = [[interval("l1", A1, [-23.493813302872425, -17.586776578291534, -3.453069115797696],
                        [21.50641354816878, np.inf, 16.29623509368809],
                        [3.7955589384718147, 3.6156759720878884, 0.5852178497708737])],
              [interval("l2", [[-0.24678941250775313, -0.5173041103088373]], [0.5841586660185407],
                        [0.9199555496568552], [3.417770894162745])],
              [interval("l3", [[-0.00770456127714333, -0.0009477825910798], [0.00275117057764042, 0.00033843738595656]],
                        [-1.20352662463487, 0.23148094539405203], [-1.1968572996874542, 0.23148094539405203],
                        [9.432950547067273, 1.0773176127500081])]]
    box = -1000.0 * np.ones(2), 1000.0 * np.ones(2)
    r = solve_hqp(levels, *box)
    assert r.ok and r.solved_by == ("held", "quadprog", "daqp")
    assert len(r.fallbacks) == 1 and r.fallbacks[0].startswith("level 3: quadprog: its solution lies")
    assert r.levels[1].residual < 1e-10
    alone = solve_hqp(levels, *box, fallback=())
    assert alone.ok and alone.solved_by == ("held", "quadprog", "quadprog") and not alone.fallbacks


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("solver", ["quadprog", "daqp", "clarabel", "proxqp"])
def test_a_weak_row_the_box_stops_reaches_the_box(n, solver):
    """u2 <= 0 (weight 1) and u1 >= 100 with weight 1e-11, the box stopping u1 at 75: the
    optimum is u1 = 75, residual sqrt(1e-11) 25. The regularisation (eps ||u||^2, eps = 1e-11)
    stops u1 at 50; the polish on the active set there heads for u1 = 100, past the box, and
    proximal steps of weight 1e-7 move u1 by 1e-4 of the way each: the polish has to go as far
    as the box lets and stop there."""
    e = np.eye(n)
    level = [interval("strong", e[1:2], -np.inf, 0.0, 1.0), interval("weak", e[:1], 100.0, np.inf, 1e-11)]
    hi = np.ones(n)
    hi[0] = 75.0
    r = solve_hqp([level], -np.ones(n), hi, solver, fallback=())
    assert r.ok, r.status
    assert r.u[0] == pytest.approx(75.0, abs=1e-9) and r.u[1] <= 1e-11
    assert r.levels[0].residual == pytest.approx(np.sqrt(1e-11) * 25.0, rel=1e-9)


@pytest.mark.parametrize("solver", ["quadprog", "daqp", "clarabel", "proxqp"])
def test_an_equality_held_above_stays_exact_where_the_box_stops_a_level_below(solver):
    """100 (u1 + u2 + u3) = 100 held exactly, then u1 = u2 = 5 wanted in the box u <= 0.8:
    the optimum is (0.8, 0.8, -0.6). The level's solution lies HOLD_TOL outside the box (its
    rows' room); clipped back, u1 and u2 crossed the held row, which lost 2e-9. Brought back
    along the free directions, the held row stays at its value."""
    levels = [[equality("sum", [[100.0, 100.0, 100.0]], [100.0])], [track("user", [5.0, 5.0, 0.0])]]
    r = solve_hqp(levels, -np.ones(3), 0.8 * np.ones(3), solver, fallback=())
    assert r.ok, r.status
    np.testing.assert_allclose(r.u, [0.8, 0.8, -0.6], atol=1e-12)
    assert r.levels[0].residual <= 1e-12
    assert r.levels[1].residual == pytest.approx(np.sqrt(2 * 4.2**2 + 0.6**2), rel=1e-12)


@pytest.mark.parametrize("solver", ["quadprog", "daqp"])
def test_a_level_above_the_last_keeps_no_slack_the_regularisation_bought(solver):
    """u1 >= 2, then u = 0 wanted: the first level is met exactly (u1 = 2), and the second may
    move its row by the hold's room HOLD_TOL only. The regularisation (eps ||u||^2, eps = 1e-11)
    left the first level a slack eps u1 / rho = 2e-11, which its hold then kept, and the level
    below added HOLD_TOL to: 3e-11. Polished on its unregularised objective, a level above the
    last is met; the last level alone keeps that slack (it is judged by its own tolerance)."""
    levels = [[interval("a", [[1.0, 0.0]], [2.0], [np.inf])], [track("user", [0.0, 0.0])]]
    r = solve_hqp(levels, -10.0 * np.ones(2), 10.0 * np.ones(2), solver, fallback=())
    assert r.ok, r.status
    assert r.levels[0].residual <= hqp_module.HOLD_TOL * (1.0 + 1e-3)
    np.testing.assert_allclose(r.u, [2.0, 0.0], atol=2e-11)


# The cascade's two building blocks, on known answers: the move back into the box
# (hqp._into_box) and the primal active-set descent of the polishes (hqp._descend). Through
# solve_hqp their fallbacks only show on rare, ill-conditioned cases; here each gets one.

_SQUARE = (-np.ones(2), np.ones(2))
_DIAGONAL = np.array([[1.0, 1.0]]) / np.sqrt(2.0)


def _held_at(u, C=np.zeros((0, 2)), d=np.zeros(0), N=None):
    return _Held(np.asarray(u, float), N, np.asarray(C, float), np.asarray(d, float))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_move_into_the_box_keeps_an_active_held_row_where_the_clip_moves_it(side):
    # u leaves the box by delta on u1 (above or below), the held row (u1 + u2) / sqrt 2 <= d
    # is at its hold. min |dz|^2 + K |c dz|^2 with dz1 = -side delta has dz2 = side K delta / (2 + K)
    # in closed form: u2 takes up what u1 gives, where the clip leaves u2 and the row moves.
    delta = 1e-3
    u = np.array([side * (1.0 + delta), 0.5 * side])
    C, d = side * _DIAGONAL, side * _DIAGONAL @ u
    out = _into_box(u, _held_at(u, C, d), np.zeros((0, 2)), *_SQUARE)
    expected = [side, 0.5 * side + side * KEEP_WEIGHT * delta / (2.0 + KEEP_WEIGHT)]
    assert np.abs(out - expected).max() < 1e-12
    # the row goes in by sqrt 2 delta / (2 + K), 1.4e-9, where the clip moves it delta / sqrt 2
    assert abs((C @ out - d)[0] + np.sqrt(2.0) * delta / (2.0 + KEEP_WEIGHT)) < 1e-14


def test_the_move_into_the_box_keeps_the_levels_own_rows_and_ignores_inactive_held_ones():
    delta = 1e-3
    u = np.array([1.0 + delta, 0.5])
    far = np.array([[0.0, 1.0]])  # held, 4.5 from its hold: free to move
    out = _into_box(u, _held_at(u, far, [5.0]), _DIAGONAL, *_SQUARE)
    assert np.abs(out - [1.0, 0.5 + KEEP_WEIGHT * delta / (2.0 + KEEP_WEIGHT)]).max() < 1e-12


def test_the_move_into_the_box_stops_at_a_held_row_it_would_cross():
    # the move that keeps the diagonal row would raise u2 by about delta, past a held row that
    # has delta / 2 of room (fuzz case 27363: such a move was refused for the clip, which cost
    # the level above 8e-15): the row is a constraint of the move, which stops at it
    delta = 1e-3
    u = np.array([1.0 + delta, 0.5])
    C = np.vstack([_DIAGONAL, [[0.0, 1.0]]])
    d = np.array([(_DIAGONAL @ u)[0], 0.5 + delta / 2])
    out = _into_box(u, _held_at(u, C, d), np.zeros((0, 2)), *_SQUARE)
    assert np.abs(out - [1.0, 0.5 + delta / 2]).max() < 1e-12  # the clip: (1, 0.5)


def test_a_move_into_the_box_that_pushes_a_held_row_out_gives_the_clip():
    # u3 is held (free directions e1, e2); a held row (0, 1e-4, 1) / n is almost orthogonal to
    # them (1e-4 < BOX_REACH), so not a constraint of the move, and the move's raise of u2 by
    # about delta takes it past its room of delta 1e-4 / 2: the clip, which leaves u2, is returned
    delta = 1e-3
    u = np.array([1.0 + delta, 0.5, 0.0])
    grazing = np.array([0.0, 1e-4, 1.0]) / np.hypot(1e-4, 1.0)
    diagonal = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    C = np.vstack([diagonal, grazing])
    d = np.array([diagonal @ u, grazing @ u + 0.5e-4 * delta / np.hypot(1e-4, 1.0)])
    box = (-np.ones(3), np.ones(3))
    out = _into_box(u, _held_at(u, C, d, N=np.eye(3)[:, :2]), np.zeros((0, 3)), *box)
    assert out.tolist() == [1.0, 0.5, 0.0]


def test_a_move_into_the_box_the_free_directions_cannot_make_gives_the_clip():
    # held: u1 - u2 fixed (N along (1, 1)); u1 too high and u2 too low need opposite moves
    # along N, so the move's QP is infeasible and quadprog refuses it
    u = np.array([1.001, -1.001])
    out = _into_box(u, _held_at(u, N=_DIAGONAL.T.copy()), np.zeros((0, 2)), *_SQUARE)
    assert out.tolist() == [1.0, -1.0]


def test_a_point_in_the_box_is_not_moved():
    u = np.array([0.25, -1.0])
    out = _into_box(u, _held_at(u, _DIAGONAL, _DIAGONAL @ u), _DIAGONAL, *_SQUARE)
    assert out.tolist() == u.tolist()


def _toward(target):
    """The minimiser of |x - target|^2 / 2 on the active rows' null space Z, as a step."""
    return lambda x, Z: Z @ (Z.T @ (target - x))


_BOX_ROWS = np.vstack([np.eye(2), -np.eye(2)])


def test_the_descent_goes_along_the_box_to_the_constrained_minimiser():
    # from 0 toward (3, 0.5) in the unit box: the first step stops at u1 = 1 (t = 1/3, at
    # (1, 1/6)), the second slides along that row to (1, 0.5), the box's nearest point
    target = np.array([3.0, 0.5])
    f = lambda x: 0.5 * float((x - target) @ (x - target))  # noqa: E731
    x = _descend(np.zeros(2), _BOX_ROWS, np.ones(4), f, _toward(target))
    assert np.abs(x - [1.0, 0.5]).max() < 1e-15


def test_the_descent_keeps_no_step_that_makes_the_objective_worse():
    # a step three times too long is feasible but lands farther from the target
    target = np.array([0.2, 0.1])
    f = lambda x: 0.5 * float((x - target) @ (x - target))  # noqa: E731
    x = _descend(np.zeros(2), _BOX_ROWS, 10 * np.ones(4), f, lambda x, Z: 3.0 * (target - x))
    assert x.tolist() == [0.0, 0.0]


def test_the_descent_with_no_rows_takes_the_whole_step():
    target = np.array([-7.0, 2.0])
    f = lambda x: 0.5 * float((x - target) @ (x - target))  # noqa: E731
    x = _descend(np.zeros(2), np.zeros((0, 2)), np.zeros(0), f, _toward(target))
    assert x.tolist() == target.tolist()


def test_the_descent_ends_at_its_first_whole_step():
    # in 3-D toward (3, 0.5, 0.2): one step to the row u1 = 1, one whole step along it, done
    target = np.array([3.0, 0.5, 0.2])
    f = lambda x: 0.5 * float((x - target) @ (x - target))  # noqa: E731
    calls = []
    step = _toward(target)
    x = _descend(np.zeros(3), np.vstack([np.eye(3), -np.eye(3)]), np.ones(6), f,
                 lambda x, Z: calls.append(Z.shape[1]) or step(x, Z))
    assert np.abs(x - [1.0, 0.5, 0.2]).max() < 1e-15
    assert calls == [3, 2]



def test_a_row_the_descent_barely_approaches_neither_stops_it_nor_warns():
    # G d = 1e-309 against a gap of 1: the step to that row overflows to inf, and is not the first met
    target = np.array([0.5, 0.0])
    f = lambda x: 0.5 * float((x - target) @ (x - target))  # noqa: E731
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x = _descend(np.zeros(2), np.array([[2e-309, 0.0]]), np.ones(1), f, _toward(target))
    assert x.tolist() == target.tolist()
