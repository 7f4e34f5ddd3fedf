"""Simulated joystick users (ARCHITECTURE.md "Simulated users").

Every user starts from ``ideal``: pure pursuit of the corridor centre line toward the goal at
0.4 m/s, computed from the chair's actual pose each tick. ``drift`` adds a constant omega,
``jerky`` adds omega spikes at random times, ``weak_right`` cannot push omega below omega_th
(7.3.1), ``constant`` holds a fixed command (the thesis's 4.2.3 cases). ``intended`` is what
the user means, ``command`` what reaches the joystick. Randomness comes only from the
Generator passed in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from qpctl.frames import wrap_angle

Array = NDArray[np.float64]

ARRIVED = 0.3  # m: a simulated user this near the goal lets go of the joystick


class _Plain:
    """A user whose joystick sends what they intend."""

    def command(self, intended: Array) -> Array:
        return intended


@dataclass(frozen=True)
class IdealUser(_Plain):
    goal: Array
    speed: float = 0.4
    lookahead: float = 1.5
    omega_max: float = 1.0

    def arrived(self, pose: Array) -> bool:
        """Within ARRIVED of the goal: the user lets go of the stick."""
        return bool(np.hypot(self.goal[0] - pose[0], self.goal[1] - pose[1]) < ARRIVED)

    def intended(self, t: float, pose: Array) -> Array:
        x, y, th = pose
        to_goal = float(np.hypot(self.goal[0] - x, self.goal[1] - y))
        if to_goal < ARRIVED:
            return np.zeros(2)
        tx = min(x + self.lookahead, float(self.goal[0]))
        ty = float(self.goal[1]) if tx >= self.goal[0] else 0.0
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

    def command(self, intended: Array) -> Array:
        return np.array([intended[0], max(intended[1], self.omega_th)])


def make_user(model: str, params: dict[str, float], goal: Array, rng: np.random.Generator, duration: float):
    base = IdealUser(goal=np.asarray(goal, dtype=float), speed=params.get("speed", 0.4),
                     lookahead=params.get("lookahead", 1.5))
    if model == "ideal":
        return base
    if model == "drift":
        return DriftUser(base, params.get("omega", -0.3))
    if model == "jerky":
        return JerkyUser.sample(base, rng, duration, params.get("amp", 0.6), params.get("rate", 0.2))
    if model == "weak_right":
        return WeakRightUser(base, params.get("omega_th", -0.1))
    if model == "constant":
        return ConstantUser(np.array([params.get("v", 0.2), params.get("omega", 0.0)]))
    raise ValueError(f"user.model: unknown user {model!r}")
