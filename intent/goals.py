"""Short-term goal prediction (thesis 7.2.2 and 8.5.2): Bayes over known and random goals.

At a prediction instant t the candidates X_G are the known goals (doors, meeting points, learned
frequent goals) and random goals drawn in the sector of figure 7.2 around the joystick direction
phi_t*: radius in [r_min, r_max], angle within +-phi_r. The goal is the argmax of the posterior
(7.1) / (8.7),

    P(X_i | X_t, v_op) = eta P(v_op | X_t, X_i) P(X_i | X_t)                            (7.3), (8.3)

with the prior max(0, 1 - d(X_t, X_i) / D) for a known goal (8.4) and delta for a random one
(8.5), and the likelihood either the direction law (7.4) or exp(-C_U(X_i)) of a cost C_U (8.6),
normalised over the candidates. A new goal is predicted when the held one is reached,
d < d_min, or out of range, d >= d_max (7.2.2); a zero joystick gives no direction and keeps the
previous goal. Between predictions the held goal stays, and its posterior is re-evaluated at the
current state and command over the same candidates: P_g, the confidence of 7.2.3 and of
guideline 5 of 8.5.3, is P(X_g | X_t, v_op) *now*, so a user turning away from the goal lowers
it at once.

Where the printed text fails, the printed form is kept and a corrected one is the default:

* (7.4) prints (1 - |phi_i|) / pi, negative for |phi_i| > 1 rad; the default is
  1 - |phi_i| / pi (:func:`direction_weights_printed` keeps the printed one).
* 7.3.1 sets r_max = 3.5 m > d_max = 3 m: a random goal drawn beyond d_max would be "out of
  range" on the very next tick. The sector is cut at d_max (``cut_sector_at_d_max``); known goals
  are candidates only in [d_min, d_max) for the same reason.
* 7.3.1 sets "eta = 0.5 (see (7.3))", but eta is fixed by the normalisation (it is 1 / P(v_op |
  X_t)) and plays no part in the argmax; it is not a parameter here. The thesis gives no value
  for delta, only "a minimum positive threshold" that gives the known goals priority.
* 7.2.2 predicts anew only when the held goal is reached (d < d_min) or out of range
  (d >= d_max). A goal the chair drives past at more than d_min to the side is neither until it
  lies d_max behind: for seconds the chair is assisted toward a point behind it. The default
  (``drop_passed``) also predicts anew once the held goal is behind the axle line in the
  direction the stick drives (passed), and known goals already passed are not candidates;
  ``drop_passed=False`` keeps the printed rule.
* (7.4)'s triangle is an assumption the real drivers refute: their stick points where the chair
  then goes to within a few degrees. The default likelihood is (7.4) with their fitted shape
  (:class:`FittedDirectionLikelihood`), read through a 0.2 s low-pass filter on the stick
  (``stick_tau``, :mod:`intent.stick_filter`), which a tremor needs and a real driver does not
  notice; :class:`DirectionLikelihood` and ``stick_tau=0`` keep the thesis's.
* Figure 7.2 sets the random goal's third coordinate to phi_r*, an angle relative to the
  joystick; the goal's heading here is its bearing from the chair (the heading of a chair that
  drives straight there).

State is explicit: :func:`predict_goal` is a pure function of the previous :class:`ShortTermGoal`
(and a ``numpy.random.Generator``), and :class:`ShortTermGoalPredictor` is the small object of
the :class:`intent.base.GoalPredictor` protocol that holds the current goal between ticks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import i0e

from qpctl.fformation import FFormation, meeting_point
from qpctl.frames import wrap_angle
from qpctl.robots import Unicycle
from qpctl.robots.joystick import to_box

from .base import FreeSpace, ShortTermGoal, Surroundings
from .stick_filter import StickFilter

Array = NDArray[np.float64]


def _limits() -> tuple[Array, Array]:
    lim = Unicycle().limits  # the wheelchair's full deflections (ARCHITECTURE.md, Conventions)
    return lim.u_min.copy(), lim.u_max.copy()


def _readonly(a: ArrayLike, cols: int) -> Array:
    """(n, cols) read-only; a single row (cols,) and an empty input are accepted."""
    out = np.array(a, dtype=float)
    if out.size == 0:
        out = np.zeros((0, cols))
    elif out.shape == (cols,):
        out = out[None, :]
    if out.ndim != 2 or out.shape[1] != cols:
        raise ValueError(f"expected rows of {cols} values, got shape {np.shape(a)}")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class GoalParams:
    """Parameters of the short-term goal predictor (7.2.2, 7.3.1, 8.5.2).

    r_min, r_max : radii of the random-goal sector [m] (figure 7.2; 7.3.1: 1.5, 3.5).
    phi_r : half-angle of the sector around the joystick direction [rad] (7.3.1: 0.18).
    d_min, d_max : a goal nearer than d_min is reached, one at d_max or farther is out of
        range; both trigger a new prediction [m] (7.2.2; 7.3.1: 0.5, 3).
    D : the short-term interval (0, D] of the known goals' prior (8.4) [m] (7.3.1's prior
        max(0, 1 - d / 3): D = 3).
    delta : prior of a random goal (8.5). The thesis gives no value; 0.1 lets a known goal 30
        degrees off the stick beat a random goal dead ahead up to 88 % of D (2.6 m) under
        (7.4), since (1 - 30/180)(1 - d/D) > 0.1 there.
    n_random : random goals per prediction (7.2.2 draws one, 8.5.2 "x").
    known_goals : (k, 3) goals always known (doors of a map, learned goals).
    draws : candidate points drawn per random goal; the first free ones are kept.
    deadband : joystick deflection (fraction of full) below which there is no direction. The
        WHILL stick reads exactly 0 at rest, and with its 0.01 resolution a direction below 0.05
        would be quantised by more than 6 degrees (intent.joystick_data).
    u_min, u_max : the commands of full reverse / right and full forward / left deflection,
        to read the stick back from v_op (the inverse of ``qpctl.robots.joystick.to_box``).
    cut_sector_at_d_max : draw random goals below d_max only (module docstring).
    drop_passed : predict anew when the held goal has been passed, and leave passed known goals
        out (module docstring); False: the printed rule of 7.2.2.
    stick_tau : time constant [s] of the low-pass filter on v_op before its direction is read
        (:mod:`intent.stick_filter`, by the time stamps of ``Surroundings.t``); 0: none, the
        thesis's instantaneous phi_t*. 0.2 s costs the real WHILL drivers nothing measurable
        (while they turn, 0.955 of instants within 30 degrees of where the chair goes over 2 s
        unfiltered, 0.954 filtered) and takes a 5 Hz tremor's swing to 0.16.
    """

    r_min: float = 1.5
    r_max: float = 3.5
    phi_r: float = 0.18
    d_min: float = 0.5
    d_max: float = 3.0
    D: float = 3.0
    delta: float = 0.1
    n_random: int = 1
    known_goals: Array = field(default_factory=lambda: np.zeros((0, 3)))
    draws: int = 32
    deadband: float = 0.05
    u_min: Array = field(default_factory=lambda: _limits()[0])
    u_max: Array = field(default_factory=lambda: _limits()[1])
    cut_sector_at_d_max: bool = True
    drop_passed: bool = True
    stick_tau: float = 0.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "known_goals", _readonly(self.known_goals, 3))
        object.__setattr__(self, "u_min", _readonly(self.u_min, 2)[0])
        object.__setattr__(self, "u_max", _readonly(self.u_max, 2)[0])
        nums = [self.r_min, self.r_max, self.phi_r, self.d_min, self.d_max, self.D, self.delta, self.deadband,
                self.stick_tau]
        if not np.all(np.isfinite(nums)) or not np.all(np.isfinite(self.known_goals)):
            raise ValueError("goal params: every value must be finite")
        if not (0 < self.r_min < self.r_max and 0 < self.d_min < self.d_max and self.D > 0):
            raise ValueError("goal params: need 0 < r_min < r_max, 0 < d_min < d_max and D > 0")
        if not (0 < self.phi_r <= np.pi and self.delta > 0 and 0 <= self.deadband < 1 and self.stick_tau >= 0):
            raise ValueError("goal params: need 0 < phi_r <= pi, delta > 0, 0 <= deadband < 1 and stick_tau >= 0")
        if self.n_random < 0 or self.draws < 1:
            raise ValueError("goal params: n_random must be >= 0 and draws >= 1")
        if not (np.all(self.u_max > 0) and np.all(self.u_min < 0)):
            raise ValueError("goal params: u_min < 0 < u_max in both components")
        if self.cut_sector_at_d_max and not self.r_min < self.d_max:
            raise ValueError("goal params: the sector cut at d_max needs r_min < d_max")

    @property
    def sector_radii(self) -> tuple[float, float]:
        """[r_min, r_hi): the radii random goals are drawn in."""
        hi = min(self.r_max, self.d_max) if self.cut_sector_at_d_max else self.r_max
        return self.r_min, hi


# --- the joystick direction phi_t* (7.2.1) ---------------------------------------------------


@dataclass(frozen=True)
class Joystick:
    """The user's input at one instant: the chair's ``state`` (x, y, theta), the deflection
    ``axes`` (forward, turn) in [-1, 1]^2, and the direction phi_t* it points to in the world.

    phi_t* = theta + atan2(a_turn, |a_fwd|), plus pi when reversing: for a forward push it is
    the stick's own angle (7.2.1, figure 7.2); a reversing chair that turns left (omega > 0)
    swings its rear to the left, so the backward direction bends the same way as omega. Turning
    on the spot points at +-90 degrees.
    """

    state: Array
    axes: Array
    direction: float

    @property
    def deflection(self) -> float:
        """|a| in [0, sqrt(2)]: how far the stick is pushed."""
        return float(np.hypot(*self.axes))


def stick_from_command(v_op: ArrayLike, u_min: Array, u_max: Array) -> Array:
    """The deflection (forward, turn) that ``to_box`` maps to ``v_op``."""
    u = np.asarray(v_op, dtype=float).reshape(2)
    return np.where(u >= 0.0, u / u_max, -u / u_min)


def stick_released(v_op: ArrayLike, u_min: Array, u_max: Array, deadband: float) -> bool:
    """Whether the stick that gives ``v_op`` is within the deadband (no direction)."""
    return bool(np.hypot(*stick_from_command(v_op, u_min, u_max)) <= deadband)


def command_from_stick(axes: ArrayLike, u_min: Array, u_max: Array) -> Array:
    """v_op of a deflection: ``qpctl.robots.joystick.to_box``."""
    return to_box(np.asarray(axes, dtype=float).reshape(2), u_min, u_max)


def joystick(state: ArrayLike, axes: ArrayLike, deadband: float) -> Joystick | None:
    """The :class:`Joystick` of a deflection, or None below ``deadband`` (no direction)."""
    s = np.asarray(state, dtype=float).reshape(3)
    a = np.asarray(axes, dtype=float).reshape(2)
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(a))):
        raise ValueError("goal prediction: state and joystick must be finite")
    if np.hypot(*a) <= deadband:
        return None
    return Joystick(state=s, axes=a, direction=float(wrap_angle(s[2] + stick_direction(a))))


def stick_direction(axes: ArrayLike) -> Array:
    """The direction a deflection (..., 2) (forward, turn) points to, relative to the heading
    (the rule of :class:`Joystick`): atan2(turn, |forward|), plus pi when reversing."""
    a = np.asarray(axes, dtype=float)
    bend = np.arctan2(a[..., 1], np.abs(a[..., 0]))
    return wrap_angle(bend + np.where(a[..., 0] < 0, np.pi, 0.0))


def axes_toward(relative: float, deflection: float) -> Array:
    """The deflection of magnitude ``deflection`` whose direction is ``relative`` to the
    heading (the inverse of :func:`joystick`): forward half-plane as the stick's angle,
    backward half-plane by the reversing rule."""
    c, s = np.cos(relative), np.sin(relative)
    return deflection * np.array([c, s if c >= 0 else -s])


def bearings(state: Array, candidates: Array) -> Array:
    """World bearing of each candidate (n, 3) from the chair's position."""
    d = np.asarray(candidates, dtype=float)[:, :2] - state[:2]
    return np.arctan2(d[:, 1], d[:, 0])


