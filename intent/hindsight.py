"""Baseline: the goal predictor of shared autonomy via hindsight optimisation and the
policy-blending arbitration it is compared with (Javdani, Srinivasa and Bagnell, RSS 2015;
Dragan and Srinivasa, IJRR 2013; personalrobotics/ada_assistance_policy).

Prediction. Over a fixed set of known goals, the log distribution accumulates the user's
"regret" at every tick,

    log p(g) <- log p(g) - beta (Q_g(x, u) - V_g(x)),   normalised,   no goal above 0.99,

the maximum-entropy (Boltzmann) model of a user who is noisily optimal toward g: an action that
wastes cost toward g makes g less likely. Unlike (7.3), this is a filter: evidence adds up over
time, and a uniform start replaces the distance prior (8.4).

Cost for a unicycle. ADA's arm uses a Huber function of the Euclidean distance. A chair facing
away from a goal is not as near it as one facing it, so V_g here is the time of the
turn-then-drive path: turn on the spot toward the goal at omega_max, then drive straight at
v_max (or turn its back to it and reverse at |v_min|, whichever is quicker),

    V_g(x) = min( |wrap(b_g - theta)| / omega_max + d_g / v_max,
                  |wrap(b_g - theta - pi)| / omega_max + d_g / |v_min| ),

the exact cost-to-go of that policy and an upper bound on the minimum time. With time as the
cost, Q_g(x, u) = dt + V_g(x'), x' the state after u held for dt (exact unicycle arc), so
Q - V = 0 when u makes the most of every second toward g and dt when it makes no progress. A
Euclidean V would ignore turning on the spot (Q - V equal for every goal), which is how real
drivers start most turns (the ``rot`` circuits of the WHILL traces).

Arbitration (Dragan and Srinivasa's policy blending): full assistance toward the most probable
goal when p(top 1) - p(top 2) > 0.4, otherwise none. The rule is the controller's
(:mod:`qpctl.sharing.policy`, the ``policy_blend`` navigation mode); :func:`policy_blend` applies
it to one command.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import logsumexp

from qpctl.frames import wrap_angle
from qpctl.robots import Unicycle
from qpctl.sharing.linear import linear_blend
from qpctl.sharing.policy import POLICY_MARGIN, policy_assistance, posterior_margin

from .base import ShortTermGoal

Array = NDArray[np.float64]


def _default_limits() -> tuple[float, float, float]:
    lim = Unicycle().limits
    return float(lim.u_max[0]), float(-lim.u_min[0]), float(lim.u_max[1])


@dataclass(frozen=True)
class HindsightParams:
    """v_max, v_reverse [m/s], omega_max [rad/s]: the chair's limits (the wheelchair's);
    dt: the period between updates [s] (the control tick of the scenarios); beta: weight of
    the regret in log p [1/s] (ADA's weight, 1, with time as the cost); max_prob: the cap on any
    goal (ADA's 0.99); margin: the policy-blending threshold on p(top 1) - p(top 2) (0.4)."""

    v_max: float = field(default_factory=lambda: _default_limits()[0])
    v_reverse: float = field(default_factory=lambda: _default_limits()[1])
    omega_max: float = field(default_factory=lambda: _default_limits()[2])
    dt: float = 0.05
    beta: float = 1.0
    max_prob: float = 0.99
    margin: float = POLICY_MARGIN

    def __post_init__(self) -> None:
        vals = [self.v_max, self.v_reverse, self.omega_max, self.dt, self.beta]
        if not (np.all(np.isfinite(vals)) and min(vals) > 0):
            raise ValueError("hindsight params: speeds, dt and beta must be positive and finite")
        if not (0 < self.max_prob < 1 and 0 <= self.margin < 1):
            raise ValueError("hindsight params: max_prob in (0, 1), margin in [0, 1)")


def cost_to_go(params: HindsightParams, states: ArrayLike, goals: ArrayLike) -> Array:
    """V_g(x) of the module docstring for states (..., 3) and goals (k, 3 or 2) -> (..., k)."""
    x = np.asarray(states, dtype=float)[..., None, :]
    g = np.asarray(goals, dtype=float)[:, :2]
    d = np.hypot(g[:, 0] - x[..., 0], g[:, 1] - x[..., 1])
    b = np.arctan2(g[:, 1] - x[..., 1], g[:, 0] - x[..., 0])
    fwd = np.abs(wrap_angle(b - x[..., 2])) / params.omega_max + d / params.v_max
    back = np.abs(wrap_angle(b - x[..., 2] - np.pi)) / params.omega_max + d / params.v_reverse
    return np.minimum(fwd, back)


def regret(params: HindsightParams, state: ArrayLike, u: ArrayLike, goals: ArrayLike) -> Array:
    """Q_g(x, u) - V_g(x) for each goal: dt + V_g(x after u for dt) - V_g(x)."""
    x = np.asarray(state, dtype=float).reshape(3)
    after = Unicycle().integrate(x, np.asarray(u, dtype=float).reshape(2), params.dt)
    return params.dt + cost_to_go(params, after, goals) - cost_to_go(params, x, goals)


def clip_distribution(log_p: Array, max_prob: float) -> Array:
    """No goal above ``max_prob``: the excess of the top goal is spread evenly over the others
    (in probability), as ADA's ``clip_prob``; one goal alone is left at 1."""
    if log_p.size <= 1:
        return log_p - logsumexp(log_p)
    p = np.exp(log_p - logsumexp(log_p))
    i = int(np.argmax(p))
    if p[i] > max_prob:
        p = p + (p[i] - max_prob) / (p.size - 1)
        p[i] = max_prob
    return np.log(p)


def update_log_distribution(params: HindsightParams, log_p: Array, state, u, goals) -> Array:
    """One tick: log p(g) -= beta (Q_g - V_g), normalised, capped (module docstring)."""
    return clip_distribution(log_p - params.beta * regret(params, state, u, goals), params.max_prob)


class HindsightPredictor:
    """The hindsight-optimisation predictor as an :class:`intent.base.GoalPredictor` over the
    fixed ``goals`` (k, 3); call it once per ``params.dt``. P_g is the top goal's probability."""

    def __init__(self, goals: ArrayLike, params: HindsightParams = HindsightParams()) -> None:
        g = np.array(goals, dtype=float).reshape(-1, 3)
        if g.shape[0] == 0 or not np.all(np.isfinite(g)):
            raise ValueError("hindsight predictor: needs at least one finite goal")
        g.setflags(write=False)
        self.goals, self.params = g, params
        self.log_p = np.full(g.shape[0], -np.log(g.shape[0]))

    def predict(self, state: ArrayLike, v_op: ArrayLike, surroundings=None) -> ShortTermGoal:
        x, u = np.asarray(state, dtype=float).reshape(3), np.asarray(v_op, dtype=float).reshape(2)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            raise ValueError("hindsight predictor: state and v_op must be finite")
        self.log_p = update_log_distribution(self.params, self.log_p, x, u, self.goals)
        p = np.exp(self.log_p)
        i = int(np.argmax(p))
        return ShortTermGoal(
            pose=self.goals[i].copy(), posterior=p, confidence=float(p[i]), candidates=self.goals,
            index=i, known=np.ones(p.size, dtype=bool), event="predicted",
        )


@dataclass(frozen=True)
class Arbitration:
    """The blended command, the assistance alpha (1: the robot's command, 0: the user's) and
    the goal assisted toward (-1: none)."""

    command: Array
    alpha: float
    goal: int


def policy_blend(posterior: ArrayLike, v_op: ArrayLike, v_r: ArrayLike,
                 margin: float = POLICY_MARGIN) -> Arbitration:
    """Policy blending: u = v_r (the robot's command toward the top goal) when p(top 1) -
    p(top 2) > margin, else u = v_op. With one goal, p(top 2) = 0."""
    p = np.asarray(posterior, dtype=float).ravel()
    if p.size == 0 or not np.all(np.isfinite(p)):
        raise ValueError("policy blending: the posterior must be finite and non-empty")
    top = int(np.argmax(p))
    u_op, u_r = np.asarray(v_op, dtype=float).reshape(2), np.asarray(v_r, dtype=float).reshape(2)
    A = policy_assistance(posterior_margin(p, top), 2, margin)
    return Arbitration(linear_blend(u_op, u_r, A), float(A[0]), top if A[0] > 0 else -1)
