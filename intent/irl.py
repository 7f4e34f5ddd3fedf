"""Learning the user model C_U = theta^T f(X, v_op) of (8.6) by maximum-entropy inverse
reinforcement learning (Ziebart, Maas, Bagnell and Dey, AAAI 2008) in the short-term-goal setting
of 8.5.2, and learning the frequent goals of 7.2.2 from where users went.

The setting. At a prediction instant the user, at X_t with command v_op, is heading to one of a
finite set of short-term goals X_G; each candidate X_i stands for the short path toward it, with
features f(X_t, v_op, X_i). Max-ent IRL's distribution over paths, P(path) ~ exp(-theta^T f), is
then a softmax over the candidates, times the prior of (8.4) / (8.5):

    P(X_i | X_t, v_op) = exp(-theta^T f_i) P(X_i | X_t) / sum_j exp(-theta^T f_j) P(X_j | X_t),

exactly the posterior (8.3) with the likelihood (8.6), so the learned cost plugs into
:class:`intent.goals.CostLikelihood` unchanged. The demonstrations are the logged (X_k, v_op,k)
with, in hindsight, the goal the user reached; the maximum-likelihood theta is the max-ent
solution, whose gradient is Ziebart's feature matching: the demonstrated goals' features minus
their expectation under the model. The objective is convex (a log-sum-exp of linear functions);
it is minimised with L-BFGS (scipy) and its gradient is checked against finite differences in
``tests/test_intent_irl.py``. The softmax is the exact Bayes posterior of a user who picks a
goal with probability ~ exp(-theta_g^T f_g(X, X_i)) P(X_i | X_t) (features of the goal alone,
such as ``heading_cos``) and then draws the stick direction from the max-ent density
~ exp(-theta_s^T f_s) of features that depend on the goal only through its angle to the stick
(``stick_cos``, ...): the normaliser of that density over the stick directions is then the same
for every goal and cancels (the synthetic demonstrations of the tests are drawn that way).

Why not a library. ``irl-maxent`` (PyPI 0.1.0, 2022) implements Ziebart's algorithm on a tabular
MDP: it needs a states x states x actions transition tensor and one feature row per discrete
state. ``imitation`` (1.0.1) implements MCE-IRL on tabular gym environments and adversarial IRL
with torch policies (it pulls in torch, gymnasium and stable-baselines3). Here the state is
continuous and the decision is a choice among a handful of goals drawn anew at each instant,
which neither represents; the goal-set softmax is a few lines of numpy.

Hindsight labels on a trace (:func:`ring_demonstrations`): the goal reached is the position
``horizon`` steps later; the candidates are that point and ``n_ring - 1`` others on the circle
through it around the chair, evenly spaced in bearing, so the model is scored on the direction
of the next seconds of travel.

Online (8.5.2's "learn this cost function online"): :class:`OnlineMaxEnt` keeps the last
instants in a window and refits theta from its previous value as each batch arrives; being
convex, each refit is the exact optimum of the window, and the window lets the model follow a
user whose driving changes.

Frequent goals (7.2.2): the places where a user stops for a while (:func:`stops`) are clustered
online (:class:`FrequentGoals`, leader clustering with running means): each cluster seen often
enough becomes a known goal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize
from scipy.special import logsumexp

from qpctl.frames import wrap_angle

from .goals import Joystick, angles_to_joystick, bearings, direction_weights, stick_direction

Array = NDArray[np.float64]

TRIANGULAR_FLOOR = 1e-3  # (7.4) is 0 straight behind: its cost would be infinite there


# --- features f(X_t, v_op, X_i), registered in one place --------------------------------------


@dataclass(frozen=True)
class GoalGeometry:
    """What the features see of each candidate, broadcast together: ``phi`` the angle from the
    joystick direction to it (phi_i* of (7.4)), ``psi`` the angle from the chair's heading to
    it, ``deflection`` |a| of the stick. One instant: shapes (n,); a batch: (N, K) and (N, 1)."""

    phi: Array
    psi: Array
    deflection: Array

    @classmethod
    def of(cls, joy: Joystick, candidates: Array) -> GoalGeometry:
        c = np.asarray(candidates, dtype=float).reshape(-1, 3)
        return cls(angles_to_joystick(joy, c), wrap_angle(bearings(joy.state, c) - joy.state[2]),
                   np.full(c.shape[0], joy.deflection))

    @classmethod
    def batch(cls, states: ArrayLike, directions: ArrayLike, deflections: ArrayLike, candidates: ArrayLike) -> GoalGeometry:
        """N instants at once: ``states`` (N, 3), joystick ``directions`` (N,) in the world,
        ``deflections`` (N,), ``candidates`` (N, K, 3)."""
        x = np.asarray(states, dtype=float).reshape(-1, 3)
        c = np.asarray(candidates, dtype=float)
        if c.ndim != 3 or c.shape[0] != x.shape[0] or c.shape[2] != 3:
            raise ValueError("goal geometry: candidates must be (N, K, 3) for N states")
        b = np.arctan2(c[..., 1] - x[:, 1:2], c[..., 0] - x[:, 0:1])
        d = np.asarray(directions, dtype=float).reshape(-1, 1)
        return cls(wrap_angle(b - d), wrap_angle(b - x[:, 2:3]), np.asarray(deflections, dtype=float).reshape(-1, 1))


def _triangular(g: GoalGeometry) -> Array:
    """-log of (7.4)'s weight: theta = 1 on it alone gives back (7.4)."""
    return -np.log(np.maximum(direction_weights(g.phi), TRIANGULAR_FLOOR))


