"""The short-term goal predictor of 7.2.2 / 8.5.2 (intent.goals) and the free-space test it uses
(planners.free_space)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.base import GoalPredictor, ShortTermGoal, Surroundings
from intent.goals import (
    CostLikelihood,
    DirectionLikelihood,
    FittedDirectionLikelihood,
    GoalParams,
    ShortTermGoalPredictor,
    axes_toward,
    command_from_stick,
    direction_weights,
    direction_weights_printed,
    joystick,
    meeting_goals,
    needs_new_goal,
    predict_goal,
    prior,
    stick_from_command,
)
from intent.irl import LinearCost
from planners.base import Planner
from planners.free_space import ChairFreeSpace
from planners.riskrrt.walls import segments_cross
from planners.goto import GoToGoal
from planners.riskrrt.walls import footprint_hits
from planners.social_costs import polygon_samples, social_scene
from qpctl.fformation import fformation
from qpctl.frames import wrap_angle
from qpctl.robots import Footprint, Unicycle

P = GoalParams()
U_MIN, U_MAX = Unicycle().limits.u_min, Unicycle().limits.u_max
finite = st.floats(-5.0, 5.0, allow_nan=False)
commands = st.tuples(st.floats(float(U_MIN[0]), float(U_MAX[0])), st.floats(float(U_MIN[1]), float(U_MAX[1])))


def _state(x=0.0, y=0.0, th=0.0):
    return np.array([x, y, th])


def _check_distribution(g: ShortTermGoal) -> None:
    assert np.all(np.isfinite(g.posterior)) and np.all(g.posterior >= 0)
    assert g.posterior.sum() == pytest.approx(1.0, abs=1e-12)
    assert g.candidates.shape == (g.posterior.size, 3) and g.known.shape == g.posterior.shape
    assert np.all(np.isfinite(g.pose)) and np.isfinite(g.confidence)
    if g.index >= 0:
        assert g.confidence == pytest.approx(g.posterior[g.index])
        np.testing.assert_array_equal(g.pose, g.candidates[g.index])
    else:
        assert g.confidence == 0.0


@settings(max_examples=60)
@given(
    pose=st.tuples(finite, finite, st.floats(-np.pi, np.pi)),
    u=commands,
    goals=st.lists(st.tuples(finite, finite, st.floats(-np.pi, np.pi)), max_size=4),
    zero=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_posterior_is_a_distribution_for_any_joystick(pose, u, goals, zero, seed):
    """Any command, zero included, and any known goals: a distribution, P_g its chosen entry."""
    params = GoalParams(known_goals=np.array(goals).reshape(-1, 3), n_random=3)
    predictor = ShortTermGoalPredictor(params, np.random.default_rng(seed))
    first = predictor.predict(np.array(pose), np.array([0.4, 0.2]))
    _check_distribution(first)
    v_op = np.zeros(2) if zero else np.array(u)
    second = predictor.predict(np.array(pose) + [0.05, 0.0, 0.0], v_op)
    _check_distribution(second)
    if zero or joystick(pose, stick_from_command(v_op, U_MIN, U_MAX), params.deadband) is None:
        assert second.event == "zero_joystick"
        np.testing.assert_array_equal(second.pose, first.pose)
        np.testing.assert_array_equal(second.posterior, first.posterior)


def test_bad_input_is_refused_with_a_clear_error():
    with pytest.raises(ValueError, match="finite"):
        predict_goal(P, _state(), [np.nan, 0.0], Surroundings(), None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rows of 3"):
        GoalParams(known_goals=[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])  # (x, y) rows: no heading
    with pytest.raises(ValueError):
        GoalParams(d_min=3.0, d_max=0.5)


def test_zero_joystick_without_a_previous_goal_gives_no_confidence():
    g = predict_goal(P, _state(), np.zeros(2), Surroundings(), None, np.random.default_rng(0))
    _check_distribution(g)
    assert g.event == "zero_joystick" and g.confidence == 0.0 and g.index == -1


def test_known_goals_beyond_D_get_zero_prior():
    """(8.4): max(0, 1 - d / D), zero from d = D on; random goals delta (8.5)."""
    state = _state()
    d = np.array([0.0, 1.5, 2.999, 3.0, 3.5, 10.0])
    cands = np.column_stack([d, np.zeros_like(d), np.zeros_like(d)])
    p = prior(P, state, cands, np.ones(d.size, dtype=bool))
    np.testing.assert_allclose(p, np.maximum(0.0, 1.0 - d / 3.0))
    assert np.all(p[d >= P.D] == 0.0) and p[2] > 0
    np.testing.assert_array_equal(prior(P, state, cands, np.zeros(d.size, dtype=bool)), P.delta)
    # through the predictor, with D shorter than d_max: a known goal at 2.5 m > D has posterior 0
    params = GoalParams(D=2.0, known_goals=[[2.5, 0.0, 0.0], [1.0, 0.0, 0.0]], n_random=0)
    g = predict_goal(params, state, [0.5, 0.0], Surroundings(), None, np.random.default_rng(0))
    np.testing.assert_allclose(g.candidates[:, 0], [2.5, 1.0])
    assert g.posterior[0] == 0.0 and g.index == 1


@settings(max_examples=60)
@given(heading=st.floats(-np.pi, np.pi), rel=st.floats(-np.pi / 2, np.pi / 2), s=st.floats(0.1, 1.0),
       d=st.floats(0.6, 2.9), likelihood=st.sampled_from(["direction", "fitted", "learned"]))
def test_goal_straight_ahead_beats_one_behind(heading, rel, s, d, likelihood):
    """Two known goals at the same distance, one along the joystick direction and one opposite:
    the one ahead wins, under (7.4), under its fitted shape and under a learned exp(-C_U) (8.6)
    alike (both candidates: the default would leave the one behind out as passed,
    test_a_goal_driven_past_is_dropped)."""
    state = _state(1.0, -2.0, heading)
    v_op = command_from_stick(axes_toward(rel, s), U_MIN, U_MAX)
    joy = joystick(state, stick_from_command(v_op, U_MIN, U_MAX), P.deadband)
    ahead = state[:2] + d * np.array([np.cos(joy.direction), np.sin(joy.direction)])
    behind = state[:2] - d * np.array([np.cos(joy.direction), np.sin(joy.direction)])
    params = GoalParams(known_goals=[[*behind, 0.0], [*ahead, 0.0]], n_random=0, drop_passed=False)
    lik = {"direction": DirectionLikelihood(), "fitted": FittedDirectionLikelihood(),
           "learned": CostLikelihood(LinearCost(np.array([1.0, 2.0, 3.0, 0.5, 1.0])))}[likelihood]
    g = predict_goal(params, state, v_op, Surroundings(), None, np.random.default_rng(0), lik)
    assert g.index == 1 and g.posterior[1] > g.posterior[0]


@pytest.mark.parametrize("kappa, w", [(16.942, 0.0259), (2.0, 0.0), (50.0, 0.5)])
def test_the_fitted_likelihood_is_the_von_mises_uniform_mixture(kappa, w):
    """Against scipy.stats.vonmises (independent of the exponentially scaled form used): the
    weights over candidates all round the circle are the mixture's density, normalised."""
    from scipy.stats import vonmises

    state = _state(0.5, -1.0, 0.7)
    joy = joystick(state, np.array([1.0, 0.0]), P.deadband)  # straight ahead: direction = heading
    phi = np.linspace(-np.pi, np.pi, 37)[:-1]
    cands = np.column_stack([state[0] + 2 * np.cos(0.7 + phi), state[1] + 2 * np.sin(0.7 + phi), np.zeros_like(phi)])
    got = FittedDirectionLikelihood(kappa, w)(joy, cands)
    density = (1 - w) * vonmises.pdf(phi, kappa) + w / (2 * np.pi)
    np.testing.assert_allclose(got, density / density.sum(), rtol=1e-9)
    assert np.argmax(got) == np.argmin(np.abs(phi))
    with pytest.raises(ValueError):
        FittedDirectionLikelihood(kappa=0.0)
    with pytest.raises(ValueError):
        FittedDirectionLikelihood(uniform=1.5)

