"""Simulated people: static people, groups in F-formations (standing or moving), walkers.

Walkers follow straight paths (polylines) at their speed (0.8 m/s by default, 6.5.3's second
scenario) and slow to a stop, at ``decel``, while the chair's footprint is within
``stop_distance`` (1 m) ahead of them (inside a 45-degree cone about their walking direction,
or across their next metre of path); they speed up again when it is not. A group moves rigidly
at its velocity (6.5.3's first scenario: 0.1 m/s at -135 degrees). The state changes only
through :meth:`Crowd.step`; everything is exact kinematics, with the chair's footprint given in
the world frame at each step.

The laser (configs/sensors/laser.yaml) sees a person when the centre is within its range and
field of view; a person who left it stays tracked for ``TRACK_MEMORY`` seconds. The group to
join is seen when all its members are in the field of view (its F-formation needs them all).
:class:`GroupScene` is the runner's hook for a ``group_joining`` run: observations, per-tick
social measures and the run's metrics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planners.social_costs.personal_space import PersonalSpace
from qpctl.checks import non_negative, positive
from qpctl.fformation import BODY_RADIUS, FFormation, MeetingPoint, fformation, meeting_point
from qpctl.features.group import GroupFeatures, group_features
from qpctl.frames import Mount
from qpctl.robots import Footprint

from .geometry import footprint_world
from .replayed import Placement, ReplayedPeople
from .sensors import laser_scan

Array = NDArray[np.float64]

WALK_SPEED = 0.8  # m/s (6.5.3)
STOP_DISTANCE = 1.0  # m: the chair this close ahead of a walker makes them stop
AHEAD_ANGLE = np.deg2rad(45.0)  # "ahead": within this angle of the walking direction (ours)
DECEL = 1.0  # m/s^2, how fast a walker slows down and speeds up


@dataclass
class Walker:
    """A person walking along the polyline ``path`` (k >= 2 points); ``s`` is the arc length
    walked, ``v`` the current speed."""

    path: Array
    speed: float = WALK_SPEED
    stop_distance: float = STOP_DISTANCE
    decel: float = DECEL
    s: float = 0.0
    v: float = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.path = np.asarray(self.path, dtype=float).reshape(-1, 2)
        if len(self.path) < 2:
            raise ValueError("a walker's path needs at least two points")
        seg = np.diff(self.path, axis=0)
        self._lengths = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(self._lengths <= 0):
            raise ValueError("a walker's path has repeated points")
        if not (non_negative(self.speed, self.stop_distance) and positive(self.decel)):
            raise ValueError("walker: speed and stop_distance must be >= 0, decel > 0")
        self._cum = np.concatenate([[0.0], np.cumsum(self._lengths)])
        if self.v is None:
            self.v = self.speed

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    def _segment(self) -> int:
        return int(min(np.searchsorted(self._cum, self.s, side="right") - 1, len(self._lengths) - 1))

    def direction(self) -> Array:
        k = self._segment()
        return (self.path[k + 1] - self.path[k]) / self._lengths[k]

    def position(self) -> Array:
        k = self._segment()
        return self.path[k] + (min(self.s, self.length) - self._cum[k]) * self.direction()

    def velocity(self) -> Array:
        return self.v * self.direction() if self.s < self.length else np.zeros(2)

    def pose(self) -> Array:
        p, d = self.position(), self.direction()
        return np.array([p[0], p[1], np.arctan2(d[1], d[0])])

    def chair_ahead(self, footprint: Array) -> bool:
        """The chair's footprint (world corners, convex) comes within ``stop_distance`` of the
        walker inside the cone of ``AHEAD_ANGLE`` about their walking direction: the nearest
        footprint point is, or the footprint covers the walker's next ``stop_distance`` of path."""
        p, d = self.position(), self.direction()
        near = _nearest_on_polygon(footprint, p)
        rel = near - p
        dist = float(np.hypot(*rel))
        if dist <= self.stop_distance and (dist == 0.0 or rel @ d >= dist * np.cos(AHEAD_ANGLE)):
            return True
        ahead = p + d * np.linspace(0.0, self.stop_distance, 11)[:, None]
        return bool(any(np.allclose(_nearest_on_polygon(footprint, q), q) for q in ahead))

    def step(self, dt: float, footprint: Array | None) -> None:
        target = 0.0 if footprint is not None and self.chair_ahead(footprint) else self.speed
        self.v = float(np.clip(target, self.v - self.decel * dt, self.v + self.decel * dt))
        self.s = min(self.s + self.v * dt, self.length)


