"""Simulated users: a user who has arrived lets go of the stick, whatever their impairment."""

from __future__ import annotations

import numpy as np
import pytest

from sim.users import ARRIVED, DriftUser, IdealUser, JerkyUser

GOAL = np.array([28.0, 0.0])


@pytest.mark.parametrize("make", [lambda b: DriftUser(b, -0.3),
                                  lambda b: JerkyUser(b, np.array([0.0]), np.array([100.0]), np.array([1.0]), 0.6)])
def test_an_arrived_user_releases_the_stick(make):
    """After the goal of assisted_corridor_drift the drift was still added to the released
    stick: the raw command flipped between -0.3 and 0.7 rad/s and the chair crept about."""
    user = make(IdealUser(GOAL))
    for offset in (0.0, 0.1, ARRIVED * 0.99):
        pose = np.array([GOAL[0] - offset, 0.0, 0.2])
        np.testing.assert_array_equal(user.intended(10.0, pose), [0.0, 0.0])


def test_a_driving_user_keeps_the_drift():
    base = IdealUser(GOAL)
    pose = np.array([5.0, 0.1, 0.0])
    np.testing.assert_allclose(DriftUser(base, -0.3).intended(0.0, pose), base.intended(0.0, pose) + [0.0, -0.3])


# -- routes, tremor and the driver fitted to the real WHILL traces ----------------------------------
from qpctl.robots import Unicycle  # noqa: E402
from sim.users import (DRIVER_FITS, NOISE_WINDOW, DriverUser, TremorUser, noise_from_residual,  # noqa: E402
                       route_target, second_order_noise)


def test_the_route_target_is_lookahead_along_the_polyline_from_the_nearest_point():
    route = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, -3.0]])
    np.testing.assert_allclose(route_target(route, np.array([1.0, 0.3]), 1.5), [2.5, 0.0])
    np.testing.assert_allclose(route_target(route, np.array([3.5, 0.2]), 1.5), [4.0, -1.0])  # round the corner
    np.testing.assert_allclose(route_target(route, np.array([4.2, -2.5]), 1.5), [4.0, -3.0])  # the end at most


def test_a_tremor_has_its_rms_and_its_band_and_a_released_stick_none():
    user = TremorUser.sample(IdealUser(GOAL), np.random.default_rng(3), amp=0.3, amp_v=0.05, freq=5.0, band=2.0)
    t = np.arange(0.0, 200.0, 0.01)
    shake = np.array([user.shake(s) for s in t])
    np.testing.assert_allclose(np.sqrt(np.mean(shake ** 2, axis=0)), [0.05, 0.3], rtol=0.03)
    spectrum = np.abs(np.fft.rfft(shake[:, 1])) ** 2
    f = np.fft.rfftfreq(t.size, 0.01)
    assert spectrum[(f >= 4.0) & (f <= 6.0)].sum() > 0.999 * spectrum.sum()
    np.testing.assert_array_equal(user.command(np.zeros(2), 1.0), [0.0, 0.0])