def _stick_cos(g: GoalGeometry) -> Array:
    """1 - cos(phi_i): a von Mises shape around the joystick direction."""
    return 1.0 - np.cos(g.phi)


def _stick_cos_speed(g: GoalGeometry) -> Array:
    """|a| (1 - cos(phi_i)): the same, sharper the further the stick is pushed."""
    return g.deflection * (1.0 - np.cos(g.phi))


def _stick_abs(g: GoalGeometry) -> Array:
    """|phi_i| / pi: a Laplace shape (heavier tails than von Mises)."""
    return np.abs(g.phi) / np.pi


def _heading_cos(g: GoalGeometry) -> Array:
    """1 - cos(psi_i): over a few seconds a chair goes less far round than the stick points."""
    return 1.0 - np.cos(g.psi)


FEATURES: dict[str, Callable[[GoalGeometry], Array]] = {
    "triangular": _triangular,
    "stick_cos": _stick_cos,
    "stick_cos_speed": _stick_cos_speed,
    "stick_abs": _stick_abs,
    "heading_cos": _heading_cos,
}
DEFAULT_FEATURES = ("triangular", "stick_cos", "stick_cos_speed", "stick_abs", "heading_cos")


@dataclass(frozen=True)
class FeatureMap:
    """f(X_t, v_op, X_i) as the named entries of ``FEATURES``."""

    names: tuple[str, ...] = DEFAULT_FEATURES

    def __post_init__(self) -> None:
        unknown = [n for n in self.names if n not in FEATURES]
        if unknown or not self.names:
            raise ValueError(f"feature map: unknown or no features {unknown} (known: {sorted(FEATURES)})")

    @property
    def size(self) -> int:
        return len(self.names)

    def of(self, g: GoalGeometry) -> Array:
        """(..., F) features of a geometry (one instant (n, F), a batch (N, K, F))."""
        shape = np.broadcast_shapes(g.phi.shape, g.psi.shape, g.deflection.shape)
        return np.stack([np.broadcast_to(FEATURES[n](g), shape) for n in self.names], axis=-1)

    def __call__(self, joy: Joystick, candidates: ArrayLike) -> Array:
        """(n, F) features of the candidates (n, 3) at one instant."""
        return self.of(GoalGeometry.of(joy, np.asarray(candidates, dtype=float)))


