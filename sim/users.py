"""Simulated joystick users (ARCHITECTURE.md "Simulated users").

Every user starts from ``ideal``: pure pursuit toward the goal at 0.4 m/s, computed from the
chair's actual pose each tick, of the corridor centre line, or of a ``route`` (a polyline from
the start through waypoints to the goal) when the scenario gives one. ``drift`` adds a constant
omega, ``jerky`` adds omega spikes at random times, ``weak_right`` cannot push omega below
omega_th (7.3.1), ``tremor`` adds band-limited noise around 5 Hz, ``driver`` drives like the real
WHILL drivers of ``intent.joystick_data`` (stick noise, the chair's lag and magnitudes fitted by
``scripts/fit_joystick.py``), ``constant`` holds a fixed command (the thesis's 4.2.3 cases).
``intended(t, pose)`` is what the user means, ``command(intended, t)`` what reaches the
joystick. Randomness comes only from the Generator passed in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from statistics import NormalDist  # the normal quantile: scipy.stats cost asc 1-2 s at every start

import numpy as np
from numpy.typing import NDArray


from qpctl.frames import wrap_angle

Array = NDArray[np.float64]

ARRIVED = 0.3  # m: a simulated user this near the goal lets go of the joystick


class _Plain:
    """A user whose joystick sends what they intend."""

    def command(self, intended: Array, t: float = 0.0) -> Array:
        return intended


def route_target(route: Array, point: Array, lookahead: float) -> Array:
    """The pure-pursuit target on the polyline ``route`` (k >= 2, 2): ``lookahead`` metres of
    arc past the route point nearest to ``point``, the route's end at most."""
    a, b = route[:-1], route[1:]
    seg = b - a
    length = np.hypot(seg[:, 0], seg[:, 1])
    s = np.clip(np.einsum("ij,ij->i", point - a, seg) / np.maximum(length, 1e-12) ** 2, 0.0, 1.0)
    near = a + s[:, None] * seg
    k = int(np.argmin(np.hypot(*(near - point).T)))
    arc = np.concatenate([[0.0], np.cumsum(length)])
    want = min(arc[k] + s[k] * length[k] + lookahead, arc[-1])
    j = int(min(np.searchsorted(arc, want, side="right") - 1, len(length) - 1))
    return a[j] + (want - arc[j]) / max(length[j], 1e-12) * seg[j]


@dataclass(frozen=True, eq=False)
class IdealUser(_Plain):
    """``route`` (k, 2): the polyline followed to the goal (the start, waypoints and the goal);
    None: the corridor's centre line, then the goal."""

    goal: Array
    speed: float = 0.4
    lookahead: float = 1.5
    omega_max: float = 1.0
    route: Array | None = None

    def arrived(self, pose: Array) -> bool:
        """Within ARRIVED of the goal: the user lets go of the stick."""
        return bool(np.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1]) < ARRIVED)

    def _target(self, x: float, y: float) -> tuple[float, float]:
        if self.route is not None:
            tx, ty = route_target(self.route, np.array([x, y]), self.lookahead)
            return float(tx), float(ty)
        tx = min(x + self.lookahead, float(self.goal[0]))
        return tx, float(self.goal[1]) if tx >= self.goal[0] else 0.0

    def intended(self, t: float, pose: Array) -> Array:
        x, y, th = pose
        to_goal = float(np.hypot(self.goal[0] - x, self.goal[1] - y))
        if to_goal < ARRIVED:
            return np.zeros(2)
        tx, ty = self._target(x, y)
        alpha = float(wrap_angle(np.arctan2(ty - y, tx - x) - th))
        dist = max(float(np.hypot(tx - x, ty - y)), 0.5)
        v = self.speed * max(np.cos(alpha), 0.0) * min(1.0, to_goal)
        omega = float(np.clip(2 * self.speed * np.sin(alpha) / dist, -self.omega_max, self.omega_max))
        return np.array([v, omega])


@dataclass(frozen=True)
class DriftUser(_Plain):
    base: IdealUser
    omega: float = -0.3

    def intended(self, t: float, pose: Array) -> Array:
        # the drift is the hand's bias on the stick: a user who has arrived lets go of it (a
        # drift added to a released stick turned the chair on the spot after its goal)
        if self.base.arrived(pose):
            return np.zeros(2)
        return self.base.intended(t, pose) + np.array([0.0, self.omega])