def distances(state: Array, candidates: Array) -> Array:
    return np.hypot(*(np.asarray(candidates, dtype=float)[:, :2] - state[:2]).T)


def angles_to_joystick(joy: Joystick, candidates: Array) -> Array:
    """phi_i*: the angle between the joystick direction and each candidate (7.4), in (-pi, pi]."""
    return wrap_angle(bearings(joy.state, candidates) - joy.direction)


# --- likelihoods: (7.4) and (8.6) -----------------------------------------------------------


class Likelihood(Protocol):
    def __call__(self, joy: Joystick, candidates: Array) -> Array:
        """P(v_op | X_t, X_i) for each candidate (n, 3), non-negative, normalised over them."""
        ...


def direction_weights(phi: ArrayLike) -> Array:
    """(7.4) corrected: 1 - |phi| / pi, in [0, 1] for phi in [-pi, pi]."""
    return 1.0 - np.abs(np.asarray(phi, dtype=float)) / np.pi


def direction_weights_printed(phi: ArrayLike) -> Array:
    """(7.4) as printed: (1 - |phi|) / pi, negative for |phi| > 1 rad (not a probability)."""
    return (1.0 - np.abs(np.asarray(phi, dtype=float))) / np.pi


def _normalised(w: Array) -> Array:
    s = float(np.sum(w))
    return w / s if s > 0 and np.isfinite(s) else np.zeros_like(w)


