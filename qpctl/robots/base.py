"""What the controller needs of a robot, and level 0: the commands reachable in one tick.

Level 0 is the hard level of the QP form (ARCHITECTURE.md, "The QP form"): a box lo <= u <= hi
(velocity bounds, rate bounds around u_prev, and whatever a robot turns into velocity bounds:
joint and steering limits, curvature) plus optional coupled rows G u <= h (wheel speeds). It
is never empty; when the bounds a robot wants cannot be reached from u_prev within one tick
of the rate limits, :func:`box_level0` and :func:`with_rows` say exactly which point is taken.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import quadprog
from numpy.typing import ArrayLike, NDArray

from ..frames import PLANAR_ROWS
from .limits import Limits

Array = NDArray[np.float64]

# gaps this small between the ends of an interval are rounding, not emptiness: the braking
# bounds of one tick meet the rate box of the next exactly, up to a few ulps
TOUCH = 1e-12
# tie-break weight in the nearest-points problem of with_rows (only makes its answer unique)
TIE_BREAK = 1e-9
_NO_ROWS = np.zeros(0)


@dataclass(frozen=True)
class Level0:
    """lo <= u <= hi and G u <= h (G is k x m, possibly k = 0): never empty.

    ``fallback`` says that the bounds the robot asked for could not be reached from u_prev in
    one tick, so the set is the fallback of :func:`box_level0` / :func:`with_rows`.
    """

    lo: Array
    hi: Array
    G: Array = field(default=None)  # type: ignore[assignment]
    h: Array = field(default=None)  # type: ignore[assignment]
    fallback: bool = False

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.lo, dtype=float), np.asarray(self.hi, dtype=float)
        G = np.zeros((0, lo.size)) if self.G is None else np.asarray(self.G, dtype=float).reshape(-1, lo.size)
        h = np.zeros(0) if self.h is None else np.asarray(self.h, dtype=float).reshape(-1)
        if lo.shape != hi.shape or G.shape[0] != h.size:
            raise ValueError("level 0: lo, hi must match, G must be k x m and h of size k")
        if not np.all(lo <= hi):
            raise ValueError("level 0: lo must not exceed hi")
        for name, value in (("lo", lo), ("hi", hi), ("G", G), ("h", h)):
            object.__setattr__(self, name, value)

    @classmethod
    def box(cls, lo: Array, hi: Array, fallback: bool = False) -> Level0:
        """lo <= u <= hi, from float arrays with lo <= hi that the caller built (no checks:
        this runs every tick, and the rate and velocity boxes it comes from are checked once)."""
        out = object.__new__(cls)
        for name, value in (("lo", lo), ("hi", hi), ("G", _NO_ROWS.reshape(0, lo.size)), ("h", _NO_ROWS),
                            ("fallback", fallback)):
            object.__setattr__(out, name, value)
        return out

    @property
    def m(self) -> int:
        return self.lo.size

    @property
    def coupled(self) -> tuple[Array, Array] | None:
        """(G, h) for :func:`qpctl.hqp.solve_hqp`'s ``coupled``, or None without rows."""
        return (self.G, self.h) if self.h.size else None

    def contains(self, u: ArrayLike, tol: float = 1e-9) -> bool:
        u = np.asarray(u, dtype=float)
        in_box = bool(np.all(u >= self.lo - tol) and np.all(u <= self.hi + tol))
        return in_box and bool(np.all(self.G @ u <= self.h + tol))

    def nearest(self, target: ArrayLike) -> Array:
        """The point of level 0 nearest ``target`` (Euclidean): a clip without rows, else a QP."""
        target = np.asarray(target, dtype=float)
        u = np.minimum(np.maximum(target, self.lo), self.hi)  # (np.clip: microseconds more)
        if not self.h.size or np.all(self.G @ u <= self.h):
            return u
        return _project(target, self.lo, self.hi, self.G, self.h)