def _nearest_on_polygon(poly: Array, p: Array) -> Array:
    """Nearest point of a convex polygon (corners in order) to p; p itself when inside."""
    n = len(poly)
    edges = np.roll(poly, -1, axis=0) - poly
    rel = p - poly
    cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
    if np.all(cross >= 0) or np.all(cross <= 0):
        return p.copy()
    t = np.clip(np.einsum("ij,ij->i", rel, edges) / np.einsum("ij,ij->i", edges, edges), 0.0, 1.0)
    cand = poly + t[:, None] * edges
    return cand[int(np.argmin(np.hypot(*(cand - p).T)))] if n else p.copy()


@dataclass
class Group:
    """People standing in an F-formation (members ``[x, y, theta]`` at t = 0), moving rigidly at
    ``velocity`` [m/s] (zero: standing)."""

    members0: Array
    velocity: Array = field(default_factory=lambda: np.zeros(2))
    t: float = 0.0

    def __post_init__(self) -> None:
        self.members0 = np.asarray(self.members0, dtype=float).reshape(-1, 3)
        self.velocity = np.asarray(self.velocity, dtype=float).reshape(2)
        self._formation0 = fformation(self.members0)
        self._now = self._formation0

    def formation(self) -> FFormation:
        return self._now

    def members(self) -> Array:
        return self.formation().members

    def step(self, dt: float) -> None:
        self.t += dt
        self._now = self._formation0.shifted(self.velocity * self.t)