def test_the_joystick_direction_is_where_the_command_bends_the_chair():
    """The reversing rule: for any command, the chord of the arc the command drives over a short
    time points within a few degrees of phi_t* when the stick is mostly forward or back."""
    robot = Unicycle()
    for rel in np.linspace(-np.pi, np.pi, 37):
        a = axes_toward(rel, 0.8)
        joy = joystick(_state(), a, P.deadband)
        assert joy.direction == pytest.approx(wrap_angle(rel), abs=1e-12)
        if abs(np.cos(rel)) < 0.5:
            continue  # mostly turning on the spot: the stick's angle is not a travel direction
        u = command_from_stick(a, U_MIN, U_MAX)
        end = robot.integrate(_state(), u, 0.1)
        bend = wrap_angle(np.arctan2(end[1], end[0]) - (0.0 if u[0] > 0 else np.pi))
        assert np.sign(bend) == np.sign(wrap_angle(joy.direction - (0.0 if u[0] > 0 else np.pi)))


def test_repredicts_exactly_at_d_min_and_d_max():
    """7.2.2: reached when d < d_min (strict), out of range when d >= d_max."""
    goal = ShortTermGoal(pose=np.zeros(3), posterior=np.ones(1), confidence=1.0, candidates=np.zeros((1, 3)),
                         index=0, known=np.zeros(1, dtype=bool))
    at = {d: needs_new_goal(P, _state(d, 0.0, np.pi), goal) for d in
          (np.nextafter(0.5, 0), 0.5, 1.0, np.nextafter(3.0, 0), 3.0, 3.5)}
    assert list(at.values()) == [True, False, False, False, True, True]
    # through the predictor: kept at d = d_min and just below d_max, new at d_max and below d_min
    for d, event in ((0.5, "kept"), (np.nextafter(3.0, 0), "kept"), (3.0, "predicted"), (np.nextafter(0.5, 0), "predicted")):
        g = predict_goal(P, _state(d, 0.0, np.pi), [0.5, 0.0], Surroundings(), goal, np.random.default_rng(1))
        assert g.event == event, d
        if event == "kept":
            np.testing.assert_array_equal(g.pose, goal.pose)


