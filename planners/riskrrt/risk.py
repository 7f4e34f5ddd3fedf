"""Risk of a footprint pose at a time, and a branch's probability of success (thesis 5.3.3).

For the footprint at poses ``[x, y, theta]`` (N, 3) at times t (N,), against a ``Prediction``:

* ``person_collision_probability``: person j's centre X_j ~ N(mu_j(t), Sigma_j(t)); the footprint
  rectangle R meets the person's body disc of radius r_j iff X_j lies in R grown by r_j, so

      P_j = P(X_j in R + B(r_j)),

  computed exactly (Owen's T, ``gaussian_polygon``) for the polygon circumscribing R + B(r_j) with
  ``arc_segments`` k edges per rounded corner (within r_j (sec(pi / 4k) - 1) of it: 2.1 cm for
  r_j = 0.25 m and the default k = 2, an octagon, 4.9 mm for k = 4): P_j is never below the rounded
  shape's and exceeds it by at most the person's probability mass in that sliver. Each edge costs
  two Owen's T evaluations (about 0.2 us each), so k trades corner accuracy for time.
* ``personal_space_probability`` and ``interaction_space_probability``: the social spaces as
  virtual obstacles. 5.3.3: "the risk of disturbance is then integrated for each person and each
  interaction as the probability of collision with virtual dynamic objects ... the models of the
  social spaces serve as cost functions for the probability of occupancy". The model's value over
  its peak, f(q) / A in (0, 1] (``planners.social_costs``: 1 at the person or O-space centre, the
  ``level`` 0.5 on the space's boundary), is taken as the probability that q is occupied by the
  virtual obstacle, and the footprint meets it with the largest such probability over its area,
  as the reference implementation takes "the maximum occupancy under the footprint" (peers.md),
  times ``social_weight`` in [0, 1]:

      P_ps,j = w max_{q in R} f_j(q, t) / A,   P_is,g = w max_{q in R} g_g(q, t) / A.

  The space moves with the predicted mean, heading and speed of its person (group); the maxima
  are ``social_maximum``'s (exact for the O-space and for a personal space with the hard
  front/rear split, within 0.8 % of the peak with the default blend).
* ``static_collision``: 1 where the footprint grown by ``wall_margin`` meets a wall, door-frame or
  doorpost segment (``walls.footprint_hits``, exact), else 0. ``bench/riskrrt_static.py`` chose it
  over python-fcl. The margin is the tracker's allowance: a plan is followed, not replayed, and
  the chair's footprint strays from the planned one by the tracking error (centimetres in the
  door runs of ``scripts/eval_doors.py``, and a heading error swings the corners 1 m from the
  axle): a plan that passed a doorpost by 2.1 cm at 0.75 m/s, with omega at its bound
  and nothing left for the feedback, touched it. The default 3 cm keeps 2 cm of the 5 cm a side
  that a 0.8 m door leaves the default chair.

A node's probability of collision combines them as independent events,
P_node = 1 - (1 - P_static) prod_j (1 - P_j) prod_j (1 - P_ps,j) prod_g (1 - P_is,g) (``social =
"probability"``, 5.3.3 as printed), and a branch's probability of success is the product of
(1 - P_node) along it (Fulgenzi, Spalanzani, Laugier and
Tay 2010, [FSLT10]; Rios-Martinez et al. 2011, [RMSL11]), which in floating point never grows: each
factor lies in [0, 1] and rounding is monotone. The reference implementation instead propagates
the maximum occupancy from the parent (peers.md).

Social spaces as a cost (``social = "cost"``). Taken as probabilities of independent collisions
node after node, the social spaces drive every branch through a crowd to S = 0 within a few node
steps (a walker's personal space reaches 3.3 m ahead at 1.3 m/s, so a flow of people is one wall of
them): the planner then finds no branch alive, stops in the flow, and is walked into (ETH/UCY
crowds, ``bench/crowds.py``). So the printed form is kept as an option, and with ``"cost"`` the
probability of collision is the physical one, P_node = 1 - (1 - P_static) prod_j (1 - P_j), while
the social spaces give a node's discomfort D = 1 - prod_j (1 - P_ps,j) prod_g (1 - P_is,g) in [0, 1],
which the tree carries as a maximum along the branch (as the reference implementation propagates
its occupancy) and weighs in the best branch's cost (``tree``).

A person whose grown polygon lies more than ``_FAR_SIGMAS`` standard deviations away (mass below
1e-18) is skipped: P_j = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.social_costs.interaction_space import InteractionSpace
from planners.social_costs.personal_space import PersonalSpace
from qpctl.robots import Footprint

from .gaussian_polygon import gaussian_polygon_mass, grown_footprint
from .prediction import PredictedAt, Prediction
from .social_maximum import box_distance, interaction_space_maximum, personal_space_maximum
from .walls import footprint_box, footprint_hits, to_box_frame

Array = NDArray[np.float64]

_FAR_SIGMAS = 9.0  # 1 - Phi(9) < 1e-18: a person this many sigmas beyond the polygon cannot collide


@dataclass(frozen=True)
class RiskModel:
    """What a node's risk is computed with (module docstring): the ``footprint``, the social-space
    models (None: not a virtual obstacle), ``social_weight`` w in [0, 1], ``arc_segments`` k of
    the grown footprint, whether the social spaces count as probabilities of collision or as
    a ``social`` cost, and the ``wall_margin`` [m] kept from static obstacles (module docstring)."""

    footprint: Footprint = field(default_factory=Footprint)
    personal: PersonalSpace | None = field(default_factory=PersonalSpace)
    interaction: InteractionSpace | None = field(default_factory=InteractionSpace)
    social_weight: float = 1.0
    arc_segments: int = 2
    social: Literal["probability", "cost"] = "probability"
    wall_margin: float = 0.03

    def __post_init__(self) -> None:
        if not 0 <= self.social_weight <= 1:
            raise ValueError("risk model: social_weight must lie in [0, 1]")
        if self.social not in ("probability", "cost"):
            raise ValueError("risk model: social must be 'probability' or 'cost'")
        if self.arc_segments < 1:
            raise ValueError("risk model: arc_segments >= 1")
        if not (math.isfinite(self.wall_margin) and self.wall_margin >= 0):
            raise ValueError("risk model: wall_margin must be finite and >= 0")

    @cached_property
    def walls_footprint(self) -> Footprint:
        """The footprint static obstacles are tested against: grown by ``wall_margin`` (built
        once per model, not on every batch of nodes)."""
        return self.footprint.grown(self.wall_margin)


@dataclass(frozen=True)
class NodeRisk:
    """Per-node risks of N poses: ``static`` (N,), ``people`` (N, P), ``personal`` (N, P),
    ``interaction`` (N, G), ``collision`` (N,), their combination P_node, and ``discomfort`` (N,),
    the social spaces' D (module docstring; in P_node too unless the model's social is a cost)."""

    static: Array
    people: Array
    personal: Array
    interaction: Array
    collision: Array
    discomfort: Array

    @property
    def success(self) -> Array:
        """(N,) 1 - P_node, the factor each node brings to its branch's probability of success."""
        return 1.0 - self.collision