@dataclass(frozen=True, eq=False)
class LinearCost:
    """C_U = theta^T f (8.5.2), a cost for :class:`intent.goals.CostLikelihood`."""

    theta: Array
    features: FeatureMap = field(default_factory=FeatureMap)

    def __post_init__(self) -> None:
        t = np.array(self.theta, dtype=float).reshape(-1)
        if t.size != self.features.size or not np.all(np.isfinite(t)):
            raise ValueError("linear cost: theta must be finite, one weight per feature")
        t.setflags(write=False)
        object.__setattr__(self, "theta", t)

    @classmethod
    def thesis(cls) -> LinearCost:
        """The cost whose exp(-C_U) is (7.4) (floored at ``TRIANGULAR_FLOOR``)."""
        return cls(np.array([1.0]), FeatureMap(("triangular",)))

    def __call__(self, joy: Joystick, candidates: ArrayLike) -> Array:
        return self.features(joy, candidates) @ self.theta


# --- demonstrations and the max-ent objective -------------------------------------------------


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """N prediction instants with up to K candidates each: ``features`` (N, K, F), ``chosen``
    (N,) the index of the goal the user went to, ``log_prior`` (N, K) log P(X_i | X_t) (-inf
    for padding: a candidate that does not exist)."""

    features: Array
    chosen: NDArray[np.int64]
    log_prior: Array

    def __post_init__(self) -> None:
        n, k, _ = self.features.shape
        if self.chosen.shape != (n,) or self.log_prior.shape != (n, k):
            raise ValueError("demonstrations: features (N, K, F), chosen (N,), log_prior (N, K)")
        if n and not np.all(np.isfinite(self.log_prior[np.arange(n), self.chosen])):
            raise ValueError("demonstrations: a chosen goal must have a positive prior")

    @property
    def size(self) -> int:
        return int(self.chosen.shape[0])

    def take(self, rows) -> Demonstrations:
        return Demonstrations(self.features[rows], self.chosen[rows], self.log_prior[rows])


def demonstrations(
    feature_map: FeatureMap,
    joys: Sequence[Joystick],
    candidate_sets: Sequence[ArrayLike],
    chosen: Sequence[int],
    priors: Sequence[ArrayLike] | None = None,
) -> Demonstrations:
    """Demonstrations from per-instant joysticks, candidate sets (n_k, 3), chosen indices and
    priors (default uniform), padded to the largest set."""
    sets = [np.asarray(c, dtype=float).reshape(-1, 3) for c in candidate_sets]
    n, k = len(sets), max((s.shape[0] for s in sets), default=0)
    f = np.zeros((n, k, feature_map.size))
    lp = np.full((n, k), -np.inf)
    for i, (joy, c) in enumerate(zip(joys, sets)):
        f[i, : c.shape[0]] = feature_map(joy, c)
        p = np.ones(c.shape[0]) if priors is None else np.asarray(priors[i], dtype=float)
        with np.errstate(divide="ignore"):
            lp[i, : c.shape[0]] = np.log(p)
    return Demonstrations(f, np.asarray(chosen, dtype=np.int64), lp)


def _scores(theta: Array, demos: Demonstrations) -> tuple[Array, Array]:
    s = demos.log_prior - demos.features @ theta
    return s, logsumexp(s, axis=1, keepdims=True)


def goal_probabilities(theta: ArrayLike, demos: Demonstrations) -> Array:
    """(N, K) P(X_i | X_t, v_op) of the module docstring."""
    s, lse = _scores(np.asarray(theta, dtype=float), demos)
    return np.exp(s - lse)


def objective(theta: ArrayLike, demos: Demonstrations, l2: float = 0.0) -> tuple[float, Array]:
    """Mean negative log-likelihood of the chosen goals (+ l2 / 2 |theta|^2) and its gradient,
    mean(f_chosen - E_theta[f]) + l2 theta (feature matching)."""
    t = np.asarray(theta, dtype=float)
    s, lse = _scores(t, demos)
    rows = np.arange(demos.size)
    nll = float(np.mean(lse[:, 0] - s[rows, demos.chosen])) + 0.5 * l2 * float(t @ t)
    p = np.exp(s - lse)
    expected = np.einsum("nk,nkf->nf", p, demos.features)  # padding: p = 0, features 0
    grad = np.mean(demos.features[rows, demos.chosen] - expected, axis=0) + l2 * t
    return nll, grad