@dataclass(frozen=True)
class DirectionLikelihood:
    """(7.4): P(phi_t* | X_t, X_i) proportional to 1 - |phi_i*| / pi, normalised over X_G."""

    def __call__(self, joy: Joystick, candidates: Array) -> Array:
        return _normalised(direction_weights(angles_to_joystick(joy, candidates)))


@dataclass(frozen=True)
class FittedDirectionLikelihood:
    """(7.4) with the shape the real drivers show instead of the triangle: P(phi_t* | X_t, X_i)
    proportional to the von Mises + uniform mixture

        (1 - w) exp(kappa (cos phi_i* - 1)) / (2 pi I0e(kappa)) + w / (2 pi),

    normalised over X_G. The defaults are fitted to the WHILL drivers of
    ../shared/data/wheelchair_joystick while they turn (``scripts/fit_joystick.py``, its
    ``likelihood.turning.von_mises_uniform``: the direction travelled over the next 2 s against
    the stick's): held out one driver at a time, -0.18 nats per instant against the triangle's
    -1.22. A driver's stick points where the chair then goes to within a few degrees (the
    uniform share w is the rest), so a goal 40 degrees off the stick is 0.022 times as likely as
    one dead ahead, where the triangle still gives it 0.78."""

    kappa: float = 16.942
    uniform: float = 0.0259

    def __post_init__(self) -> None:
        if not (np.isfinite(self.kappa) and self.kappa > 0 and 0.0 <= self.uniform <= 1.0):
            raise ValueError("fitted likelihood: kappa > 0 and the uniform weight in [0, 1]")

    def __call__(self, joy: Joystick, candidates: Array) -> Array:
        phi = angles_to_joystick(joy, candidates)
        vm = np.exp(self.kappa * (np.cos(phi) - 1.0)) / (2.0 * np.pi * i0e(self.kappa))
        return _normalised((1.0 - self.uniform) * vm + self.uniform / (2.0 * np.pi))