@runtime_checkable
class RobotModel(Protocol):
    """A robot as the shared controller sees it (thesis 1.1, 3.1 for the unicycle).

    ``state`` is the robot's configuration (a base's pose (x, y, theta), the bicycle's
    (x, y, theta, delta), an arm's joint angles); ``u`` the command in R^m.
    """

    name: str
    limits: Limits  # the velocity box and the rate bound du_max of every component
    # which components are translations (the (7.9) assistance alpha_v applies to them, the
    # (7.8) alpha_omega to the others)
    translational: tuple[bool, ...]
    # level 0 depends on the state (joint or steering positions): the controller then needs
    # ``Observation.state`` every tick
    needs_state: bool

    @property
    def m(self) -> int:
        """Control dimension."""
        ...

    @property
    def state_size(self) -> int:
        """The size of ``state``."""
        ...

    @property
    def body(self) -> object:
        """The shape used for clearances: a Footprint for a base, link capsules for an arm."""
        ...

    def level0(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Level0:
        """The commands allowed this tick (never empty)."""
        ...

    def decelerate(self, state: ArrayLike, u_prev: ArrayLike, dt: float) -> Array:
        """The safe command: the point of level 0 nearest rest."""
        ...

    def twist(self, state: ArrayLike) -> Array:
        """6 x m map from u to the twist (vx, vy, vz, wx, wy, wz) of the body (a base's robot
        frame, an arm's end effector)."""
        ...

    def integrate(self, state: ArrayLike, u: ArrayLike, dt: float) -> Array:
        """The state after u is held for dt (exact, or accurate as documented)."""
        ...

    def joystick(self, state: ArrayLike, axes: ArrayLike) -> Array:
        """The map D of thesis 8.5.1: two joystick axes (forward, turn) in [-1, 1]^2 to a
        command inside the velocity bounds, zero at zero axes."""
        ...


def box_level0(u_prev: Array, step: Array, *tiers: tuple[Array, Array]) -> Level0:
    """Level 0 of a box-only robot: the rate box R = [u_prev - step, u_prev + step]
    intersected with each tier of bounds [lo_i, hi_i] in turn (most important first).

    The rule when a tier does not meet the set so far, component by component: that
    component collapses to the point of the set nearest the tier (its end on the tier's
    side), i.e. it moves from u_prev toward the tier as fast as the rate limit allows, and the
    later tiers are then ignored for it. With the velocity box as the only tier this is
    exactly :meth:`qpctl.robots.Limits.level0_box`. A robot whose own bounds always contain
    rest, used at a fixed dt, never reaches the fallback from a command of the previous level 0
    (the braking bounds of :mod:`qpctl.robots.braking` are built so).
    """
    lo, hi = u_prev - step, u_prev + step
    if len(tiers) == 1:  # the usual tick of a box robot: one tier, within reach
        new_lo, new_hi = np.maximum(lo, tiers[0][0]), np.minimum(hi, tiers[0][1])
        # (in Python: numpy's .all() costs more on m values; NaN fails >= 0 as it fails <=)
        if all(d >= 0 for d in (new_hi - new_lo).tolist()):
            return Level0.box(new_lo, new_hi)
    fallback = False
    done = np.zeros(lo.size, dtype=bool)  # components already collapsed
    for t_lo, t_hi in tiers:
        new_lo, new_hi = np.maximum(lo, t_lo), np.minimum(hi, t_hi)
        gap = new_lo - new_hi
        if not done.any() and (gap <= 0).all():  # the usual tick: the tier is within reach
            lo, hi = new_lo, new_hi
            continue
        empty = (gap > 0) & ~done
        touch = empty & (gap <= TOUCH)  # rounding: the ends meet
        real = empty & ~touch
        fallback = fallback or bool(real.any())
        # the set's end on the tier's side: hi when the tier lies above, lo when below
        point = np.where(t_lo > hi, hi, lo)
        lo = np.where(done, lo, np.where(empty, point, new_lo))
        hi = np.where(done, hi, np.where(empty, point, new_hi))
        done = done | real
    return Level0.box(lo, hi, fallback)


def with_rows(box: Level0, v_lo: Array, v_hi: Array, G: Array, h: Array, u_prev: Array, step: Array) -> Level0:
    """Level 0 of a robot with coupled rows G u <= h besides the box ``box`` of
    :func:`box_level0` (whose tiers were the velocity bounds [v_lo, v_hi]).

    When the box meets the rows, level 0 is the box and the rows (h raised to G p at the point
    p found, by rounding only, so that p provably lies in it). Otherwise it is the point x of
    the rate box R nearest the velocity set V = {v_lo <= y <= v_hi, G y <= h} (the x of
    min |x - y|^2 + TIE_BREAK (|x - u_prev|^2 + |y - u_prev|^2) over x in R, y in V: the
    step toward V that a rate-limited command can make), with h raised to G x so that the
    rows hold there: a box collapsed to x. Without rows this is box_level0's rule.
    """
    if not h.size:
        return box
    if not box.fallback:
        for cand in (np.clip(u_prev, box.lo, box.hi), np.clip(0.0, box.lo, box.hi)):
            if np.all(G @ cand <= h):
                return Level0(box.lo, box.hi, G, h)
        try:
            p = np.clip(_project(u_prev, box.lo, box.hi, G, h), box.lo, box.hi)
        except ValueError:
            p = None
        if p is not None and np.all(G @ p <= h + TOUCH):
            return Level0(box.lo, box.hi, G, np.maximum(h, G @ p))
    x = np.clip(_nearest_points(u_prev - step, u_prev + step, v_lo, v_hi, G, h, u_prev), u_prev - step, u_prev + step)
    return Level0(x, x, G, np.maximum(h, G @ x), fallback=True)


def _project(target: Array, lo: Array, hi: Array, G: Array, h: Array) -> Array:
    """argmin |u - target|^2 over lo <= u <= hi, G u <= h; components with lo == hi are
    substituted (a pinned component as two opposite rows is degenerate for quadprog).
    Raises ValueError when the set is empty."""
    free = hi > lo
    u = lo.copy()
    if not free.any():
        if np.all(G @ u <= h + TOUCH):
            return u
        raise ValueError("empty")
    Gf, hf = G[:, free], h - G[:, ~free] @ lo[~free]
    n = int(free.sum())
    C = np.vstack([-Gf, np.eye(n), -np.eye(n)])  # quadprog: C^T x >= b, here C x >= b row-wise
    b = np.concatenate([-hf, lo[free], -hi[free]])
    u[free] = quadprog.solve_qp(np.eye(n), target[free], C.T, b)[0]
    return u


def _nearest_points(r_lo, r_hi, v_lo, v_hi, G, h, u_prev) -> Array:
    """x of min |x - y|^2 + TIE_BREAK (|x - u_prev|^2 + |y - u_prev|^2), x in [r_lo, r_hi],
    y in {v_lo <= y <= v_hi, G y <= h} (quadprog over z = (x, y))."""
    m = u_prev.size
    eye = np.eye(m)
    P = np.block([[(1 + TIE_BREAK) * eye, -eye], [-eye, (1 + TIE_BREAK) * eye]])
    q = TIE_BREAK * np.concatenate([u_prev, u_prev])
    zero_G = np.zeros_like(G)
    Z = np.zeros((m, m))
    C = np.vstack([np.hstack([eye, Z]), np.hstack([-eye, Z]), np.hstack([Z, eye]), np.hstack([Z, -eye]),
                   np.hstack([zero_G, -G])])
    b = np.concatenate([r_lo, -r_hi, v_lo, -v_hi, -h])
    return quadprog.solve_qp(P, q, C.T, b)[0][:m]


def check_rest_allowed(name: str, u_min: Array, u_max: Array) -> None:
    """Every model's velocity bounds must contain rest: decelerating is always possible and
    the braking bounds are invariant only then."""
    if not (np.all(u_min <= 0.0) and np.all(u_max >= 0.0)):
        raise ValueError(f"{name}: the velocity bounds must contain 0 (rest)")



def planar_twist(robot: RobotModel, state: ArrayLike | None) -> Array:
    """3 x m: u -> the planar body twist (vx, vy, omega) in the robot frame, the rows of
    :meth:`RobotModel.twist` that clearances and feature Jacobians of a base use."""
    return robot.twist(state)[PLANAR_ROWS]