@dataclass(frozen=True)
class MaxEntFit:
    theta: Array
    nll: float  # mean negative log-likelihood per instant [nats]
    iterations: int
    converged: bool


def fit_maxent(demos: Demonstrations, l2: float = 1e-4, theta0: ArrayLike | None = None) -> MaxEntFit:
    """The max-ent theta: minimise :func:`objective` by L-BFGS (convex: the optimum is global)."""
    if demos.size == 0:
        raise ValueError("max-ent IRL: no demonstrations")
    f = demos.features.shape[2]
    x0 = np.zeros(f) if theta0 is None else np.asarray(theta0, dtype=float).reshape(f)
    res = minimize(objective, x0, args=(demos, l2), jac=True, method="L-BFGS-B",
                   options={"maxiter": 500, "gtol": 1e-9, "ftol": 1e-13})
    return MaxEntFit(np.asarray(res.x, dtype=float), float(res.fun), int(res.nit), bool(res.success))


def concatenate(parts: Sequence[Demonstrations]) -> Demonstrations:
    """One set from several, padded to the largest candidate count."""
    parts = [d for d in parts if d.size]
    if not parts:
        raise ValueError("demonstrations: nothing to concatenate")
    k = max(d.features.shape[1] for d in parts)

    def pad(d: Demonstrations, arr, fill):
        width = [(0, 0), (0, k - arr.shape[1])] + [(0, 0)] * (arr.ndim - 2)
        return np.pad(arr, width, constant_values=fill)

    return Demonstrations(np.concatenate([pad(d, d.features, 0.0) for d in parts]),
                          np.concatenate([d.chosen for d in parts]),
                          np.concatenate([pad(d, d.log_prior, -np.inf) for d in parts]))


@dataclass(frozen=True, eq=False)
class OnlineMaxEnt:
    """Max-ent IRL as data arrives: each batch joins the last ``window`` instants kept, and
    theta is refitted from where it was (warm-started L-BFGS: a few iterations once theta has
    settled). The objective is convex, so every update lands on the exact optimum of the data
    in the window, with no step size to tune; the window lets the model follow a user whose
    driving changes (a stochastic-gradient step per batch would need many passes to get as
    near). Immutable: :meth:`update` returns the next learner."""

    theta: Array
    data: Demonstrations | None = None
    window: int = 50_000
    l2: float = 1e-4

    @classmethod
    def start(cls, n_features: int, window: int = 50_000, l2: float = 1e-4) -> OnlineMaxEnt:
        if window < 1:
            raise ValueError("online max-ent: the window must hold at least one instant")
        return cls(np.zeros(n_features), None, window, l2)

    @property
    def seen(self) -> int:
        """Instants in the window."""
        return 0 if self.data is None else self.data.size

    def update(self, batch: Demonstrations) -> OnlineMaxEnt:
        if batch.size == 0:
            return self
        data = concatenate([batch] if self.data is None else [self.data, batch])
        data = data.take(slice(max(0, data.size - self.window), None))
        theta = fit_maxent(data, self.l2, self.theta).theta
        return OnlineMaxEnt(theta, data, self.window, self.l2)


# --- hindsight labels on a logged trace -----------------------------------------------------


@dataclass(frozen=True)
class RingDemonstrations:
    demos: Demonstrations
    steps: NDArray[np.int64]  # the trace index of each instant
    travel: Array  # (N,) distance to the point reached [m]