@dataclass(frozen=True)
class CostLikelihood:
    """(8.6): P(v_op | X_t, X_i) proportional to exp(-C_U(X_i)), normalised over X_G.

    ``cost(joy, candidates) -> (n,)`` is the short-term-goal driven user teleoperation model of
    8.5.2 (for instance :class:`intent.irl.LinearCost`, C_U = theta^T f)."""

    cost: Callable[[Joystick, Array], Array]

    def __call__(self, joy: Joystick, candidates: Array) -> Array:
        c = np.asarray(self.cost(joy, candidates), dtype=float)
        if c.size == 0:
            return c
        if not np.all(np.isfinite(c)):
            raise ValueError("goal prediction: the cost C_U must be finite")
        return _normalised(np.exp(-(c - c.min())))


# --- priors (8.4), (8.5) and the posterior (7.3), (8.3) --------------------------------------


def prior(params: GoalParams, state: Array, candidates: Array, known: NDArray[np.bool_]) -> Array:
    """P(X_i | X_t): max(0, 1 - d / D) for known goals (8.4), delta for random ones (8.5)."""
    d = distances(state, candidates)
    return np.where(known, np.maximum(0.0, 1.0 - d / params.D), params.delta)


def posterior(
    params: GoalParams, joy: Joystick, candidates: Array, known: NDArray[np.bool_], likelihood: Likelihood
) -> Array:
    """P(X_i | X_t, v_op) of (7.3) / (8.3) over the candidates; all zeros when no candidate has
    a positive product (then there is nothing to choose)."""
    if candidates.shape[0] == 0:
        return np.zeros(0)
    return _normalised(likelihood(joy, candidates) * prior(params, joy.state, candidates, known))


