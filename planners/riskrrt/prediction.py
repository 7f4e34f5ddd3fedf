"""People's motion over the planning horizon as Gaussian positions per time step (thesis 5.3.3,
Algorithm 1: "predict moving obstacles and humans at time t ... t + Nt").

Tracked people (``People``: position, velocity, their covariances, body radius, group membership)
are predicted on the time grid t_k = k dt, k = 0 .. n, as a ``Prediction``: means (n+1, P, 2),
covariances (n+1, P, 2, 2), velocities and headings (for the personal spaces) and the O-space
centres of the groups. ``Prediction.at`` interpolates linearly to any times in [0, t_n] (a convex
combination of covariances is one).

Constant velocity (``predict_constant_velocity``): the Kalman prediction of the constant-velocity
model driven by white-noise acceleration of spectral density q (Bar-Shalom, Li and Kirubarajan,
"Estimation with Applications to Tracking and Navigation", 2001, 6.2.2):

    mean(t) = p0 + v0 t,    Sigma(t) = Sigma_p + t^2 Sigma_v + (q t^3 / 3) I,            (CV)

for position and velocity estimates taken as uncorrelated (a tracker's marginals). Every term is
positive semi-definite and non-decreasing in t, so Sigma(t') - Sigma(t) is PSD for t' > t: the
uncertainty only grows. The reference implementation (peers.md) extrapolates at constant velocity
without any growth.

Social force (``predict_social_force``): the means follow ``social_force.simulate``, which turns
people away from walls and from each other ([HM95]); their covariances grow by the same law (CV),
the uncertainty of a person whose intent (the desired velocity) is the measured velocity.
Groups move with their members: an O-space centre is displaced by the mean displacement of its
members.

No prediction (``predict_frozen``, the baseline that plans on the present instant): everyone stays
where they are now, with their present position covariance Sigma_p, their measured velocity and
heading (so that each personal space keeps the shape it has now) and their groups' O-spaces.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.social_costs.scene import SocialScene
from qpctl.fformation import BODY_RADIUS, FFormation

from .social_force import SocialForce, simulate

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

_HEADING_SPEED = 0.05  # m/s: a person slower than this keeps their previous heading


def _frozen(a, shape_tail: tuple[int, ...], dtype=float) -> NDArray:
    out = np.array(a, dtype=dtype).reshape((-1,) + shape_tail)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class People:
    """Tracked people at t = 0: ``positions`` (P, 2), ``velocities`` (P, 2), body ``headings`` (P,),
    body ``radii`` (P,), ``position_cov`` and ``velocity_cov`` (P, 2, 2), ``member_of`` (P,) the
    index into ``groups`` of each person's F-formation (-1 for individuals). Build with
    :func:`tracked_people` or :func:`people_from_scene`."""

    positions: Array
    velocities: Array
    headings: Array
    radii: Array
    position_cov: Array
    velocity_cov: Array
    member_of: IntArray
    groups: tuple[FFormation, ...] = ()

    def __post_init__(self) -> None:
        n = np.asarray(self.positions).reshape(-1, 2).shape[0]
        for name, tail, dtype in (("positions", (2,), float), ("velocities", (2,), float), ("headings", (), float),
                                  ("radii", (), float), ("position_cov", (2, 2), float),
                                  ("velocity_cov", (2, 2), float), ("member_of", (), np.int64)):
            value = _frozen(getattr(self, name), tail, dtype)
            if value.shape[0] != n:
                raise ValueError(f"people: {name} has {value.shape[0]} rows for {n} people")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"people: {name} must be finite")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "groups", tuple(self.groups))
        if np.any(self.radii < 0) or np.any(self.member_of >= len(self.groups)) or np.any(self.member_of < -1):
            raise ValueError("people: radii must be >= 0 and member_of in [-1, number of groups)")

    @property
    def count(self) -> int:
        return int(self.positions.shape[0])


def tracked_people(poses: ArrayLike, velocities: ArrayLike | None = None, *, radius: float = BODY_RADIUS,
                   position_sigma: float = 0.1, velocity_sigma: float = 0.2,
                   member_of: ArrayLike | None = None, groups: tuple[FFormation, ...] = ()) -> People:
    """People at ``poses`` (P, 3) ``[x, y, theta]`` with ``velocities`` (P, 2) (default zero),
    isotropic position and velocity standard deviations [m, m/s], a common body ``radius``
    (default the 0.25 m disc of ``qpctl.fformation``) and optional group membership."""
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    n = q.shape[0]
    v = np.zeros((n, 2)) if velocities is None else np.asarray(velocities, dtype=float).reshape(-1, 2)
    if not (position_sigma >= 0 and velocity_sigma >= 0):
        raise ValueError("people: standard deviations must be >= 0")
    eye = np.broadcast_to(np.eye(2), (n, 2, 2))
    return People(positions=q[:, :2], velocities=v, headings=q[:, 2], radii=np.full(n, float(radius)),
                  position_cov=position_sigma**2 * eye, velocity_cov=velocity_sigma**2 * eye,
                  member_of=np.full(n, -1) if member_of is None else np.asarray(member_of), groups=groups)


def people_from_scene(scene: SocialScene, *, radius: float = BODY_RADIUS, position_sigma: float = 0.1,
                      velocity_sigma: float = 0.2) -> People:
    """The people and groups of a ``planners.social_costs.SocialScene`` as tracked people."""
    return tracked_people(scene.poses, scene.velocities, radius=radius, position_sigma=position_sigma,
                          velocity_sigma=velocity_sigma, member_of=scene.member_of, groups=scene.groups)


@dataclass(frozen=True)
class ConstantVelocity:
    """The white-noise-acceleration constant-velocity model (CV): ``acceleration_psd`` q [m^2/s^3]."""

    acceleration_psd: float = 0.05

    def __post_init__(self) -> None:
        if not self.acceleration_psd >= 0:
            raise ValueError("constant velocity: acceleration_psd must be >= 0")


@dataclass(frozen=True)
class PredictedAt:
    """A prediction at N query times: ``means`` (N, P, 2), ``covariances`` (N, P, 2, 2),
    ``velocities`` (N, P, 2), ``headings`` (N, P), ``group_centres`` (N, G, 2); ``radii`` (P,) and
    ``groups`` as in the prediction."""

    means: Array
    covariances: Array
    velocities: Array
    headings: Array
    group_centres: Array
    radii: Array
    groups: tuple[FFormation, ...]

    @property
    def speeds(self) -> Array:
        return np.linalg.norm(self.velocities, axis=-1)

    @property
    def poses(self) -> Array:
        """(N, P, 3) ``[x, y, heading]``."""
        return np.concatenate([self.means, self.headings[..., None]], axis=-1)


@dataclass(frozen=True)
class Prediction:
    """People predicted on ``times`` (n+1,) = k dt: ``means`` (n+1, P, 2), ``covariances``
    (n+1, P, 2, 2), ``velocities`` (n+1, P, 2), ``headings`` (n+1, P), ``group_centres``
    (n+1, G, 2); ``radii`` (P,), ``member_of`` (P,), ``groups``."""

    times: Array
    means: Array
    covariances: Array
    velocities: Array
    headings: Array
    group_centres: Array
    radii: Array
    member_of: IntArray
    groups: tuple[FFormation, ...] = field(default=())

    def __post_init__(self) -> None:
        for name in ("times", "means", "covariances", "velocities", "headings", "group_centres", "radii", "member_of"):
            value = np.array(getattr(self, name))
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def horizon(self) -> float:
        return float(self.times[-1])

    def at(self, t: ArrayLike) -> PredictedAt:
        """The prediction at times ``t`` (N,) in [0, horizon], linearly interpolated between steps
        (headings along the shorter arc); raises outside the horizon."""
        tq = np.atleast_1d(np.asarray(t, dtype=float))
        tol = 1e-9 * max(1.0, self.horizon)
        if not np.all(np.isfinite(tq)) or np.any(tq < -tol) or np.any(tq > self.horizon + tol):
            raise ValueError(f"prediction: times must lie in [0, {self.horizon}]")
        n = self.times.size
        if n == 1:
            k, w = np.zeros(tq.size, dtype=int), np.zeros(tq.size)
        else:
            k = np.clip(np.searchsorted(self.times, tq, side="right") - 1, 0, n - 2)
            w = np.clip((tq - self.times[k]) / (self.times[k + 1] - self.times[k]), 0.0, 1.0)
        k1 = np.minimum(k + 1, n - 1)

        def mix(a: Array) -> Array:
            ww = w.reshape((-1,) + (1,) * (a.ndim - 1))
            return (1.0 - ww) * a[k] + ww * a[k1]

        turn = np.angle(np.exp(1j * (self.headings[k1] - self.headings[k])))
        return PredictedAt(means=mix(self.means), covariances=mix(self.covariances), velocities=mix(self.velocities),
                           headings=self.headings[k] + w[:, None] * turn, group_centres=mix(self.group_centres),
                           radii=self.radii, groups=self.groups)


def time_grid(horizon: float, dt: float) -> Array:
    """t_k = k dt for k = 0 .. ceil(horizon / dt)."""
    if not (dt > 0 and horizon >= 0 and np.isfinite(horizon)):
        raise ValueError("prediction: dt must be positive and horizon finite and >= 0")
    return dt * np.arange(int(np.ceil(horizon / dt - 1e-9)) + 1)


def cv_covariances(people: People, times: Array, model: ConstantVelocity) -> Array:
    """Sigma(t) = Sigma_p + t^2 Sigma_v + (q t^3 / 3) I of (CV), (T, P, 2, 2)."""
    t = np.asarray(times, dtype=float)[:, None, None, None]
    return people.position_cov + t**2 * people.velocity_cov + (model.acceleration_psd * t**3 / 3.0) * np.eye(2)


def headings_along(velocities: Array, initial: Array) -> Array:
    """Heading of each predicted velocity (T, P, 2) -> (T, P); a person slower than 5 cm/s keeps
    the previous heading (the body heading at t = 0)."""
    out = np.empty(velocities.shape[:2])
    last = np.asarray(initial, dtype=float)
    for k in range(velocities.shape[0]):
        speed = np.linalg.norm(velocities[k], axis=-1)
        last = np.where(speed > _HEADING_SPEED, np.arctan2(velocities[k, :, 1], velocities[k, :, 0]), last)
        out[k] = last
    return out


def group_centres(people: People, means: Array) -> Array:
    """O-space centres (T, G, 2): each group's centre displaced by its members' mean displacement."""
    g = len(people.groups)
    centres = np.array([f.o_center for f in people.groups], dtype=float).reshape(g, 2)
    out = np.broadcast_to(centres, (means.shape[0], g, 2)).copy()
    for j in range(g):
        members = people.member_of == j
        if members.any():
            out[:, j] += np.mean(means[:, members] - means[:1, members], axis=1)
    return out


def _prediction(people: People, times: Array, means: Array, velocities: Array, model: ConstantVelocity) -> Prediction:
    return Prediction(times=times, means=means, covariances=cv_covariances(people, times, model),
                      velocities=velocities, headings=headings_along(velocities, people.headings),
                      group_centres=group_centres(people, means), radii=people.radii,
                      member_of=people.member_of, groups=people.groups)


def predict_constant_velocity(people: People, horizon: float, dt: float,
                              model: ConstantVelocity | None = None) -> Prediction:
    """Constant-velocity prediction (CV) on ``time_grid(horizon, dt)``."""
    times = time_grid(horizon, dt)
    means = people.positions + times[:, None, None] * people.velocities
    velocities = np.broadcast_to(people.velocities, means.shape).copy()
    return _prediction(people, times, means, velocities, model or ConstantVelocity())


def predict_frozen(people: People, horizon: float, dt: float) -> Prediction:
    """The present instant held over ``time_grid(horizon, dt)`` (module docstring)."""
    times = time_grid(horizon, dt)
    means = np.broadcast_to(people.positions, (times.size,) + people.positions.shape).copy()
    velocities = np.broadcast_to(people.velocities, means.shape).copy()
    covariances = np.broadcast_to(people.position_cov, (times.size,) + people.position_cov.shape).copy()
    return Prediction(times=times, means=means, covariances=covariances, velocities=velocities,
                      headings=np.broadcast_to(people.headings, means.shape[:2]).copy(),
                      group_centres=group_centres(people, means), radii=people.radii,
                      member_of=people.member_of, groups=people.groups)


def predict_social_force(people: People, segments: ArrayLike, horizon: float, dt: float,
                         force: SocialForce | None = None, model: ConstantVelocity | None = None) -> Prediction:
    """Social-force prediction (module docstring) among wall ``segments`` (M, 4) on
    ``time_grid(horizon, dt)``; covariances as (CV)."""
    times = time_grid(horizon, dt)
    means, velocities = simulate(force or SocialForce(), people.positions, people.velocities, people.headings,
                                 people.radii, people.member_of, segments, dt, times.size - 1)
    return _prediction(people, times, means, velocities, model or ConstantVelocity())