@dataclass
class Crowd:
    """Everyone in the scenario: static people (poses), groups, walkers and real pedestrians
    replayed (``replayed``, :mod:`sim.replayed`: they come and go). Every person keeps one
    identity, an integer below :attr:`identities` (:meth:`ids`), whoever else comes or leaves."""

    static: Array = field(default_factory=lambda: np.zeros((0, 3)))
    groups: list[Group] = field(default_factory=list)
    walkers: list[Walker] = field(default_factory=list)
    replayed: ReplayedPeople | None = None

    @classmethod
    def from_spec(cls, people: list[dict[str, Any]], groups: list[dict[str, Any]],
                  replay: Placement | None = None) -> "Crowd":
        """From the scenario's ``world.people`` ([{pose: [x, y, theta]}] or [{path: [[x, y], ...],
        speed: 0.8}]) and ``world.groups`` ([{members: [[x, y, theta], ...], velocity: [vx, vy]}]),
        and the recording ``world.replay`` places (:func:`sim.config.load_replay`)."""
        static = [p["pose"] for p in people if p.get("pose") is not None]
        def given(d: dict, key: str, default):
            return default if d.get(key) is None else d[key]

        walkers = [Walker(np.asarray(p["path"], dtype=float), float(given(p, "speed", WALK_SPEED)),
                          float(given(p, "stop_distance", STOP_DISTANCE)))
                   for p in people if p.get("path") is not None]
        grps = [Group(np.asarray(g["members"], dtype=float), np.asarray(given(g, "velocity", (0.0, 0.0)), dtype=float))
                for g in groups]
        return cls(np.asarray(static, dtype=float).reshape(-1, 3), grps, walkers,
                   ReplayedPeople(replay) if replay is not None else None)

    @property
    def moving(self) -> bool:
        """Someone walks or will: a walker, a moving group or anyone replayed."""
        return bool(self.walkers or self.replayed is not None or any(np.any(g.velocity != 0) for g in self.groups))

    def step(self, dt: float, footprint: Array | None) -> None:
        for g in self.groups:
            g.step(dt)
        for w in self.walkers:
            w.step(dt, footprint)
        if self.replayed is not None:
            self.replayed.step(dt)

    def _fixed(self) -> int:
        return len(self.static) + sum(len(g.members0) for g in self.groups) + len(self.walkers)

    @property
    def identities(self) -> int:
        """How many identities there are: the scenario's people, then everyone the recording holds."""
        return self._fixed() + (self.replayed.identities if self.replayed is not None else 0)

    def ids(self) -> NDArray[np.int64]:
        """(n,) the identity of each row of :meth:`poses`."""
        own = np.arange(self._fixed(), dtype=np.int64)
        return own if self.replayed is None else np.concatenate([own, self._fixed() + self.replayed.indices()])

    def poses(self) -> Array:
        """(n, 3) everyone's [x, y, theta]: static people, group members, walkers, those replayed."""
        parts = [self.static] + [g.members() for g in self.groups] + [w.pose()[None, :] for w in self.walkers]
        if self.replayed is not None:
            parts.append(self.replayed.now().poses)
        return np.vstack(parts)

    def velocities(self) -> Array:
        """(n, 2) world velocities, in the order of :meth:`poses`."""
        parts = [np.zeros((len(self.static), 2))]
        parts += [np.tile(g.velocity, (len(g.members0), 1)) for g in self.groups]
        parts += [w.velocity()[None, :] for w in self.walkers]
        if self.replayed is not None:
            parts.append(self.replayed.now().velocities)
        return np.vstack(parts)

    def formations(self) -> list[FFormation]:
        """Every group's F-formation now: the scenario's groups, then the replayed walking groups
        present (:meth:`sim.replayed.ReplayedPeople.split`)."""
        own = [g.formation() for g in self.groups]
        return own if self.replayed is None else own + list(self.replayed.split()[1])


def visible(pose: Array, mount: Mount, max_range: float, points: Array) -> Array:
    """Which floor points (n, 2) the laser on a robot at ``pose`` sees (range and field of view)."""
    cx, cy, psi = mount.world_pose(np.asarray(pose, dtype=float))
    rel = np.atleast_2d(points)[:, :2] - np.array([cx, cy])
    bearing = np.arctan2(rel[:, 1], rel[:, 0]) - psi
    bearing = np.abs(np.pi - np.mod(np.pi - bearing, 2 * np.pi))
    return (np.hypot(rel[:, 0], rel[:, 1]) <= max_range) & (bearing <= mount.fov / 2)


SOCIAL_COLUMNS = ("people_distance", "intimate_distance", "o_space_clearance", "encroaching")  # social_measures
TRACK_MEMORY = 10.0  # s a person out of the laser's view stays tracked (ours)
# joined: within 0.1 m of the meeting point, facing V_i within 5 deg (a standing group), or heading
# along the group's motion within 5 deg (a walking group: a differential drive keeping station with
# a point that walks must head along its walk, 6.5.3, so it cannot also face V_i)
JOIN_TOLERANCE = (0.1, np.deg2rad(5.0))
JOIN_MARGIN = 0.1  # m the footprint keeps from the O-space boundary at the meeting point (ours)


def join_clearance(footprint: Footprint) -> float:
    """Reference point to O-space boundary at the meeting point: the footprint's reach (its
    farthest corner from the axle, whatever the heading) plus ``JOIN_MARGIN``."""
    return float(np.max(np.hypot(*footprint.corners().T)) + JOIN_MARGIN)


def target_meeting(crowd: Crowd, pose: Array, mount: Mount, footprint: Footprint) -> MeetingPoint:
    """The meeting point of the scenario's first group (6.3), the one ``group_joining`` joins."""
    return meeting_point(crowd.groups[0].formation(), robot_pose=pose, clearance=join_clearance(footprint),
                         mount=mount)