def _poses(poses: ArrayLike) -> Array:
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(q)):
        raise ValueError("risk: poses must be finite")
    return q


def person_collision_probability(footprint: Footprint, poses: ArrayLike, means: ArrayLike, covariances: ArrayLike,
                                 radii: ArrayLike, arc_segments: int = 2) -> Array:
    """P_j = P(X_j in R + B(r_j)) (module docstring), (N, P), for the footprint at ``poses`` (N, 3)
    and people ``means`` (N, P, 2), ``covariances`` (N, P, 2, 2) (world frame), ``radii`` (P,)."""
    q = _poses(poses)
    mu = np.asarray(means, dtype=float).reshape(q.shape[0], -1, 2)
    cov = np.asarray(covariances, dtype=float).reshape(mu.shape + (2,))
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(cov))):
        raise ValueError("risk: means and covariances must be finite")
    n, p = mu.shape[:2]
    r = np.broadcast_to(np.asarray(radii, dtype=float), (p,))
    centre, half = footprint_box(footprint)
    local = to_box_frame(footprint, q, mu)  # (N, P, 2) in the box frame
    c, s = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
    # Sigma in the robot frame: R^T Sigma R
    sxx, sxy, syy = cov[..., 0, 0], 0.5 * (cov[..., 0, 1] + cov[..., 1, 0]), cov[..., 1, 1]
    lxx = c * c * sxx + 2 * c * s * sxy + s * s * syy
    lyy = s * s * sxx - 2 * c * s * sxy + c * c * syy
    lxy = (c * c - s * s) * sxy + c * s * (syy - sxx)
    local_cov = np.stack([np.stack([lxx, lxy], axis=-1), np.stack([lxy, lyy], axis=-1)], axis=-2)
    out = np.zeros((n, p))
    slack = r * (1.0 / np.cos(np.pi / (4 * arc_segments)) - 1.0)  # polygon beyond the rounded shape
    spread = np.sqrt(np.maximum(0.5 * (lxx + lyy) + np.hypot(0.5 * (lxx - lyy), lxy), 0.0))  # sqrt(lambda_max)
    near = box_distance(local, half) - r - slack <= _FAR_SIGMAS * spread
    for j in range(p):  # one grown polygon per radius; people are few
        rows = np.flatnonzero(near[:, j])
        if rows.size:
            poly = grown_footprint(footprint, float(r[j]), arc_segments) - centre
            out[rows, j] = gaussian_polygon_mass(local[rows, j], local_cov[rows, j], poly)
    return out


