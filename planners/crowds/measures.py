"""What a crowd episode is judged by: the social-navigation measures the field reports (the HuNavSim
evaluator, Perez-Higueras et al. 2023; SocNavBench, Biswas et al. 2022; CrowdNav, Chen et al. 2019),
on the chair's trace.

The trace: the chair's reference point (the axle midpoint) at poses q_k = (x_k, y_k, theta_k) at the
control ticks t_k = t_0 + k dt, k = 0 .. n, and the command u_k = (v_k, omega_k) held over
[t_k, t_{k+1}); people as the replay has them at each t_k. Tick k stands for the interval
[t_k, t_{k+1}), so a share of time is a share of ticks 0 .. n-1 (exact to within one tick per entry
into or exit from a zone).

* Distance to a person: from the footprint rectangle at q_k to the person's centre (0 inside it),
  d_jk. The person's body is the disc of ``radius`` (0.25 m, ``qpctl.fformation.BODY_RADIUS``) about
  the centre, so the footprint meets the body iff d_jk < radius. ``min_distance``: min over k, j.
* Collisions: a contact event starts at tick k for person j when d_jk < radius and j was not in
  contact (or absent) at tick k - 1. ``collisions`` counts the events, ``stopped_collisions`` those
  whose chair speed |v| (the command held into t_k) was at most ``STOPPED_SPEED``: the person walked
  into a chair that was (nearly) at rest; ``sudden_collisions`` those with a person first annotated
  less than ``SUDDEN`` seconds before (someone the recording has appear next to the chair, where a
  sensor would have seen them coming). Replayed people do not react, so a contact may be theirs;
  ``chair_collisions`` counts the events the chair made: at the contact, with n the unit vector
  from the footprint's point nearest the person's centre to that centre (from the rectangle's
  centre when the centre lies inside it), the chair's closing speed s_c = v_P . n, v_P that point's
  velocity under the command held into t_k (v along the heading plus omega x its lever arm), and the
  person's s_j = -v_j . n (the replay's velocity): the chair made it iff s_c > 0 and s_c >= s_j, it
  drove at least half of the approach. A chair fleeing a runner who overtakes it (s_c < 0) or
  crossed by someone faster than it closes did not.
* Hall's zones (5.3.1, ``planners.social_costs.hall_zone``: a boundary belongs to the inner zone):
  ``intimate_share``, the share of ticks whose nearest person lies at d <= 0.45 m;
  ``personal_share``, at 0.45 < d <= 1.2 m.
* ``ospace_share``: the share of ticks at which the footprint enters a walking group's O-space: the
  disc about its O-space centre C with the interaction space's boundary radius
  (``planners.social_costs.InteractionSpace.radius``), i.e. the rectangle's distance to C is below it.
* ``reached``, ``time_to_goal``: the reference point within ``tolerance`` of the goal, and when.
* ``path_length`` of the reference point (sum of |p_{k+1} - p_k|) and ``path_length_ratio``, its
  ratio to the shortest way into the goal disc, |goal - start| - tolerance (1 for a straight drive).
* ``jerk``: the mean over the trace of |d^3 p / dt^3|, the third finite difference of the reference
  point's positions at the tick period over dt^3 [m/s^3] (0 for a constant velocity).
* ``time_not_moving``: seconds of ticks with |v| < 0.001 m/s and |omega| < 0.01 rad/s (HuNavSim).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planners.riskrrt.social_maximum import box_distance
from planners.riskrrt.walls import footprint_box, to_box_frame
from planners.social_costs import HALL_INTIMATE, HALL_PERSONAL, InteractionSpace
from qpctl.fformation import BODY_RADIUS
from qpctl.frames import rot_z
from qpctl.robots import Footprint

from .replay import CrowdReplay

Array = NDArray[np.float64]

NOT_MOVING_SPEED = 0.001  # m/s, HuNavSim's "time not moving" thresholds
NOT_MOVING_TURN = 0.01  # rad/s
STOPPED_SPEED = 0.05  # m/s: a chair this slow at a contact was hit, it did not hit
SUDDEN = 2.0  # s: a person annotated for less than this at a contact appeared next to the chair


@dataclass(frozen=True)
class Trace:
    """What an episode did: ``times`` (n+1,), ``poses`` (n+1, 3) of the reference point, ``commands``
    (n, 2) held over each tick, the ``goal`` (2,), and the seconds each planning cycle took."""

    times: Array
    poses: Array
    commands: Array
    goal: Array
    plan_seconds: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = np.asarray(self.commands).reshape(-1, 2).shape[0]
        if np.asarray(self.times).shape != (n + 1,) or np.asarray(self.poses).shape != (n + 1, 3):
            raise ValueError("trace: n commands need n + 1 times and poses")

    @property
    def dt(self) -> float:
        return float(self.times[1] - self.times[0]) if self.times.size > 1 else 0.0


@dataclass(frozen=True)
class Measures:
    """The measures of the module docstring (SI units; shares in [0, 1])."""

    reached: bool
    time_to_goal: float | None
    collisions: int
    stopped_collisions: int
    sudden_collisions: int
    chair_collisions: int
    min_distance: float
    intimate_share: float
    personal_share: float
    ospace_share: float
    path_length: float
    path_length_ratio: float | None
    jerk: float
    time_not_moving: float
    duration: float


@dataclass(frozen=True)
class Geometry:
    """Who is where at each tick: ``distances`` list of (P_k,) footprint-to-person distances and
    ``ids`` (P_k,) who they are; ``in_ospace`` (n+1,)."""

    distances: tuple[Array, ...]
    ids: tuple[NDArray[np.int64], ...]
    in_ospace: NDArray[np.bool_]


def people_distances(footprint: Footprint, pose: Array, positions: Array) -> Array:
    """(P,) distance from the footprint rectangle at ``pose`` to each centre (P, 2); 0 inside."""
    _, half = footprint_box(footprint)
    local = to_box_frame(footprint, np.asarray(pose, dtype=float)[None, :], np.asarray(positions).reshape(1, -1, 2))
    return box_distance(local[0], half)


def geometry(trace: Trace, replay: CrowdReplay, footprint: Footprint,
             interaction: InteractionSpace | None = None) -> Geometry:
    """Distances to the people and O-space entries at every tick of ``trace``."""
    space = interaction or InteractionSpace()
    distances, ids, inside = [], [], np.zeros(trace.times.size, dtype=bool)
    for k, (t, pose) in enumerate(zip(trace.times, trace.poses)):
        people = replay.at(float(t))
        distances.append(people_distances(footprint, pose, people.positions))
        ids.append(people.ids)
        formations, _ = people.formations()
        if formations:
            centres = np.array([f.o_center for f in formations])
            radii = np.array([space.radius(f) for f in formations])
            inside[k] = bool(np.any(people_distances(footprint, pose, centres) < radii))
    return Geometry(tuple(distances), tuple(ids), inside)


def measure(trace: Trace, replay: CrowdReplay, footprint: Footprint, *, tolerance: float = 0.5,
            radius: float = BODY_RADIUS, interaction: InteractionSpace | None = None) -> Measures:
    """The measures of ``trace`` among the people of ``replay`` (module docstring)."""
    geo = geometry(trace, replay, footprint, interaction)
    n = trace.commands.shape[0]
    nearest = np.array([d.min() if d.size else math.inf for d in geo.distances])
    collisions, stopped, sudden, chair = _contacts(geo, trace, replay, footprint, radius)
    xy = trace.poses[:, :2]
    to_goal = np.hypot(*(xy - trace.goal).T)
    hit = np.flatnonzero(to_goal <= tolerance)
    reached = hit.size > 0
    path = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    shortest = float(np.hypot(*(trace.goal - xy[0]))) - tolerance
    ticks = max(n, 1)
    near = nearest[:n]
    v, w = trace.commands[:, 0], trace.commands[:, 1]
    still = (np.abs(v) < NOT_MOVING_SPEED) & (np.abs(w) < NOT_MOVING_TURN)
    return Measures(
        reached=reached,
        time_to_goal=float(trace.times[hit[0]] - trace.times[0]) if reached else None,
        collisions=collisions, stopped_collisions=stopped, sudden_collisions=sudden, chair_collisions=chair,
        min_distance=float(nearest.min()) if nearest.size else math.inf,
        intimate_share=float(np.sum(near <= HALL_INTIMATE)) / ticks,
        personal_share=float(np.sum((near > HALL_INTIMATE) & (near <= HALL_PERSONAL))) / ticks,
        ospace_share=float(np.sum(geo.in_ospace[:n])) / ticks,
        path_length=path,
        path_length_ratio=path / shortest if reached and shortest > 0 else None,
        jerk=_mean_jerk(xy, trace.dt),
        time_not_moving=float(np.sum(still)) * trace.dt,
        duration=float(trace.times[-1] - trace.times[0]))


def _contacts(geo: Geometry, trace: Trace, replay: CrowdReplay, footprint: Footprint,
              radius: float) -> tuple[int, int, int, int]:
    """(contact events, those with the chair at most ``STOPPED_SPEED``, those with a person
    annotated for less than ``SUDDEN``, those the chair made) (module docstring)."""
    events = stopped = sudden = chair = 0
    first_seen = dict(zip(replay.ids.tolist(), replay.start.tolist()))
    before: set[int] = set()
    for k, (d, ids) in enumerate(zip(geo.distances, geo.ids)):
        now = set(ids[d < radius].tolist())
        u = trace.commands[k - 1] if k > 0 else np.zeros(2)
        for pid in now - before:
            events += 1
            stopped += int(abs(float(u[0])) <= STOPPED_SPEED)
            sudden += int(float(trace.times[k]) - first_seen[pid] < SUDDEN)
            people = replay.at(float(trace.times[k]))
            j = int(np.flatnonzero(people.ids == pid)[0])
            s_chair, s_person = closing_speeds(footprint, trace.poses[k], u, people.positions[j], people.velocities[j])
            chair += int(s_chair > 0.0 and s_chair >= s_person)
        before = now
    return events, stopped, sudden, chair


def closing_speeds(footprint: Footprint, pose: Array, command: Array, centre: Array,
                   velocity: Array) -> tuple[float, float]:
    """(s_c, s_j): how fast the chair at ``pose`` under ``command`` (v, omega) and the person at
    ``centre`` walking at ``velocity`` close the gap between them (module docstring)."""
    box, half = footprint_box(footprint)
    local = to_box_frame(footprint, np.asarray(pose, dtype=float)[None, :], np.reshape(centre, (1, 1, 2)))[0, 0]
    near = np.clip(local, -half, half)
    gap = local - near if np.any(local != near) else local
    r = rot_z(float(pose[2]))[:2, :2]
    arm = r @ (box + near)  # the nearest point, from the reference point, in the world frame
    n = r @ gap
    n = n / (np.linalg.norm(n) or 1.0)
    v, w = float(command[0]), float(command[1])
    point_velocity = v * r[:, 0] + w * np.array([-arm[1], arm[0]])
    return float(point_velocity @ n), float(-np.asarray(velocity, dtype=float) @ n)


def _mean_jerk(xy: Array, dt: float) -> float:
    if xy.shape[0] < 4 or dt <= 0:
        return 0.0
    third = np.diff(xy, n=3, axis=0) / dt**3
    return float(np.mean(np.hypot(third[:, 0], third[:, 1])))
