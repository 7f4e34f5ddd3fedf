"""The low-pass filter on the stick before the predictor reads its direction (intent.stick_filter)."""

import numpy as np
import pytest

from intent.base import Surroundings
from intent.goals import GoalParams, ShortTermGoalPredictor, command_from_stick, stick_direction, stick_from_command
from intent.stick_filter import StickFilter


def test_tau_zero_passes_the_command_through():
    f = StickFilter(0.0)
    for k, u in enumerate(np.random.default_rng(0).uniform(-1, 1, (20, 2))):
        assert np.array_equal(f(0.05 * k, u), u)


def test_a_step_reaches_one_minus_1_over_e_after_tau_at_any_rate():
    tau, T = 0.3, 0.3
    for dt in (0.1, 0.05, 0.01):
        f = StickFilter(tau)
        f(0.0, [0.0, 0.0])
        n = int(round(T / dt))
        out = [f(dt * k, [1.0, -0.5]) for k in range(1, n + 1)]
        assert out[-1] == pytest.approx((1 - np.exp(-1.0)) * np.array([1.0, -0.5]), abs=1e-12)


def test_a_sinusoid_is_attenuated_as_the_discrete_first_order_filter_says():
    tau, dt, f_hz = 0.2, 0.05, 5.0 / 3.0  # a frequency that is not a multiple of the sampling's
    a = 1.0 - np.exp(-dt / tau)
    w = 2 * np.pi * f_hz * dt
    gain = abs(a / (1.0 - (1.0 - a) * np.exp(-1j * w)))  # |H(e^{jw})| of u_k = u_{k-1} + a (x_k - u_{k-1})
    f = StickFilter(tau)
    t = dt * np.arange(4000)
    y = np.array([f(tk, [np.sin(2 * np.pi * f_hz * tk), 0.0])[0] for tk in t])
    steady = y[2000:]
    assert np.sqrt(2 * np.mean(steady**2)) == pytest.approx(gain, rel=2e-3)
    assert gain < 0.6


def test_a_time_that_does_not_advance_restarts_at_the_new_command():
    f = StickFilter(0.5)
    f(1.0, [1.0, 0.0])
    assert np.array_equal(f(1.0, [0.0, 1.0]), [0.0, 1.0])
    assert np.array_equal(f(0.5, [0.2, 0.3]), [0.2, 0.3])


@pytest.mark.parametrize("tau", [-0.1, np.inf, np.nan])
def test_a_bad_tau_is_refused(tau):
    with pytest.raises(ValueError):
        StickFilter(tau)
    with pytest.raises(ValueError):
        GoalParams(stick_tau=tau)


def _tremor_axes(n: int, dt: float, rng: np.random.Generator) -> np.ndarray:
    """A push straight ahead with a 5 Hz swing of the turn axis (0.5 of full deflection)."""
    t = dt * np.arange(n)
    phase = rng.uniform(0, 2 * np.pi)
    return np.column_stack([np.full(n, 0.6), 0.5 * np.sin(2 * np.pi * 5.0 * t + phase)])


def test_the_filtered_predictor_reads_a_trembling_push_straight_ahead_closer_to_straight():
    """The direction phi_t* the predictor sees: with tau = 0.2 s a 5 Hz swing of the turn axis
    moves it less than a third as far as the raw stick does."""
    dt, n = 0.05, 200
    axes = _tremor_axes(n, dt, np.random.default_rng(1))
    params = GoalParams(stick_tau=0.2)
    pred = ShortTermGoalPredictor(params, np.random.default_rng(0))
    seen = []
    for k, a in enumerate(axes):
        u = command_from_stick(a, params.u_min, params.u_max)
        seen.append(stick_direction(stick_from_command(pred.filtered(dt * k, u), params.u_min, params.u_max)))
    raw = np.abs(stick_direction(axes))[40:]
    filtered = np.abs(np.array(seen))[40:]
    assert filtered.max() < raw.max() / 3


def test_a_released_stick_resets_the_filter_and_passes_as_it_is():
    params = GoalParams(stick_tau=0.5)
    pred = ShortTermGoalPredictor(params, np.random.default_rng(0))
    pred.filtered(0.0, [0.5, 0.0])
    pred.filtered(0.05, [0.5, 0.0])
    assert np.array_equal(pred.filtered(0.1, [0.0, 0.0]), [0.0, 0.0])
    # the next push starts from itself, not from the memory of the last one
    assert np.array_equal(pred.filtered(0.15, [0.0, 0.4]), [0.0, 0.4])


def test_the_filtered_predictor_gives_a_distribution_and_the_same_goals_for_the_same_seed():
    dt = 0.05
    axes = _tremor_axes(120, dt, np.random.default_rng(2))
    runs = []
    for _ in range(2):
        params = GoalParams(stick_tau=0.2, known_goals=[[2.5, 0.5, 0.0], [1.0, -2.0, 0.0]])
        pred = ShortTermGoalPredictor(params, np.random.default_rng(7))
        poses, state = [], np.zeros(3)
        for k, a in enumerate(axes):
            g = pred.predict(state, command_from_stick(a, params.u_min, params.u_max), Surroundings(t=dt * k))
            assert np.all(np.isfinite(g.posterior)) and g.posterior.sum() == pytest.approx(1.0)
            poses.append(g.pose)
            state = state + np.array([0.02, 0.0, 0.0])
        runs.append(np.array(poses))
    assert np.array_equal(runs[0], runs[1])