# --- random goals in the sector of figure 7.2 -----------------------------------------------


def random_goals(
    params: GoalParams, joy: Joystick, rng: np.random.Generator, free: FreeSpace | None
) -> Array:
    """Up to ``n_random`` random goals (n, 3) in the sector around phi_t*, uniform over its
    area, kept only where the chair can be (``free``): the first free ones of ``draws`` points
    per goal, all drawn at once, so the same generator state gives the same goals whatever the
    surroundings."""
    n = params.n_random
    if n == 0:
        return np.zeros((0, 3))
    lo, hi = params.sector_radii
    m = n * params.draws
    r = np.sqrt(rng.uniform(lo * lo, hi * hi, m))
    a = wrap_angle(joy.direction + rng.uniform(-params.phi_r, params.phi_r, m))
    poses = np.column_stack([joy.state[0] + r * np.cos(a), joy.state[1] + r * np.sin(a), a])
    if free is None:
        return poses[:n]
    kept = []  # test block by block: the free-space test is the costly part, most draws are free
    for k in range(0, m, max(n, 8)):
        block = poses[k : k + max(n, 8)]
        kept.extend(block[np.asarray(free(joy.state, block), dtype=bool)])
        if len(kept) >= n:
            break
    return np.array(kept[:n], dtype=float).reshape(-1, 3)


def meeting_goals(formations: Iterable[FFormation], robot_pose: ArrayLike, clearance: float = 0.0) -> Array:
    """Known goals (k, 3) from F-formations: the meeting point of each (6.3, 7.3.1)."""
    poses = [meeting_point(f, robot_pose=robot_pose, clearance=clearance).pose for f in formations]
    return np.array(poses, dtype=float).reshape(-1, 3)


# --- one prediction --------------------------------------------------------------------------


def _no_candidate(state: Array, event: str) -> ShortTermGoal:
    return ShortTermGoal(
        pose=state.copy(), posterior=np.ones(1), confidence=0.0, candidates=state[None, :].copy(),
        index=-1, known=np.zeros(1, dtype=bool), event=event,
    )


def _choose(params, joy, candidates, known, likelihood, event) -> ShortTermGoal | None:
    p = posterior(params, joy, candidates, known, likelihood)
    if p.size == 0 or not p.sum() > 0:
        return None
    i = int(np.argmax(p))  # known goals come first: a tie goes to the known goal
    return ShortTermGoal(
        pose=candidates[i].copy(), posterior=p, confidence=float(p[i]), candidates=candidates,
        index=i, known=known, event=event,
    )


def passed(state: Array, goals: Array, forward: float) -> NDArray[np.bool_]:
    """Which goals (n, 3) lie behind the axle line in the direction the stick drives (ahead
    when it reverses); none while the stick has no forward component (turning on the spot)."""
    ahead = np.cos(bearings(state, goals) - state[2])
    return np.sign(forward) * ahead < 0.0