def test_a_goal_driven_past_is_dropped_and_the_printed_rule_keeps_it():
    """A goal 1 m to the side of a chair driving forward, passed by 1 m: within [d_min, d_max),
    so 7.2.2 as printed keeps it; the default predicts anew, and a passed known goal is not a
    candidate. Reversing, the goal behind the axle is ahead of the motion: kept."""
    goal = ShortTermGoal(pose=np.array([0.0, 1.0, 0.0]), posterior=np.ones(1), confidence=1.0,
                         candidates=np.array([[0.0, 1.0, 0.0]]), index=0, known=np.ones(1, dtype=bool))
    past = _state(1.0, 0.0, 0.0)  # 1.41 m from the goal, which is behind the axle line
    assert needs_new_goal(P, past, goal, forward=0.5)
    assert not needs_new_goal(GoalParams(drop_passed=False), past, goal, forward=0.5)
    assert not needs_new_goal(P, past, goal, forward=-0.5) and not needs_new_goal(P, past, goal, forward=0.0)
    surround = Surroundings(known_goals=goal.candidates)
    g = predict_goal(GoalParams(n_random=0), past, [0.5, 0.0], surround, goal, np.random.default_rng(0))
    assert g.event == "no_candidate"
    g = predict_goal(GoalParams(n_random=0, drop_passed=False), past, [0.5, 0.0], surround, goal,
                     np.random.default_rng(0))
    assert g.event == "kept"