@dataclass(frozen=True)
class JerkyUser(_Plain):
    """Spikes of +-amp rad/s lasting 0.3-0.6 s, starting as a Poisson process of ``rate`` per s."""

    base: IdealUser
    starts: Array
    lengths: Array
    signs: Array
    amp: float = 0.6

    @classmethod
    def sample(cls, base: IdealUser, rng: np.random.Generator, duration: float, amp: float = 0.6, rate: float = 0.2):
        n = rng.poisson(rate * duration)
        starts = np.sort(rng.uniform(0.0, duration, n))
        return cls(base, starts, rng.uniform(0.3, 0.6, n), rng.choice([-1.0, 1.0], n), amp)

    def intended(self, t: float, pose: Array) -> Array:
        if self.base.arrived(pose):  # a released stick has no spikes
            return np.zeros(2)
        active = (self.starts <= t) & (t < self.starts + self.lengths)
        return self.base.intended(t, pose) + np.array([0.0, self.amp * float(np.sum(self.signs[active]))])


@dataclass(frozen=True)
class ConstantUser(_Plain):
    value: Array = field(default_factory=lambda: np.array([0.2, 0.0]))

    def intended(self, t: float, pose: Array) -> Array:
        return np.array(self.value, dtype=float)


@dataclass(frozen=True)
class WeakRightUser:
    """Right weak signal (7.3.1): omega_op = omega_th whenever the intended omega < omega_th."""

    base: IdealUser
    omega_th: float = -0.1

    def intended(self, t: float, pose: Array) -> Array:
        return self.base.intended(t, pose)

    def command(self, intended: Array, t: float = 0.0) -> Array:
        return np.array([intended[0], max(intended[1], self.omega_th)])


TREMOR_HZ = 5.0  # Hz: parkinsonian rest tremor lies in 4-6 Hz, essential tremor in 4-12 Hz (ours)


@dataclass(frozen=True, eq=False)
class TremorUser:
    """The ideal user's command plus a tremor: band-limited noise, a sum of ``n`` cosines at
    frequencies drawn uniformly in [freq - band / 2, freq + band / 2] with random phases,
    scaled to an RMS of ``amp`` on omega [rad/s] and ``amp_v`` on v [m/s] (independent phases
    per axis). The thesis models no tremor; the values are ours. A user who has let go of the
    stick (intended zero) sends zero. The intended command is the ideal one: the tremor is what
    the hand adds, so it counts in the exertion."""

    base: IdealUser
    freqs: Array  # (n,) Hz
    phases: Array  # (2, n) rad, for v and omega
    amp: float = 0.3
    amp_v: float = 0.05

    @classmethod
    def sample(cls, base: IdealUser, rng: np.random.Generator, amp: float = 0.3, amp_v: float = 0.05,
               freq: float = TREMOR_HZ, band: float = 2.0, n: int = 16) -> "TremorUser":
        if not (freq > band / 2 >= 0 and amp >= 0 and amp_v >= 0):
            raise ValueError("tremor user: need freq > band / 2 >= 0 and non-negative amplitudes")
        freqs = rng.uniform(freq - band / 2, freq + band / 2, n)
        return cls(base, freqs, rng.uniform(0.0, 2 * np.pi, (2, n)), amp, amp_v)

    def intended(self, t: float, pose: Array) -> Array:
        return self.base.intended(t, pose)

    def shake(self, t: float) -> Array:
        """The tremor (v, omega) at t: unit-RMS sums of cosines times (amp_v, amp)."""
        n = self.freqs.size
        unit = np.sqrt(2.0 / n) * np.cos(2 * np.pi * self.freqs * t + self.phases).sum(axis=1)
        return np.array([self.amp_v, self.amp]) * unit

    def command(self, intended: Array, t: float = 0.0) -> Array:
        if not np.any(intended):
            return intended
        return intended + self.shake(t)


@dataclass(frozen=True)
class DriverFit:
    """What the real WHILL drivers do at one speed setting (``scripts/fit_joystick.py`` on the
    traces of :mod:`intent.joystick_data`): the chair's response to the stick per axis (forward
    v, turn omega) as a first-order lag with a dead time, y' = (gain u(t - dead) - y) / tau;
    and the stick's noise while driving, its deviation from its own 1-s moving mean: standard
    deviation ``sigma`` and lag-1 (0.1 s) correlation ``rho`` per axis; the magnitudes: the
    median turn deflection while driving ``turn``, which the stick policy of :class:`DriverUser`
    uses, and the share of driving instants with the stick fully forward ``full_share``, which
    comes out of that policy and its noise (tests/test_users.py compares them)."""

    gain: tuple[float, float]  # m/s and rad/s at full deflection
    dead: tuple[float, float]  # s
    tau: tuple[float, float]  # s
    sigma: tuple[float, float]  # stick units (full deflection = 1)
    rho: tuple[float, float]  # at 0.1 s
    turn: float  # median |turn deflection| while driving and turning
    full_share: float  # share of the driving instants with the stick fully forward (>= 0.95)