def people_rows(pose: Array, crowd: Crowd, seen: NDArray[np.bool_]) -> Array:
    """The people ``seen`` (bool per person of ``crowd.poses()``) as (n, 4) rows x, y, vx, vy in
    the robot frame of ``pose``."""
    if not seen.any():
        return np.zeros((0, 4))
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    return np.hstack([(crowd.poses()[seen, :2] - pose[:2]) @ R, crowd.velocities()[seen] @ R])


def observe_group(pose: Array, mount: Mount, max_range: float, crowd: Crowd, footprint: Footprint,
                  tracked: Array | None = None,
                  meeting: MeetingPoint | None = None) -> tuple[GroupFeatures | None, Array]:
    """What the laser gives the controller: the first group's features (None unless every
    member is in the field of view) and the people it sees within its range and field of view,
    (n, 4) rows x, y, vx, vy in the robot frame; ``tracked`` (bool per person) adds people out of
    view whose tracks the tracker still keeps.

    The group to join is the task's target, whose geometry the thesis assumes available in the
    sensor frame (6.4.1): its tracks are kept beyond the laser's range (a 5.6 m URG-04LX would
    otherwise miss a group 6 m away), but it must be inside the field of view, so the robot
    still has to turn toward it first (6.3).
    """
    poses = crowd.poses()
    seen = visible(pose, mount, max_range, poses[:, :2]) if len(poses) else np.zeros(0, dtype=bool)
    if tracked is not None:
        seen = seen | tracked
    people = people_rows(pose, crowd, seen)
    group = None
    if crowd.groups:
        g = crowd.groups[0]
        if visible(pose, mount, np.inf, g.members()[:, :2]).all():
            meeting = meeting or target_meeting(crowd, pose, mount, footprint)
            group = group_features(pose, mount, g.formation(), meeting, g.velocity)
    return group, people