def ring_demonstrations(
    feature_map: FeatureMap,
    poses: ArrayLike,
    axes: ArrayLike,
    horizon: int,
    n_ring: int = 72,
    deadband: float = 0.05,
    min_travel: float = 0.2,
    stride: int = 1,
) -> RingDemonstrations:
    """Hindsight demonstrations from a trace (module docstring): ``poses`` (T, 3), joystick
    ``axes`` (T, 2) (forward, turn); instants where the stick gives a direction and the chair
    travels at least ``min_travel`` metres in ``horizon`` steps, every ``stride``-th instant
    (10 Hz neighbours say nearly the same). The chosen goal is index 0; candidate j lies
    j 360 / n_ring degrees counter-clockwise of it."""
    x = np.asarray(poses, dtype=float).reshape(-1, 3)
    a = np.asarray(axes, dtype=float).reshape(-1, 2)
    if horizon < 1 or n_ring < 2 or stride < 1:
        raise ValueError("ring demonstrations: horizon >= 1 step, n_ring >= 2 and stride >= 1")
    k = np.arange(0, max(x.shape[0] - horizon, 0), stride)
    d = x[k + horizon, :2] - x[k, :2]
    r = np.hypot(d[:, 0], d[:, 1])
    ok = (r >= min_travel) & (np.hypot(a[k, 0], a[k, 1]) > deadband)
    k, d, r = k[ok], d[ok], r[ok]
    b = np.arctan2(d[:, 1], d[:, 0])[:, None] + 2 * np.pi * np.arange(n_ring) / n_ring
    ring = np.stack([x[k, 0:1] + r[:, None] * np.cos(b), x[k, 1:2] + r[:, None] * np.sin(b), wrap_angle(b)], axis=-1)
    directions = wrap_angle(x[k, 2] + stick_direction(a[k]))
    f = feature_map.of(GoalGeometry.batch(x[k], directions, np.hypot(a[k, 0], a[k, 1]), ring))
    demos = Demonstrations(f, np.zeros(k.size, dtype=np.int64), np.zeros((k.size, n_ring)))
    return RingDemonstrations(demos, k.astype(np.int64), r)


# --- frequent goals -------------------------------------------------------------------------


def stops(poses: ArrayLike, speeds: ArrayLike, dt: float, v_stop: float = 0.05, min_duration: float = 2.0) -> Array:
    """Poses (m, 3) where the chair stood still (|v| < v_stop) for at least ``min_duration``
    seconds: the mean position of each stop and the heading it arrived with."""
    x = np.asarray(poses, dtype=float).reshape(-1, 3)
    still = np.abs(np.asarray(speeds, dtype=float).reshape(-1)) < v_stop
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    out = [
        [*x[s:e, :2].mean(axis=0), x[s, 2]]
        for s, e in zip(edges[::2], edges[1::2])
        if (e - s) * dt >= min_duration
    ]
    return np.array(out, dtype=float).reshape(-1, 3)


@dataclass(frozen=True)
class FrequentGoals:
    """Online leader clustering of visited places: a visit within ``radius`` of a cluster's
    centre joins it (running mean of position, circular mean of heading), otherwise it starts a
    new cluster. Immutable: :meth:`update` returns the next state."""

    centres: Array = field(default_factory=lambda: np.zeros((0, 2)))
    heading_sums: Array = field(default_factory=lambda: np.zeros((0, 2)))  # sum (cos, sin)
    counts: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    radius: float = 1.0

    def update(self, visits: ArrayLike) -> FrequentGoals:
        c, h, n = self.centres.copy(), self.heading_sums.copy(), self.counts.copy()
        for x, y, th in np.asarray(visits, dtype=float).reshape(-1, 3):
            d = np.hypot(c[:, 0] - x, c[:, 1] - y) if n.size else np.zeros(0)
            if d.size and d.min() <= self.radius:
                i = int(np.argmin(d))
                n[i] += 1
                c[i] += (np.array([x, y]) - c[i]) / n[i]
                h[i] += [np.cos(th), np.sin(th)]
            else:
                c, h = np.vstack([c, [x, y]]), np.vstack([h, [np.cos(th), np.sin(th)]])
                n = np.append(n, 1)
        return FrequentGoals(c, h, n, self.radius)

    def goals(self, min_visits: int = 2) -> Array:
        """Known goals (k, 3) of the clusters visited at least ``min_visits`` times."""
        keep = self.counts >= min_visits
        th = np.arctan2(self.heading_sums[keep, 1], self.heading_sums[keep, 0])
        return np.column_stack([self.centres[keep], th]).reshape(-1, 3)