def test_a_held_goal_loses_confidence_when_the_user_turns_away():
    """Between predictions P_g is re-evaluated at the current command (guideline 5 of 8.5.3)."""
    params = GoalParams(known_goals=[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]], n_random=0)
    pred = ShortTermGoalPredictor(params, np.random.default_rng(0))
    toward = pred.predict(_state(), [0.5, 0.0])
    away = pred.predict(_state(), command_from_stick(axes_toward(np.pi / 2, 0.5), U_MIN, U_MAX))
    assert toward.index == 0 and away.event == "kept" and away.index == 0
    np.testing.assert_array_equal(away.pose, toward.pose)
    assert away.confidence < 0.5 < toward.confidence


def test_the_printed_7_4_is_not_a_probability_and_the_corrected_one_is():
    phi = np.linspace(-np.pi, np.pi, 721)
    assert np.any(direction_weights_printed(phi) < 0)
    assert np.all(direction_weights_printed(phi[np.abs(phi) > 1.0 + 1e-9]) < 0)
    w = direction_weights(phi)
    assert np.all((w >= 0) & (w <= 1)) and w[360] == 1.0 and w[0] == 0.0


def test_random_goals_lie_in_the_sector_and_below_d_max():
    params = GoalParams(n_random=50)
    state = _state(1.0, 2.0, 0.7)
    v_op = command_from_stick(axes_toward(0.3, 0.9), U_MIN, U_MAX)
    joy = joystick(state, stick_from_command(v_op, U_MIN, U_MAX), params.deadband)
    g = predict_goal(params, state, v_op, Surroundings(), None, np.random.default_rng(3))
    rel = g.candidates[:, :2] - state[:2]
    r = np.hypot(*rel.T)
    ang = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - joy.direction)
    assert g.candidates.shape[0] == 50 and not g.known.any()
    assert np.all((r >= params.r_min) & (r < params.d_max)) and np.all(np.abs(ang) <= params.phi_r + 1e-12)
    # the printed sector (r_max = 3.5 > d_max = 3) draws goals that are out of range at once
    printed = GoalParams(n_random=1, cut_sector_at_d_max=False)
    events = []
    for seed in range(40):
        first = predict_goal(printed, state, v_op, Surroundings(), None, np.random.default_rng(seed))
        again = predict_goal(printed, state, v_op, Surroundings(), first, np.random.default_rng(seed + 100))
        events.append(again.event)
    assert "predicted" in events and "kept" in events


def _hallway():
    """A corridor 1.8 m wide along +x with an opening on the left at x in [3, 4], a person
    standing in it and a group beyond."""
    walls = np.array([[-1.0, -0.9, 8.0, -0.9], [-1.0, 0.9, 3.0, 0.9], [4.0, 0.9, 8.0, 0.9]])
    group = fformation(np.array([[2.5, 2.5, 0.0], [4.0, 2.5, np.pi]]))
    scene = social_scene(people=[[2.2, -0.3, np.pi]], groups=[group])
    return walls, scene