def footprint_distance(pose: Array, footprint: Footprint, points: Array) -> Array:
    """Distance from the footprint rectangle of a robot at ``pose`` to world points (n, 2); 0
    inside. The footprint is an axis-aligned box in the robot frame, so this is exact."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    local = (np.atleast_2d(points)[:, :2] - pose[:2]) @ np.array([[c, -s], [s, c]])
    corners = footprint.corners()
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    gap = np.maximum(np.maximum(lo - local, local - hi), 0.0)
    return np.hypot(gap[:, 0], gap[:, 1])


def social_measures(pose: Array, footprint: Footprint, crowd: Crowd, personal: PersonalSpace,
                    samples: Array) -> dict[str, float]:
    """Per-tick measures: ``people_distance`` (footprint to the nearest person's 0.25 m disc),
    ``intimate_distance`` (footprint to the nearest centre, against Hall's 0.45 m),
    ``o_space_clearance`` (footprint to the nearest group's O-space disc, negative inside; NaN
    with no group) and ``encroaching`` (1 when footprint points ``samples`` lie where the
    personal-space model exceeds its boundary level, or inside any O-space: ARCHITECTURE.md's
    social encroachment)."""
    poses, vel = crowd.poses(), crowd.velocities()
    centre_d = footprint_distance(pose, footprint, poses[:, :2]) if len(poses) else np.array([np.inf])
    out = {"people_distance": float(np.min(centre_d) - BODY_RADIUS), "intimate_distance": float(np.min(centre_d)),
           "o_space_clearance": np.nan, "encroaching": 0.0}
    inside = False
    for f in crowd.formations():
        d = float(footprint_distance(pose, footprint, f.o_center[None, :])[0])
        # a centre inside the footprint: the disc is entered by at least its radius
        clear = d - f.o_radius if d > 0 else -f.o_radius
        inside |= clear < 0
        out["o_space_clearance"] = float(np.fmin(out["o_space_clearance"], clear))
    if len(poses):
        values = personal.values(footprint_world(pose, samples), poses, np.hypot(vel[:, 0], vel[:, 1]))
        inside |= bool(np.any(values > personal.level * personal.amplitude))
    out["encroaching"] = float(inside)
    return out


@dataclass
class GroupScene:
    """The people of a ``group_joining`` run, what the laser makes of them each tick, and the
    run's social and joining measures (the runner's hooks)."""

    crowd: Crowd
    laser: Mount
    max_range: float
    footprint: Footprint
    personal: PersonalSpace = field(default_factory=PersonalSpace)
    rows: dict[str, list] = field(default_factory=dict)
    walls: Array = field(default_factory=lambda: np.zeros((0, 4)))  # segments the laser returns from

    def __post_init__(self) -> None:
        self._samples = footprint_samples(self.footprint, 0.05)
        self._last_seen: Array | None = None
        self._meeting: MeetingPoint | None = None

    @classmethod
    def from_world(cls, people: list, groups: list, laser: Mount, max_range: float,
                   footprint: Footprint, personal: PersonalSpace | None = None,
                   walls: Array | None = None, replay: Placement | None = None) -> "GroupScene":
        as_dict = [p if isinstance(p, dict) else p.model_dump() for p in people]
        g_dict = [g if isinstance(g, dict) else g.model_dump() for g in groups]
        return cls(Crowd.from_spec(as_dict, g_dict, replay), laser, max_range, footprint, personal or PersonalSpace(),
                   walls=np.zeros((0, 4)) if walls is None else np.asarray(walls, dtype=float))

    def _tracked(self, t: float, pose: Array) -> Array:
        """Who the tracker keeps at t: in the laser's view now, or seen within ``TRACK_MEMORY``."""
        poses, ids = self.crowd.poses(), self.crowd.ids()
        now = visible(pose, self.laser, self.max_range, poses[:, :2]) if len(poses) else np.zeros(0, dtype=bool)
        if self._last_seen is None:  # by identity: replayed people come and go
            self._last_seen = np.full(self.crowd.identities, -np.inf)
        self._last_seen[ids[now]] = t
        return t - self._last_seen[ids] <= TRACK_MEMORY

    def observation(self, t: float, pose: Array) -> dict:
        """The Observation fields ``group``, ``people`` and ``obstacles`` (the laser's returns
        from the walls) at ``pose``. A person who left the field of view stays tracked for
        ``TRACK_MEMORY`` seconds (a tracker's prediction; here the true state), so someone
        walking into the laser's blind rear sector is not forgotten the moment they enter it."""
        tracked = self._tracked(t, pose)
        self._meeting = target_meeting(self.crowd, pose, self.laser, self.footprint)
        group, people = observe_group(pose, self.laser, self.max_range, self.crowd, self.footprint,
                                      tracked, self._meeting)
        return {"group": group, "people": people,
                "obstacles": laser_scan(pose, self.laser, self.max_range, self.walls)}

    def people_seen(self, t: float, pose: Array) -> Array:
        """The Observation's ``people`` alone (a navigation run: no group to join, no scan)."""
        return people_rows(pose, self.crowd, self._tracked(t, pose))

    def record_social(self, t: float, pose: Array) -> None:
        """The social measures of the tick (:func:`social_measures`), SOCIAL_COLUMNS."""
        for k, v in social_measures(pose, self.footprint, self.crowd, self.personal, self._samples).items():
            self.rows.setdefault(k, []).append(v)

    def social_metrics(self) -> dict:
        """``min_distance_people``, ``people_collisions``, ``social_encroachments``,
        ``intimate_entries`` and, with a group, ``o_space_entries`` and ``min_o_space_clearance``
        (None without one) over the recorded ticks (:meth:`metrics`)."""
        r = {k: np.asarray(self.rows[k], dtype=float) for k in SOCIAL_COLUMNS}
        grouped = bool(np.any(np.isfinite(r["o_space_clearance"])))  # a group was there at some tick
        return {
            "min_distance_people": _finite_or_none(np.min(r["people_distance"])),  # None: nobody was ever there
            "people_collisions": _entries(r["people_distance"] <= 0.0),
            "social_encroachments": _entries(r["encroaching"] > 0),
            "intimate_entries": _entries(r["intimate_distance"] < 0.45),
            "o_space_entries": _entries(r["o_space_clearance"] < 0.0) if grouped else 0,
            "min_o_space_clearance": float(np.nanmin(r["o_space_clearance"])) if grouped else None,
        }

    def record(self, t: float, pose: Array, u: Array, group: GroupFeatures | None) -> None:
        m = social_measures(pose, self.footprint, self.crowd, self.personal, self._samples)
        target = self._meeting  # of this tick's observation, at the same pose
        f = group_features(pose, self.laser, self.crowd.groups[0].formation(), target)
        m.update(t=t, x=pose[0], y=pose[1], v=u[0], omega=u[-1], meeting_error=float(np.hypot(*(pose[:2] - target.pose[:2]))),
                 facing_error=float(abs(np.arctan2(f.x_h, f.z_h))), heading_error=self._along(pose),
                 z_error=abs(f.z_h - f.z_star),
                 x_error=abs(f.x_h), l_error=abs(f.l_h - f.l_star), in_view=float(group is not None),
                 members_in_view=float(np.all(visible(pose, self.laser, np.inf, self.crowd.groups[0].members()[:, :2]))))
        for k, v in m.items():
            self.rows.setdefault(k, []).append(v)

    def _along(self, pose: Array) -> float:
        """The chair's heading off the first group's direction of motion [rad]; NaN when it stands."""
        v = self.crowd.groups[0].velocity
        if not np.any(v):
            return float("nan")
        return float(abs(np.remainder(pose[2] - np.arctan2(v[1], v[0]) + np.pi, 2.0 * np.pi) - np.pi))

    def step(self, dt: float, pose: Array) -> None:
        self.crowd.step(dt, footprint_world(pose, self.footprint.corners()))

    def settled(self, window: float, dt: float) -> bool:
        """The run is over: a standing scene, the chair at rest for ``window`` seconds within
        1 mm of where it was (the remaining ticks cannot change the measures)."""
        if self.crowd.moving:
            return False
        k = int(round(window / dt))
        if len(self.rows.get("x", ())) <= k:
            return False
        x, y = np.asarray(self.rows["x"][-k:]), np.asarray(self.rows["y"][-k:])
        u = np.abs(np.asarray(self.rows["v"][-k:])) + np.abs(np.asarray(self.rows["omega"][-k:]))
        return bool(np.hypot(x[-1] - x[0], y[-1] - y[0]) < 1e-3 and np.max(u) < 2e-3)

    def metrics(self) -> dict:
        """Measures of the run: ``min_distance_people`` [m] (footprint to the people's 0.25 m
        discs), ``people_collisions`` (contact events with them), ``social_encroachments``
        (entries into personal spaces or O-spaces), ``intimate_entries`` (of the footprint into
        Hall's 0.45 m zone of anyone), ``o_space_entries``, and the joining measures at the
        end: distance to the meeting point, facing error, heading error along a walking group's
        motion, |Z_h - Z_h*|, |X_h|, |L_h - L_h*|, ``joined`` (within ``JOIN_TOLERANCE``: 0.1 m
        and 5 degrees of facing, or of heading along a walking group's motion) and
        ``time_to_join`` (from when on it stays so), path length, and whether the whole group stayed in the field of
        view after the first time it was in it (``in_view_after_turn``)."""
        r = {k: np.asarray(v, dtype=float) for k, v in self.rows.items()}
        walking = bool(np.any(self.crowd.groups[0].velocity))
        oriented = r["heading_error"] if walking else r["facing_error"]
        joined = (r["meeting_error"] <= JOIN_TOLERANCE[0]) & (oriented <= JOIN_TOLERANCE[1])
        # the first tick from which the chair stays joined to the end
        settle = int(len(joined) - np.argmin(joined[::-1])) if not joined.all() else 0
        path = float(np.sum(np.hypot(np.diff(r["x"]), np.diff(r["y"]))))
        seen = np.nonzero(r["members_in_view"] > 0)[0]
        kept = bool(seen.size and np.all(r["members_in_view"][seen[0]:] > 0))
        return {
            **self.social_metrics(),
            "meeting_error": float(r["meeting_error"][-1]),
            "facing_error_deg": float(np.rad2deg(r["facing_error"][-1])),
            "heading_error_deg": float(np.rad2deg(r["heading_error"][-1])) if walking else None,
            "z_error": float(r["z_error"][-1]), "x_error": float(r["x_error"][-1]), "l_error": float(r["l_error"][-1]),
            "joined": bool(joined[-1]),
            "time_to_join": float(r["t"][settle]) if joined[-1] else None,
            "path_length": path,
            "in_view_after_turn": kept,
        }


def social_clearance(scene, pose: Array, outline: Array) -> float:
    """The distance from the footprint to the nearest social space, d_A of (7.8) for people
    (7.2.3: the closest pose inside a personal or interaction space): the least signed distance
    of the footprint's ``outline`` points (robot frame) to the boundaries of ``scene``
    (:meth:`planners.social_costs.SocialScene.boundary_distance`), 0 once inside one."""
    if not (scene.n_people or scene.n_groups):
        return np.inf
    d = scene.boundary_distance(footprint_world(pose, outline), 0.0).distance
    return float(max(np.min(d), 0.0))


def footprint_outline(footprint: Footprint, spacing: float) -> Array:
    """Points along the footprint rectangle's edges (robot frame), about ``spacing`` apart:
    outside every space, the nearest point of the footprint to a convex-ish space is on them."""
    c = footprint.corners()
    pts = []
    for a, b in zip(c, np.roll(c, -1, axis=0)):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / spacing)))
        pts.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    return np.vstack(pts)