def _residual_stats(x: np.ndarray) -> tuple[float, float]:
    """The fit's noise measure (scripts/fit_joystick.py): deviation from the 1-s moving mean."""
    k = np.ones(NOISE_WINDOW) / NOISE_WINDOW
    r = x - np.convolve(np.pad(x, NOISE_WINDOW // 2, mode="edge"), k, mode="valid")
    return float(np.std(r)), float(np.corrcoef(r[:-1], r[1:])[0, 1])


@pytest.mark.parametrize("setting", sorted(DRIVER_FITS))
def test_the_driver_noise_measured_as_the_fit_does_is_the_drivers(setting):
    """Second-order noise at the simulator's 20 Hz, sampled at the traces' 10 Hz and measured
    like the traces: the drivers' residual spread within 3 %, its correlation within 0.03 (the
    20 Hz discretisation of the two lags)."""
    fit = DRIVER_FITS[setting]
    rng = np.random.default_rng(7)
    for axis in range(2):
        x = second_order_noise(rng, 400_000, *noise_from_residual(fit.sigma[axis], fit.rho[axis]), 0.05)[::2]
        sigma, rho = _residual_stats(x)
        assert sigma == pytest.approx(fit.sigma[axis], rel=0.03)
        assert rho == pytest.approx(fit.rho[axis], abs=0.03)


def test_an_ou_process_cannot_give_the_drivers_residual_correlation():
    """Why the noise is second order: the residual of an AR(1) after the 1-s moving mean has a
    lag-1 correlation below 0.5 whatever its own, and the drivers' is 0.72-0.77."""
    rng = np.random.default_rng(1)
    for r in (0.5, 0.9, 0.99):
        e = rng.standard_normal(200_000)
        x = np.empty_like(e)
        x[0] = e[0]
        for k in range(1, e.size):
            x[k] = r * x[k - 1] + np.sqrt(1 - r * r) * e[k]
        assert _residual_stats(x)[1] < 0.51


@pytest.mark.parametrize("setting", sorted(DRIVER_FITS))
def test_the_driver_command_is_the_whill_response_to_the_stick(setting):
    """A held stick: the command follows the fitted lag, gain (1 - exp(-(t - dead) / tau)) after
    the dead time, exactly at the run's ticks (the lag discretised exactly)."""
    fit, dt = DRIVER_FITS[setting], 0.05
    user = DriverUser(IdealUser(GOAL), fit, np.zeros((2000, 2)), dt)
    user.push = 0.0
    out = np.array([user.command(np.array([fit.gain[0], 0.3 * fit.gain[1]]), k * dt) for k in range(200)])
    a = user.last_stick  # the stick held: full forward, a turn burst of the drivers' median
    assert a[0] == 1.0 and a[1] == pytest.approx(fit.turn)
    t = np.arange(200) * dt
    for axis in range(2):
        # the command of tick k reflects the stick up to tick k - 1 (the lag's state before the step)
        lagged = np.clip(t - dt - fit.dead[axis], 0.0, None) + dt * (t - dt >= fit.dead[axis] - 1e-12)
        want = fit.gain[axis] * a[axis] * (1 - np.exp(-np.where(t - dt >= fit.dead[axis] - 1e-12, lagged, 0.0)
                                                       / fit.tau[axis]))
        np.testing.assert_allclose(out[:, axis], want, atol=1e-12)


def _drive(user, pose: np.ndarray, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop with the plain unicycle: the sticks and the intended commands, every tick."""
    robot, sticks, wants = Unicycle(), [], []
    for k in range(int(duration / dt)):
        want = user.intended(k * dt, pose)
        pose = robot.integrate(pose, user.command(want, k * dt), dt)
        sticks.append(user.last_stick)
        wants.append(want)
    return np.array(sticks), np.array(wants)


@pytest.mark.parametrize("setting", sorted(DRIVER_FITS))
def test_the_driver_turns_as_the_drivers_do(setting):
    """Around a 6 x 4 m rectangle (the traces' rect circuits), the stick sampled at 10 Hz and
    measured as scripts/fit_joystick.py measures the traces: the median turn deflection while
    driving and turning is the drivers' within 0.03."""
    fit, dt = DRIVER_FITS[setting], 0.05
    route = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 4.0], [0.0, 4.0], [0.0, 0.3]])
    turns = []
    for seed in range(3):
        user = DriverUser.sample(IdealUser(route[-1], route=route), np.random.default_rng(seed), 60.0, dt, setting)
        ax = _drive(user, np.zeros(3), 60.0, dt)[0][::2]
        turns.append(np.abs(ax[:, 1][(np.abs(ax[:, 1]) > 0.1) & (ax[:, 0] > 0.2)]))
    assert np.median(np.concatenate(turns)) == pytest.approx(fit.turn, abs=0.03)


@pytest.mark.parametrize("setting", sorted(DRIVER_FITS))
def test_a_driver_meaning_full_forward_holds_it_as_often_as_the_drivers(setting):
    """Straight down a long corridor: the stick is fully forward (>= 0.95) on the drivers'
    share of the instants within 0.03 (its noise pulls it off the gate as often as theirs; 3
    x 250 s of a noise correlated over 0.2-0.3 s leave a sampling error near 0.01)."""
    fit, dt = DRIVER_FITS[setting], 0.05
    full = []
    for seed in range(3):
        user = DriverUser.sample(IdealUser(np.array([1000.0, 0.0])), np.random.default_rng(seed), 250.0, dt, setting)
        sticks, wants = _drive(user, np.zeros(3), 250.0, dt)
        meant = wants[:, 0] / fit.gain[0] >= np.cos(np.pi / 4)
        full.append(sticks[meant, 0] >= 0.95)
    assert np.mean(np.concatenate(full)) == pytest.approx(fit.full_share, abs=0.03)