def personal_space_probability(footprint: Footprint, poses: ArrayLike, person_poses: ArrayLike, speeds: ArrayLike,
                               personal: PersonalSpace, weight: float = 1.0) -> Array:
    """P_ps,j = w max_R f_j / A (module docstring), (N, P), for people at ``person_poses``
    (N, P, 3) ``[x, y, heading]`` walking at ``speeds`` (N, P)."""
    q = _poses(poses)
    pp = np.asarray(person_poses, dtype=float).reshape(q.shape[0], -1, 3)
    v = np.asarray(speeds, dtype=float).reshape(pp.shape[:2])
    if not (np.all(np.isfinite(pp)) and np.all(np.isfinite(v))):
        raise ValueError("risk: person poses and speeds must be finite")
    return weight * personal_space_maximum(footprint, q, pp, v, personal)


def interaction_space_probability(footprint: Footprint, poses: ArrayLike, centres: ArrayLike, radii: ArrayLike,
                                  interaction: InteractionSpace, weight: float = 1.0) -> Array:
    """P_is,g = w max_R g_g / A (module docstring), (N, G), for O-space ``centres`` (N, G, 2) with
    boundary ``radii`` (G,)."""
    q = _poses(poses)
    cen = np.asarray(centres, dtype=float).reshape(q.shape[0], -1, 2)
    if not np.all(np.isfinite(cen)):
        raise ValueError("risk: O-space centres must be finite")
    return weight * interaction_space_maximum(footprint, q, cen, radii, interaction)


def static_collision(footprint: Footprint, poses: ArrayLike, segments: ArrayLike) -> Array:
    """(N,) 1.0 where the footprint meets a segment (M, 4), else 0.0 (``walls.footprint_hits``)."""
    return footprint_hits(footprint, _poses(poses), segments).astype(float)


def combined_collision(static: Array, *risks: Array) -> Array:
    """P_node = 1 - (1 - P_static) prod (1 - P) over every column of every (N, k) risk."""
    survive = 1.0 - np.asarray(static, dtype=float)
    for r in risks:
        survive = survive * np.prod(1.0 - r, axis=1)
    return np.clip(1.0 - survive, 0.0, 1.0)


def risk_at(model: RiskModel, poses: ArrayLike, people: PredictedAt, segments: ArrayLike) -> NodeRisk:
    """The risks of the footprint at ``poses`` (N, 3) against people predicted at the poses'
    times (``Prediction.at``) and static ``segments`` (M, 4)."""
    q = _poses(poses)
    n = q.shape[0]
    if people.means.shape[0] != n:
        raise ValueError("risk: one prediction row per pose")
    fp = model.footprint
    static = static_collision(model.walls_footprint, q, segments)
    bodies = person_collision_probability(fp, q, people.means, people.covariances, people.radii, model.arc_segments)
    n_people, n_groups = people.means.shape[1], people.group_centres.shape[1]
    personal = (np.zeros((n, n_people)) if model.personal is None else
                personal_space_probability(fp, q, people.poses, people.speeds, model.personal, model.social_weight))
    if model.interaction is None or n_groups == 0:
        interaction = np.zeros((n, n_groups))
    else:
        radii = np.array([model.interaction.radius(f) for f in people.groups], dtype=float)
        interaction = interaction_space_probability(fp, q, people.group_centres, radii, model.interaction,
                                                    model.social_weight)
    collision = (combined_collision(static, bodies) if model.social == "cost" else
                 combined_collision(static, bodies, personal, interaction))
    return NodeRisk(static=static, people=bodies, personal=personal, interaction=interaction,
                    collision=collision, discomfort=combined_collision(np.zeros(n), personal, interaction))


def node_risk(model: RiskModel, poses: ArrayLike, times: ArrayLike, prediction: Prediction,
              segments: ArrayLike) -> NodeRisk:
    """The risks of the footprint at ``poses`` (N, 3) and ``times`` (N,) (module docstring)."""
    q = _poses(poses)
    t = np.broadcast_to(np.asarray(times, dtype=float), (q.shape[0],))
    return risk_at(model, q, prediction.at(t), segments)


def branch_success(collision: ArrayLike) -> Array:
    """The probability of success after each node of a branch, prod_{k <= i} (1 - P_node,k), along
    the last axis of ``collision`` (..., K) ([FSLT10]); non-increasing along it."""
    p = np.clip(np.asarray(collision, dtype=float), 0.0, 1.0)
    return np.cumprod(1.0 - p, axis=-1)


def child_success(parent_success: ArrayLike, collision: ArrayLike) -> Array:
    """A new node's probability of success: its parent's times (1 - P_node), never above the parent's."""
    return np.asarray(parent_success, dtype=float) * (1.0 - np.clip(np.asarray(collision, dtype=float), 0.0, 1.0))