def _inside_hallway(corners) -> bool:
    """Closed form for _hallway's walls: every corner between them or in the opening, and every
    edge crossing the left wall's line y = 0.9 inside the opening 3 < x < 4 (none crossing the
    right wall's line)."""
    x, y = corners[:, 0], corners[:, 1]
    if not np.all((y > -0.9) & ((y < 0.9) | ((x > 3.0) & (x < 4.0)))):
        return False
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        if (a[1] - 0.9) * (b[1] - 0.9) < 0:
            xc = a[0] + (0.9 - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if not 3.0 < xc < 4.0:
                return False
    return True


def test_no_random_goal_where_the_chair_cannot_be():
    """Every random goal kept: the footprint there is inside the corridor (closed form: every
    corner between the walls, or through the opening), out of every personal space and O-space,
    and seen from the chair. Without the test, some draws do fall there."""
    walls, scene = _hallway()
    fp = Footprint()
    free = ChairFreeSpace(footprint=fp, walls=walls, scene=scene)
    params = GoalParams(n_random=20, phi_r=0.6)
    walls_only = ChairFreeSpace(footprint=fp, walls=walls)
    samples = polygon_samples(fp.corners(), 0.05)
    kept = rejected = social = 0
    for seed in range(12):
        for th, v_op in ((0.0, [0.6, 0.0]), (0.5, [0.5, 0.3]), (0.0, [0.5, -0.6])):
            state = _state(0.0, 0.0, th)
            g = predict_goal(params, state, v_op, Surroundings(free=free), None, np.random.default_rng(seed))
            raw = predict_goal(params, state, v_op, Surroundings(), None, np.random.default_rng(seed))
            rejected += int(np.sum(~free(state, raw.candidates)))
            social += int(np.sum(walls_only(state, raw.candidates) & ~free(state, raw.candidates)))
            for pose in g.candidates[~g.known]:
                kept += 1
                c, s = np.cos(pose[2]), np.sin(pose[2])
                world_corners = fp.corners() @ np.array([[c, s], [-s, c]]) + pose[:2]
                assert _inside_hallway(world_corners) and not footprint_hits(fp, pose[None, :], walls)[0]
                world = samples @ np.array([[c, s], [-s, c]]) + pose[:2]
                assert not scene.encroachment(world, 0.0).any
                assert not segments_cross(state[:2], pose[None, :2], walls)[0]
    assert kept > 100 and rejected > 100 and social > 10


def test_segments_cross_closed_form():
    walls = np.array([[0.0, -1.0, 0.0, 1.0], [2.0, 0.0, 2.0, 0.0]])  # a wall and a doorpost point
    ends = np.array([[1.0, 0.0], [-1.0, 0.5], [-1.0, 1.0], [-1.0, 3.0], [3.0, 0.0], [3.0, 0.1]])
    origin = np.array([-1.0, 0.0])
    # through the wall, parallel to it, touching its end, above it, through both, grazing past the point
    np.testing.assert_array_equal(segments_cross(origin, ends, walls), [True, False, False, False, True, True])
    np.testing.assert_array_equal(segments_cross([-1.0, 1.0], [[1.0, 1.0]], walls), [True])  # touches the end
    np.testing.assert_array_equal(segments_cross([1.0, 0.5], [[3.0, 0.5]], walls), [False])  # passes above the point


def test_same_seed_same_goals():
    walls, scene = _hallway()
    surroundings = Surroundings(free=ChairFreeSpace(walls=walls, scene=scene))
    params = GoalParams(n_random=5, phi_r=0.5)

    def run(seed):
        pred = ShortTermGoalPredictor(params, np.random.default_rng(seed))
        state, out = _state(), []
        for k in range(40):
            g = pred.predict(state, [0.6, 0.2 * np.sin(k / 5)], surroundings)
            out.append(g.candidates.copy())
            state = Unicycle().integrate(state, [0.6, 0.2 * np.sin(k / 5)], 0.25)
        return out

    a, b, c = run(11), run(11), run(12)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, c))


def test_meeting_point_is_predicted_when_the_user_heads_for_the_group():
    """7.3.1's one pre-set goal, the group's meeting point, beats the random goal (prior 1 - d/3
    against delta) once the chair is within range and heading its way, and the go-to-goal
    planner (the Planner protocol, until Risk-RRT lands) drives toward it."""
    group = fformation(np.array([[3.0, 2.0, -np.pi / 2], [3.0, -0.4, np.pi / 2]]))
    state = _state(0.5, 0.8, 0.0)
    goals = meeting_goals([group], state)
    to_goal = goals[0, :2] - state[:2]
    assert 0.5 <= np.hypot(*to_goal) < 3.0
    rel = float(np.arctan2(to_goal[1], to_goal[0]))
    v_op = command_from_stick(axes_toward(rel, 0.7), U_MIN, U_MAX)
    pred = ShortTermGoalPredictor(GoalParams(n_random=3), np.random.default_rng(0))
    g = pred.predict(state, v_op, Surroundings(known_goals=goals))
    assert isinstance(pred, GoalPredictor) and g.known[g.index]
    np.testing.assert_allclose(g.pose, goals[0])
    planner = GoToGoal()
    assert isinstance(planner, Planner)
    plan = planner.plan(state, g.pose, {"t": 0.0}, 0.05)
    end = plan.poses[-1]
    assert np.hypot(*(g.pose[:2] - end[:2])) < np.hypot(*to_goal)