DRIVER_FITS = {
    1: DriverFit((0.2752, 0.5479), (0.1, 0.0), (0.426, 0.164), (0.0539, 0.0212), (0.7654, 0.7371), 0.50, 0.7227),
    3: DriverFit((1.0427, 1.1184), (0.1, 0.0), (1.002, 0.355), (0.0936, 0.0408), (0.7408, 0.7188), 0.67, 0.5939),
}
NOISE_WINDOW, NOISE_DT = 11, 0.1  # the fit's moving mean: 11 samples of the 10 Hz traces


def _residual_autocovariance(tau: float, lag: int, window: int = NOISE_WINDOW, dt: float = NOISE_DT) -> float:
    """Autocovariance at ``lag`` samples (of ``dt``) of x - (centred moving mean of x over
    ``window`` samples) for the unit-variance second-order noise of time constant ``tau``, whose
    autocorrelation at a delay s is (1 + |s| / tau) exp(-|s| / tau): h^T C_lag h, h the residual
    filter."""
    h = -np.full(window, 1.0 / window)
    h[window // 2] += 1.0
    i = np.arange(window)
    m = np.abs(lag + i[:, None] - i[None, :]) * dt / tau
    return float(h @ ((1.0 + m) * np.exp(-m)) @ h)


def noise_from_residual(sigma: float, rho: float) -> tuple[float, float]:
    """The hand's noise (stationary sigma, time constant tau [s]) whose deviation from its own
    1-s moving mean, at 10 Hz, has the standard deviation ``sigma`` and lag-1 correlation
    ``rho`` that the fit measures. The noise is white noise through two first-order lags of
    time constant tau (critically damped): an Ornstein-Uhlenbeck process cannot do it, its
    residual's lag-1 correlation never exceeds 0.5 and the drivers' is 0.72-0.77. The moving
    mean takes the slow part away, so the noise itself is larger than its residual."""
    from scipy.optimize import brentq

    def lag1(tau: float) -> float:
        return _residual_autocovariance(tau, 1) / _residual_autocovariance(tau, 0) - rho

    lo, hi = 1e-3, 100.0
    if not (sigma > 0 and lag1(lo) < 0 < lag1(hi)):
        raise ValueError("driver noise: no second-order noise has a residual of this correlation")
    tau = brentq(lag1, lo, hi, xtol=1e-12)
    return float(sigma / np.sqrt(_residual_autocovariance(tau, 0))), float(tau)


def second_order_noise(rng: np.random.Generator, n: int, sigma: float, tau: float, dt: float) -> Array:
    """n samples, ``dt`` apart, of the noise of :func:`noise_from_residual`: a unit-variance
    AR(1) of coefficient r = exp(-dt / tau) through the lag x2 <- r x2 + (1 - r) x1, whose
    stationary variance (1 + r^2) / (1 + r)^2 is divided out; both stages start stationary."""
    r = np.exp(-dt / tau)
    e = rng.standard_normal((2, n))
    x1 = np.empty(n)
    x2 = np.empty(n)
    x1[0] = e[0, 0]
    x2[0] = e[1, 0] * np.sqrt((1 + r * r) / (1 + r) ** 2)  # (a draw of the stationary spread)
    for k in range(1, n):
        x1[k] = r * x1[k - 1] + np.sqrt(1 - r * r) * e[0, k]
        x2[k] = r * x2[k - 1] + (1 - r) * x1[k]
    return sigma * x2 / np.sqrt((1 + r * r) / (1 + r) ** 2)


TURN_ON, TURN_OFF = 0.1, 0.03  # stick units: the intended turn that starts / ends a turn burst (ours)
FULL_FORWARD_COS = np.cos(np.pi / 4)  # the stick stays fully forward while the heading is within 45 deg (ours)


class DriverUser:
    """A user who drives like the real WHILL drivers (``DRIVER_FITS``, setting 1 or 3).

    The intention is the ideal user's at the setting's full-deflection speed. The hand gives
    the forward deflection v / (gain_v cos 45 deg), fully forward while the route is within 45
    degrees of the heading, pressed a little past full (``push``) so that its noise leaves it
    fully forward on the fitted share of those instants. It turns in bursts, as the drivers
    do: once the intended turn in stick units (omega / gain_omega) exceeds ``TURN_ON`` the
    stick goes sideways by at least the drivers' median turn deflection while driving
    (``DriverFit.turn``: 0.50 at s1, 0.67 at s3), and stays so until the intended turn falls
    below ``TURN_OFF``. The hand's noise is a second-order noise
    per axis matched to the fitted residual (:func:`noise_from_residual`), drawn at
    construction; the stick stays within [-1, 1] (a stick pushed fully forward rests on its
    gate, so only the noise that pulls it back shows). The command is what the WHILL makes of
    that stick: the fitted lag and dead time per axis, discretised exactly at the run's
    ``dt``, so the simulated chair (which does what it is told at once, within its rate bounds)
    moves as the real one did. The burst and the lag change state once per :meth:`command`
    call, which the runner makes once per tick; ``last_stick`` is the deflection it used."""

    def __init__(self, base: IdealUser, fit: DriverFit, noise: Array, dt: float) -> None:
        self.base, self.fit, self.noise, self.dt = base, fit, np.asarray(noise, dtype=float), dt
        self.gain = np.array(fit.gain)
        self.alpha = 1.0 - np.exp(-dt / np.array(fit.tau))
        self.delay = [int(round(d / dt)) for d in fit.dead]
        self.y = np.zeros(2)
        self.pending = [[0.0] * d for d in self.delay]  # stick samples in the dead time, per axis
        self.turning = False
        self.last_stick = np.zeros(2)
        sigma_forward = noise_from_residual(fit.sigma[0], fit.rho[0])[0]
        # how far past full the hand presses: its noise then leaves the stick fully forward
        # (>= 0.95) on full_share of the instants it means full forward
        self.push = max(0.0, 0.95 - 1.0 + sigma_forward * NormalDist().inv_cdf(fit.full_share))

    @classmethod
    def sample(cls, base: IdealUser, rng: np.random.Generator, duration: float, dt: float,
               setting: int = 1) -> "DriverUser":
        if setting not in DRIVER_FITS:
            raise ValueError(f"driver user: setting must be one of {sorted(DRIVER_FITS)}, got {setting}")
        fit = DRIVER_FITS[setting]
        n = int(np.ceil(duration / dt)) + 2
        noise = np.column_stack([second_order_noise(rng, n, *noise_from_residual(fit.sigma[a], fit.rho[a]), dt)
                                 for a in range(2)])
        return cls(IdealUser(base.goal, fit.gain[0], base.lookahead, base.omega_max, base.route), fit, noise, dt)

    def intended(self, t: float, pose: Array) -> Array:
        return self.base.intended(t, pose)

    def _stick(self, intended: Array, t: float) -> Array:
        """The deflection (forward, turn) the hand gives at t; updates the turn burst."""
        if not np.any(intended):
            self.turning = False
            return np.zeros(2)  # a released stick has no noise
        a = np.clip(intended / self.gain / np.array([FULL_FORWARD_COS, 1.0]), -1.0, 1.0)
        a[0] += self.push * (a[0] >= 1.0)
        self.turning = abs(a[1]) > (TURN_OFF if self.turning else TURN_ON)
        if self.turning:
            a[1] = np.sign(a[1]) * max(abs(a[1]), self.fit.turn)
        k = min(int(round(t / self.dt)), len(self.noise) - 1)
        return np.clip(a + self.noise[k], -1.0, 1.0)

    def command(self, intended: Array, t: float = 0.0) -> Array:
        a = self.last_stick = self._stick(intended, t)
        out = self.y.copy()
        for axis in range(2):
            q = self.pending[axis]
            q.append(float(a[axis]))
            u = q.pop(0)
            self.y[axis] += self.alpha[axis] * (self.gain[axis] * u - self.y[axis])
        return out


def make_user(model: str, params: dict[str, float], goal: Array, rng: np.random.Generator, duration: float,
              route: Array | None = None, dt: float = 0.05):
    """The user ``model`` with its ``params`` (docs/scenarios.md), driving to ``goal`` along
    ``route`` (the polyline from the start through the waypoints to the goal; None: the
    corridor's centre line)."""
    base = IdealUser(goal=np.asarray(goal, dtype=float), speed=params.get("speed", 0.4),
                     lookahead=params.get("lookahead", 1.5), route=route)
    if model == "ideal":
        return base
    if model == "drift":
        return DriftUser(base, params.get("omega", -0.3))
    if model == "jerky":
        return JerkyUser.sample(base, rng, duration, params.get("amp", 0.6), params.get("rate", 0.2))
    if model == "weak_right":
        return WeakRightUser(base, params.get("omega_th", -0.1))
    if model == "tremor":
        return TremorUser.sample(base, rng, params.get("amp", 0.3), params.get("amp_v", 0.05),
                                 params.get("freq", TREMOR_HZ), params.get("band", 2.0))
    if model == "driver":
        return DriverUser.sample(base, rng, duration, dt, int(params.get("setting", 1)))
    if model == "constant":
        return ConstantUser(np.array([params.get("v", 0.2), params.get("omega", 0.0)]))
    raise ValueError(f"user.model: unknown user {model!r}")