def needs_new_goal(params: GoalParams, state: ArrayLike, goal: ShortTermGoal | None,
                   forward: float | None = None) -> bool:
    """7.2.2: predict anew when there is no goal, when it is reached (d < d_min) or when it is
    out of range (d >= d_max); with ``params.drop_passed`` and the stick's ``forward``
    deflection given, also when it has been passed (module docstring)."""
    if goal is None or goal.index < 0:
        return True
    s = np.asarray(state, dtype=float)
    d = float(distances(s, goal.pose[None, :])[0])
    if d < params.d_min or d >= params.d_max:
        return True
    return bool(params.drop_passed and forward is not None and passed(s, goal.pose[None, :], forward)[0])


def _known_candidates(params: GoalParams, joy: Joystick, surroundings: Surroundings) -> Array:
    known = np.vstack([params.known_goals, _readonly(surroundings.known_goals, 3)])
    d = distances(joy.state, known)
    keep = (d >= params.d_min) & (d < params.d_max)
    if params.drop_passed:
        keep &= ~passed(joy.state, known, joy.axes[0])
    return known[keep]


def predict_goal(
    params: GoalParams,
    state: ArrayLike,
    v_op: ArrayLike,
    surroundings: Surroundings,
    previous: ShortTermGoal | None,
    rng: np.random.Generator,
    likelihood: Likelihood = FittedDirectionLikelihood(),
) -> ShortTermGoal:
    """The short-term goal at this instant (7.1) / (8.7), given the one held before.

    A zero joystick (below the deadband) keeps ``previous`` (event ``"zero_joystick"``); a held
    goal in range is kept, its posterior re-evaluated (``"kept"``); otherwise the candidates are
    drawn anew (``"predicted"``). With no candidate of positive posterior the goal is the chair's
    own pose with P_g = 0 (``"no_candidate"``): no confidence, so no assistance toward it.
    """
    s = np.asarray(state, dtype=float).reshape(3)
    joy = joystick(s, stick_from_command(v_op, params.u_min, params.u_max), params.deadband)
    if joy is None:
        if previous is None:
            return _no_candidate(s, "zero_joystick")
        return replace(previous, event="zero_joystick")
    if not needs_new_goal(params, s, previous, joy.axes[0]):
        kept = _choose(params, joy, previous.candidates, previous.known, likelihood, "kept")
        if kept is not None:
            i = previous.index
            return replace(kept, pose=previous.pose, index=i, confidence=float(kept.posterior[i]))
    known = _known_candidates(params, joy, surroundings)
    rand = random_goals(params, joy, rng, surroundings.free)
    candidates = np.vstack([known, rand])
    is_known = np.arange(candidates.shape[0]) < known.shape[0]
    chosen = _choose(params, joy, candidates, is_known, likelihood, "predicted")
    return chosen if chosen is not None else _no_candidate(s, "no_candidate")


class ShortTermGoalPredictor:
    """The :class:`intent.base.GoalPredictor` of 7.2.2 / 8.5.2: holds the current goal between
    ticks, draws random goals from the generator it was given, and reads the stick through the
    low-pass filter of ``params.stick_tau`` (a stick released into the deadband resets it)."""

    def __init__(self, params: GoalParams, rng: np.random.Generator,
                 likelihood: Likelihood = FittedDirectionLikelihood()) -> None:
        self.params, self.rng, self.likelihood = params, rng, likelihood
        self.stick = StickFilter(params.stick_tau)
        self.current: ShortTermGoal | None = None

    def predict(self, state: ArrayLike, v_op: ArrayLike, surroundings: Surroundings | None = None) -> ShortTermGoal:
        around = Surroundings() if surroundings is None else surroundings
        self.current = predict_goal(
            self.params, state, self.filtered(around.t, v_op), around, self.current, self.rng, self.likelihood,
        )
        return self.current

    def filtered(self, t: float, v_op: ArrayLike) -> Array:
        """v_op through the stick filter; within the deadband it passes as it is (no direction)."""
        p = self.params
        u = np.asarray(v_op, dtype=float).reshape(2)
        if not np.all(np.isfinite(u)) or stick_released(u, p.u_min, p.u_max, p.deadband):
            self.stick.reset()
            return u
        return self.stick(t, u)

    def reset(self) -> None:
        self.current = None
        self.stick.reset()