def footprint_samples(footprint: Footprint, spacing: float) -> Array:
    """Points covering the footprint rectangle (robot frame) on a grid of about ``spacing``,
    boundary included: what the encroachment test checks against the social spaces."""
    c = footprint.corners()
    lo, hi = c.min(axis=0), c.max(axis=0)
    xs = np.linspace(lo[0], hi[0], max(2, int(np.ceil((hi[0] - lo[0]) / spacing)) + 1))
    ys = np.linspace(lo[1], hi[1], max(2, int(np.ceil((hi[1] - lo[1]) / spacing)) + 1))
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def _finite_or_none(x) -> float | None:
    return float(x) if np.isfinite(x) else None


def _entries(flag: Array) -> int:
    """Rising edges of a boolean series (an entry at the first tick counts)."""
    return int(np.sum(flag[1:] & ~flag[:-1]) + (1 if flag.size and flag[0] else 0))


def starts_around(f: FFormation, meeting: MeetingPoint, rng: np.random.Generator, n: int,
                  distance: tuple[float, float] = (3.0, 6.0),
                  spread: float = np.deg2rad(90.0)) -> Array:
    """``n`` random robot starts (x, y, theta) at ``distance`` from the O-space centre C, not
    behind the group: within ``spread`` of the direction from C to the meeting point; any
    heading (the robot may start facing away and has to turn toward the group first)."""
    toward = meeting.pose[:2] - f.o_center
    base = np.arctan2(toward[1], toward[0])
    r = rng.uniform(*distance, n)
    a = base + rng.uniform(-spread, spread, n)
    heading = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([f.o_center[0] + r * np.cos(a), f.o_center[1] + r * np.sin(a), heading])
