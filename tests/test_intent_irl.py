"""Max-ent IRL of C_U = theta^T f in the short-term-goal setting (intent.irl): the objective's
gradient, recovery of a known theta from synthetic demonstrations, the online update, the
learned cost on the real WHILL traces against (7.4), and learned frequent goals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from intent.goals import CostLikelihood, DirectionLikelihood, axes_toward, joystick
from intent.irl import (
    Demonstrations,
    FeatureMap,
    FrequentGoals,
    GoalGeometry,
    LinearCost,
    OnlineMaxEnt,
    concatenate,
    fit_maxent,
    goal_probabilities,
    objective,
    ring_demonstrations,
    stops,
)
from intent.joystick_data import parse_trace, trace_name
from qpctl.frames import wrap_angle
from qpctl.robots import Unicycle

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "wheelchair_joystick"
HAVE_DATA = len(list(DATA.glob("user*_s*.csv"))) == 12

FEATS = FeatureMap(("stick_cos", "stick_cos_speed", "heading_cos"))
TRUE = np.array([2.0, 4.0, 1.5])


def _synthetic(rng: np.random.Generator, n: int, theta=TRUE, k: int = 6) -> Demonstrations:
    """n instants of a user with the true theta. Goals: k at random bearings and distances in
    [0.5, 3) m around a random pose. The user picks one with probability proportional to
    (1 - d / 3) exp(-theta_heading (1 - cos psi)) (the prior (8.4) and a liking for goals ahead),
    and points the stick at it with a von Mises error of concentration theta_stick +
    theta_speed |a|, i.e. the max-ent density exp(-theta^T f) over stick directions. The Bayes
    posterior over the goals is then exactly the softmax of intent.irl with the true theta."""
    state = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    b, d = rng.uniform(-np.pi, np.pi, (n, k)), rng.uniform(0.5, 3.0, (n, k))
    cands = np.stack([state[:, 0:1] + d * np.cos(b), state[:, 1:2] + d * np.sin(b), b], axis=-1)
    log_prior = np.log(1.0 - d / 3.0)
    pick = log_prior - theta[2] * (1 - np.cos(wrap_angle(b - state[:, 2:3])))
    goal = np.argmax(pick + rng.gumbel(size=(n, k)), axis=1)  # Gumbel-max: a draw from softmax(pick)
    s = rng.uniform(0.1, 1.4, n)
    direction = wrap_angle(b[np.arange(n), goal] + rng.vonmises(0.0, theta[0] + theta[1] * s))
    f = FEATS.of(GoalGeometry.batch(state, direction, s, cands))
    return Demonstrations(f, goal.astype(np.int64), log_prior)


@pytest.fixture(scope="module")
def synthetic():
    rng = np.random.default_rng(2024)
    return _synthetic(rng, 20000), _synthetic(rng, 5000)


def _angle_deg(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def test_gradient_matches_finite_differences(synthetic):
    train, _ = synthetic
    demos = train.take(slice(0, 200))
    theta = np.array([1.0, -0.5, 2.0])
    _, g = objective(theta, demos, l2=0.01)
    h = 1e-6
    fd = [(objective(theta + h * e, demos, 0.01)[0] - objective(theta - h * e, demos, 0.01)[0]) / (2 * h)
          for e in np.eye(3)]
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-9)


def test_learned_theta_recovers_the_true_one(synthetic):
    """Direction within 10 degrees of the true theta, and the predicted goal (the argmax of
    (8.7)) that of the true model on >= 90 % of held-out instants."""
    train, test = synthetic
    fit = fit_maxent(train)
    assert fit.converged
    assert _angle_deg(fit.theta, TRUE) < 10.0
    agree = np.argmax(goal_probabilities(fit.theta, test), axis=1) == np.argmax(goal_probabilities(TRUE, test), axis=1)
    assert agree.mean() >= 0.9
    # and the learned model is no worse than the true one on the held-out goals
    nll_true, _ = objective(TRUE, test)
    nll_fit, _ = objective(fit.theta, test)
    assert nll_fit < nll_true + 0.02


def test_online_update_follows_the_user_as_data_arrives():
    """Batches of 1000 instants: first from the user of TRUE, then from one who drives
    differently (a sharper stick, no liking for goals ahead: 47 degrees away in theta). With a
    window of 10000 instants the learner holds the first model, then moves to the second."""
    other = np.array([6.0, 1.0, 0.3])
    assert _angle_deg(other, TRUE) > 40
    rng = np.random.default_rng(77)
    learner = OnlineMaxEnt.start(FEATS.size, window=10_000)
    for theta in (TRUE, other):
        for _ in range(10):
            learner = learner.update(_synthetic(rng, 1000, theta))
        assert learner.seen == 10_000
        assert _angle_deg(learner.theta, theta) < 10.0
        test = _synthetic(rng, 2000, theta)
        agree = np.argmax(goal_probabilities(learner.theta, test), axis=1) == np.argmax(
            goal_probabilities(theta, test), axis=1)
        assert agree.mean() >= 0.9


def test_the_thesis_cost_is_7_4():
    """exp(-C_U) with theta = 1 on the triangular feature is (7.4) (away from straight behind)."""
    state = np.array([0.3, -0.2, 0.4])
    joy = joystick(state, axes_toward(0.2, 0.6), 0.05)
    b = np.linspace(-3.0, 3.0, 13)
    cands = np.column_stack([state[0] + 2 * np.cos(b), state[1] + 2 * np.sin(b), b])
    np.testing.assert_allclose(CostLikelihood(LinearCost.thesis())(joy, cands), DirectionLikelihood()(joy, cands),
                               rtol=1e-12)


def test_ring_labels_are_where_the_chair_went():
    robot, x, poses = Unicycle(), np.zeros(3), []
    for k in range(60):
        poses.append(x)
        x = robot.integrate(x, [0.5, 0.3], 0.1)
    poses = np.array(poses)
    axes = np.tile([0.5, 0.3], (60, 1))
    r = ring_demonstrations(FeatureMap(("stick_cos",)), poses, axes, horizon=20, n_ring=8)
    assert r.demos.size == 40 and np.all(r.demos.chosen == 0)
    np.testing.assert_allclose(r.travel, np.hypot(*(poses[20:, :2] - poses[:40, :2]).T))
    # the travelled direction (ring index 0) lies between the heading and the stick's direction
    joy = joystick(poses[0], axes[0], 0.05)
    chord = np.arctan2(*(poses[20, 1::-1] - poses[0, 1::-1]))
    f0 = 1 - np.cos(wrap_angle(chord - joy.direction))
    assert r.demos.features[0, 0, 0] == pytest.approx(f0)


def test_batch_features_are_the_per_instant_features():
    rng = np.random.default_rng(9)
    fm = FeatureMap()
    states = np.column_stack([rng.uniform(-3, 3, (20, 2)), rng.uniform(-np.pi, np.pi, 20)])
    axes = rng.uniform(-1, 1, (20, 2))
    cands = np.concatenate([rng.uniform(-3, 3, (20, 7, 2)), np.zeros((20, 7, 1))], axis=-1)
    joys = [joystick(x, a, 0.0) for x, a in zip(states, axes)]
    batch = fm.of(GoalGeometry.batch(states, [j.direction for j in joys], [j.deflection for j in joys], cands))
    for n, j in enumerate(joys):
        np.testing.assert_allclose(batch[n], fm(j, cands[n]), rtol=1e-12, atol=1e-12)


def _load(drivers):
    out = []
    for f in sorted(DATA.glob("user*_s*.csv")):
        driver, level = trace_name(f.name)
        if driver in drivers:
            out.extend(parse_trace(f.read_text(), driver, level))
    return out


def _ring(segments, features):
    return concatenate([ring_demonstrations(features, s.poses, s.axes, horizon=20, n_ring=72, stride=3).demos
                        for s in segments])


@pytest.mark.skipif(not HAVE_DATA, reason=f"WHILL joystick traces not found at {DATA}")
def test_learned_cost_predicts_the_next_2s_of_travel_better_than_7_4():
    """Trained on drivers 1-3, scored on drivers 4-6. Measure: the mean log probability of the
    direction actually travelled over the next 2 s among 72 candidate directions on the circle
    through the point reached (log(1/72) = -4.28 is a uniform guess), and the share of instants
    whose most probable direction is within 30 degrees of it."""
    features = FeatureMap()
    train = _ring(_load({"user1", "user2", "user3"}), features)
    test = _ring(_load({"user4", "user5", "user6"}), features)
    assert train.size > 2000 and test.size > 2000
    theta = fit_maxent(train).theta
    thesis = np.zeros(features.size)
    thesis[features.names.index("triangular")] = 1.0
    scores = {}
    for name, t in (("learned", theta), ("7.4", thesis)):
        p = goal_probabilities(t, test)
        j = np.argmax(p, axis=1)
        err = np.minimum(j, 72 - j) * 5.0
        scores[name] = (float(np.mean(np.log(p[:, 0]))), float(np.mean(err <= 30.0)))
    assert scores["7.4"][0] > -np.log(72)  # (7.4) does carry information...
    assert scores["learned"][0] > scores["7.4"][0] + 1.0  # ...the learned cost far more (nats)
    assert scores["learned"][1] >= scores["7.4"][1]


def test_frequent_goals_from_stops():
    """Three places, visited 4, 3 and 1 times with stops of 3 s among driving: the two visited
    at least twice come back as known goals, within 0.2 m of where the chair stood."""
    rng = np.random.default_rng(5)
    places = np.array([[0.0, 0.0], [6.0, 1.0], [3.0, 5.0]])
    visits = [0, 1, 0, 1, 0, 2, 1, 0]
    poses, speeds = [], []
    for k in visits:
        still = places[k] + rng.normal(0, 0.05, 2)
        poses += [[*still, 0.5]] * 30  # 3 s at 10 Hz
        speeds += [0.0] * 30
        poses += [[*(still + [5.0, 5.0]), 0.0]] * 5  # driving elsewhere
        speeds += [0.6] * 5
    found = stops(np.array(poses), np.array(speeds), dt=0.1)
    assert found.shape == (len(visits), 3)
    goals = FrequentGoals(radius=1.0).update(found[:4]).update(found[4:]).goals(min_visits=2)
    assert goals.shape == (2, 3)
    err = np.min(np.linalg.norm(goals[:, None, :2] - places[None, :2, :], axis=-1), axis=0)
    assert np.all(err < 0.2)
    np.testing.assert_allclose(goals[:, 2], 0.5, atol=1e-12)
