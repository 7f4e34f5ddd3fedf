"""The hindsight-optimisation baseline (intent.hindsight): its predictor and policy blending."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.base import GoalPredictor
from intent.hindsight import (
    HindsightParams,
    HindsightPredictor,
    clip_distribution,
    cost_to_go,
    policy_blend,
    regret,
)
from qpctl.robots import Unicycle

P = HindsightParams()


def test_cost_to_go_closed_form():
    """Turn-then-drive time: ahead d / v_max; to the side pi/2 / omega_max + d / v_max; behind
    the quicker of turning round and reversing."""
    x = np.zeros(3)
    goals = np.array([[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    v = cost_to_go(P, x, goals)
    np.testing.assert_allclose(v[:2], [2.0 / P.v_max, np.pi / 2 / P.omega_max + 2.0 / P.v_max])
    np.testing.assert_allclose(v[2], min(np.pi / P.omega_max + 2.0 / P.v_max, 2.0 / P.v_reverse))
    np.testing.assert_allclose(v[3], 0.1 / P.v_reverse)  # near and behind: reverse
    assert cost_to_go(P, np.zeros((5, 3)), goals).shape == (5, 4)


def test_regret_is_zero_for_the_best_command_and_dt_for_standing_still():
    goal = np.array([[3.0, 0.0, 0.0]])
    assert regret(P, np.zeros(3), [P.v_max, 0.0], goal)[0] == pytest.approx(0.0, abs=1e-12)
    assert regret(P, np.zeros(3), [0.0, 0.0], goal)[0] == pytest.approx(P.dt)
    # turning on the spot toward a goal on the left makes the most of the time as well
    left = np.array([[0.0, 3.0, 0.0]])
    assert regret(P, np.zeros(3), [0.0, P.omega_max], left)[0] == pytest.approx(0.0, abs=1e-12)
    assert regret(P, np.zeros(3), [0.0, -P.omega_max], left)[0] == pytest.approx(2 * P.dt)


@settings(max_examples=40)
@given(u=st.lists(st.tuples(st.floats(-0.3, 1.0), st.floats(-1.0, 1.0)), min_size=1, max_size=200),
       k=st.integers(1, 5))
def test_distribution_sums_to_one_and_no_goal_above_cap(u, k):
    goals = np.column_stack([np.linspace(-2, 2, k), np.full(k, 2.0), np.zeros(k)])
    pred = HindsightPredictor(goals)
    x, robot = np.zeros(3), Unicycle()
    for cmd in u:
        g = pred.predict(x, np.array(cmd))
        assert np.all(np.isfinite(g.posterior)) and g.posterior.sum() == pytest.approx(1.0, abs=1e-12)
        if k > 1:
            assert g.posterior.max() <= P.max_prob + 1e-12
        x = robot.integrate(x, cmd, P.dt)


def test_driving_at_a_goal_adds_up_the_closed_form_evidence_and_reaches_the_cap():
    """Straight at goal 0 (ahead) and away from goal 2 (behind, quicker to turn round than to
    reverse to): regret dt (1 - v / v_max) against dt (1 + v / v_max) per tick, so the log-odds
    grow by 2 beta v dt / v_max per tick until the cap holds goal 0 at 0.99."""
    goals = np.array([[40.0, 0.0, 0.0], [30.0, 30.0, 0.0], [-30.0, 0.0, 0.0]])
    pred = HindsightPredictor(goals)
    assert isinstance(pred, GoalPredictor)
    x, robot, v = np.zeros(3), Unicycle(), 0.8
    p0 = []
    for n in range(1, 61):
        g = pred.predict(x, [v, 0.0])
        x = robot.integrate(x, [v, 0.0], P.dt)
        p0.append(g.posterior[0])
        assert np.log(g.posterior[0] / g.posterior[2]) == pytest.approx(n * 2 * P.beta * v * P.dt / P.v_max, rel=1e-9)
    assert g.index == 0 and np.all(np.diff(p0) > 0)
    for _ in range(600):
        g = pred.predict(x, [v, 0.0])
        x = robot.integrate(x, [v, 0.0], P.dt)
    assert g.index == 0 and g.confidence == pytest.approx(P.max_prob)


def test_turning_on_the_spot_is_evidence():
    """The heading-aware V_g: a rotation toward the left goal raises it, which a Euclidean V_g
    could not (the chair does not move)."""
    pred = HindsightPredictor(np.array([[0.0, 3.0, 0.0], [0.0, -3.0, 0.0]]))
    g = pred.predict(np.zeros(3), [0.0, 0.5])
    assert g.posterior[0] > 0.5 > g.posterior[1]


def test_zero_command_leaves_the_distribution():
    pred = HindsightPredictor(np.array([[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]))
    before = pred.predict(np.zeros(3), [0.5, 0.0]).posterior
    after = pred.predict(np.zeros(3), [0.0, 0.0]).posterior
    np.testing.assert_allclose(after, before, atol=1e-15)


def test_clip_spreads_the_excess_evenly():
    np.testing.assert_allclose(np.exp(clip_distribution(np.log([0.995, 0.004, 0.001]), 0.99)),
                               [0.99, 0.0065, 0.0035])
    np.testing.assert_allclose(np.exp(clip_distribution(np.log([0.5, 0.5]), 0.99)), [0.5, 0.5])
    np.testing.assert_allclose(np.exp(clip_distribution(np.array([0.0]), 0.99)), [1.0])


def test_policy_blending_threshold():
    v_op, v_r = np.array([0.3, 0.1]), np.array([0.5, -0.2])
    full = policy_blend([0.75, 0.2, 0.05], v_op, v_r)
    assert full.alpha == 1.0 and full.goal == 0
    np.testing.assert_array_equal(full.command, v_r)
    none = policy_blend([0.2, 0.6, 0.2], v_op, v_r)  # gap exactly 0.4: not above it
    assert none.alpha == 0.0 and none.goal == -1
    np.testing.assert_array_equal(none.command, v_op)
    assert policy_blend([1.0], v_op, v_r).alpha == 1.0  # one goal: p(top 2) = 0
    with pytest.raises(ValueError):
        policy_blend([np.nan, 0.5], v_op, v_r)
