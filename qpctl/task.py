"""Tasks of the prioritised QP: rows A u that should meet a target or stay in an interval.

A task is k rows ``lower <= A u <= upper`` on the command u in R^m; an equality (least-squares)
task has ``lower == upper == b``. The solver (:mod:`qpctl.hqp`) adds one slack per row and
minimises the weighted squared slacks level by level. Builders turn the features of
:mod:`qpctl.features` and distances to obstacles into tasks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .features.corridor import CorridorFeatures, corridor_jacobian
from .features.doorpost import DoorpostFeature, doorpost_jacobian
from .frames import PLANAR_ROWS, ROBOT_JACOBIAN, Mount

Array = NDArray[np.float64]


_sum, _all, _min = np.add.reduce, np.logical_and.reduce, np.minimum.reduce  # (Task's checks)


@dataclass(frozen=True)
class Task:
    """Rows ``lower <= A u <= upper`` with per-row ``weights`` > 0 on their slacks.

    The ``gain`` has already been applied to the bounds by the builders (it is kept for
    diagnostics). Infinite bounds are allowed on one side of a row, not on both.
    """

    name: str
    A: Array
    lower: Array
    upper: Array
    weights: Array = field(default=None)  # type: ignore[assignment]
    gain: float = 1.0

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=float, ndmin=2)
        k = A.shape[0]
        lo = _row_vector(self.lower, k)
        hi = _row_vector(self.upper, k)
        given = self.weights is not None
        w = _row_vector(self.weights, k) if given else np.ones(k)
        # as few passes as possible: tasks are built every control tick, and these checks
        # cost more than the solve of a small level when written one test per property (the
        # ufuncs' reduce directly: the ndarray methods wrap it in Python)
        if not math.isfinite(_sum(A.ravel()) + _sum(w) if given else _sum(A.ravel())):
            raise ValueError(f"task {self.name}: A and the weights must be finite")
        if not _all(lo <= hi):
            raise ValueError(f"task {self.name}: need lower <= upper, no NaN")
        if not (math.isfinite(_sum(lo)) or math.isfinite(_sum(hi)) or _all(np.isfinite(lo) | np.isfinite(hi))):
            raise ValueError(f"task {self.name}: a row needs at least one finite bound")
        if given and k and not _min(w) > 0:
            raise ValueError(f"task {self.name}: weights must be positive and finite")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "weights", w)

    @property
    def rows(self) -> int:
        return self.A.shape[0]

    def violation(self, u: ArrayLike) -> Array:
        """Signed distance of each row's A u from its interval (0 inside): the optimal slack."""
        y = self.A @ np.asarray(u, dtype=float)
        return y - np.clip(y, self.lower, self.upper)


def _row_vector(x: ArrayLike, k: int) -> Array:
    v = np.array(x, dtype=float, ndmin=1)
    if v.shape == (k,):
        return v
    return np.full(k, v.flat[0]) if v.size == 1 else v.reshape(k)


def equality(name: str, A: ArrayLike, b: ArrayLike, weights: ArrayLike | None = None, gain: float = 1.0) -> Task:
    b = np.asarray(b, dtype=float)
    return Task(name, A, b, b, weights, gain)


def interval(name: str, A: ArrayLike, lower: ArrayLike, upper: ArrayLike, weights: ArrayLike | None = None,
             gain: float = 1.0) -> Task:
    return Task(name, A, lower, upper, weights, gain)


def track(name: str, target: ArrayLike, weights: ArrayLike | None = None) -> Task:
    """u = target (the user's v_op, or a planner's v_r), one row per command component."""
    target = np.asarray(target, dtype=float)
    return equality(name, np.eye(target.size), target, weights)


def corridor_task(f: CorridorFeatures, mount: Mount, lam: float, s_star: ArrayLike,
                  twist: Array = ROBOT_JACOBIAN) -> Task:
    """The corridor features as an equality task: J u = -lambda (s - s*), the task of (4.6)
    (``twist``: the robot's map from u to its body twist)."""
    J = corridor_jacobian(f, mount, twist)
    e = f.as_array() - np.asarray(s_star, dtype=float)
    return equality("corridor", J, -lam * e, gain=lam)


def corridor_interval_task(f: CorridorFeatures, mount: Mount, lam: float, lower: ArrayLike, upper: ArrayLike,
                           twist: Array = ROBOT_JACOBIAN) -> Task:
    """The corridor features kept in [lower, upper]: lambda (s- - s) <= J u <= lambda (s+ - s).

    With s_dot = J u this bounds the rate at which a feature approaches a limit by lambda times
    the distance left, so a feature inside its interval never crosses it (in continuous time).
    """
    J = corridor_jacobian(f, mount, twist)
    s = f.as_array()
    return interval("corridor_interval", J, lam * (np.asarray(lower) - s), lam * (np.asarray(upper) - s), gain=lam)


def doorpost_task(f: DoorpostFeature, mount: Mount, lam: float, phi_star: float, rate_row: ArrayLike | None = None,
                  twist: Array = ROBOT_JACOBIAN) -> Task:
    """The doorpost bearing: (phi_dot - phi_dot*) = -lambda (phi_d - phi_d*), one row of (3.23)
    (minus the row of d phi_d*/du of (3.24)-(3.26) when given)."""
    row = doorpost_jacobian(f, mount, twist[PLANAR_ROWS])[0]
    if rate_row is not None:
        row = row - np.ravel(rate_row)
    return equality("doorpost", row[None, :], np.array([-lam * (f.phi_d - phi_star)]), gain=lam)


def distance_constraint(name: str, d: ArrayLike, grad: ArrayLike, d_safe: float, dt: float) -> Task:
    """Stay at least d_safe away one tick ahead: d + dt grad(d) . q_dot(u) >= d_safe.

    ``grad`` holds, per row, the gradient of the distance with respect to u already composed
    with the kinematics (grad(d) . G(x)), so the row is grad . u >= (d_safe - d) / dt.
    """
    d = np.atleast_1d(np.asarray(d, dtype=float))
    G = np.atleast_2d(np.asarray(grad, dtype=float))
    return interval(name, G, (d_safe - d) / dt, np.inf)


def barrier_constraint(name: str, d: ArrayLike, grad: ArrayLike, d_safe: float, gamma: float) -> Task:
    """Control-barrier form: grad(d) . q_dot(u) >= -gamma (d - d_safe)."""
    d = np.atleast_1d(np.asarray(d, dtype=float))
    G = np.atleast_2d(np.asarray(grad, dtype=float))
    return interval(name, G, -gamma * (d - d_safe), np.inf, gain=gamma)


def stack(name: str, tasks: list[Task]) -> Task:
    """Several tasks as one (rows one after another), for a level that weights them together."""
    return Task(name, np.vstack([t.A for t in tasks]), np.concatenate([t.lower for t in tasks]),
                np.concatenate([t.upper for t in tasks]), np.concatenate([t.weights for t in tasks]))
