"""A crowd episode: the chair crossing replayed real pedestrians between two points, any
:class:`planners.base.Planner` planning at its own rate, the Kanayama tracker (``planners.riskrrt.
tracking``) turning each plan into commands within the bounds, and the chair integrated exactly
(``qpctl.robots.Unicycle.integrate``). The people are replayed (``replay``): they do not react.

The loop, at the control period ``dt``: every ``period`` seconds the planner gets the chair's state
[x, y, theta, v, omega], the goal and a snapshot of the people within ``sensing_range`` of the
footprint as a tracker would hand them over (``planners.riskrrt.tracked_people``: the replayed
positions and velocities with the tracker's standard deviations, walking groups as F-formations),
and ``budget`` seconds. It runs in this process, so the simulated clock does not depend on the
machine: the plan planned from the snapshot at t reaches the tracker ceil(budget / dt) ticks later
(at least one), as it would from a planner in its own process (``planners.process``; the hold and
the tracker are ``planners.receding.DelayedTracker``). Until the
first plan arrives, or whenever the tracker has nothing (no plan, a plan not started), the command
brakes at the rate bounds (``Limits.decelerate``, the safe command). The episode ends when the
reference point comes within ``tolerance`` of the goal, or at the crossing's time limit.

``snapshot`` is the one format every planner here reads: a mapping with ``t`` [s], ``people``
(``planners.riskrrt.People``) and ``segments`` (M, 4), the loop's walls ``[x1, y1, x2, y2]``.

``crossings`` draws seeded episodes on a ``Route`` of a scene: start and goal near the route's two
ends (either way round), the start time where the crowd is there and nobody stands at the start.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planners.base import Planner
from planners.receding import DelayedTracker, Schedule
from planners.riskrrt.prediction import tracked_people
from qpctl.robots import Unicycle

from .measures import Trace, people_distances
from .replay import CrowdReplay, PeopleAt

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Loop:
    """The closed loop's constants (module docstring): control period ``dt`` [s], goal
    ``tolerance`` [m], ``sensing_range`` [m] (footprint to person), the tracker's
    ``position_sigma`` [m] and ``velocity_sigma`` [m/s], the ``robot``, and the static ``walls``
    as segments ``(x1, y1, x2, y2)`` (none in ETH/UCY: their obstacle maps are images)."""

    dt: float = 0.05
    tolerance: float = 0.5
    sensing_range: float = 8.0
    position_sigma: float = 0.1
    velocity_sigma: float = 0.2
    robot: Unicycle = field(default_factory=Unicycle)
    walls: tuple[tuple[float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if not (self.dt > 0 and self.tolerance > 0 and self.sensing_range > 0):
            raise ValueError("loop: dt, tolerance and sensing_range must be positive")


@dataclass(frozen=True)
class Crossing:
    """One episode in ``scene``: from ``start`` (x, y, theta) at rest at time ``t0`` to ``goal``
    (x, y) within ``limit`` seconds; ``seed`` seeds the planner's generator."""

    scene: str
    seed: int
    start: tuple[float, float, float]
    goal: tuple[float, float]
    t0: float
    limit: float


@dataclass(frozen=True)
class Route:
    """Episodes of a scene run between the points ``a`` and ``b`` (either way), each end moved by
    up to ``jitter`` metres along each axis. An episode starts at a time when at least
    ``min_people`` people stand within ``crowd_width`` of the segment a-b and nobody within
    ``clear_start`` of the chair's footprint, and may take ``slack`` times the straight drive at
    full speed plus ``extra`` seconds."""

    a: tuple[float, float]
    b: tuple[float, float]
    jitter: float = 0.5
    min_people: int = 3
    crowd_width: float = 3.0
    clear_start: float = 1.5
    slack: float = 3.0
    extra: float = 10.0


def snapshot(people: PeopleAt, pose: Array, t: float, loop: Loop) -> dict[str, Any]:
    """What the planner sees at ``t`` from the chair at ``pose`` (module docstring)."""
    seen = people.subset(people_distances(loop.robot.footprint, pose, people.positions) <= loop.sensing_range)
    formations, member_of = seen.formations()
    tracked = tracked_people(seen.poses, seen.velocities, position_sigma=loop.position_sigma,
                             velocity_sigma=loop.velocity_sigma, member_of=member_of, groups=formations)
    return {"t": float(t), "people": tracked, "segments": np.array(loop.walls, dtype=float).reshape(-1, 4)}


def run(planner: Planner, schedule: Schedule, replay: CrowdReplay, crossing: Crossing, loop: Loop) -> Trace:
    """The closed loop of the module docstring; returns the trace."""
    robot, dt = loop.robot, loop.dt
    goal = np.asarray(crossing.goal, dtype=float)
    delayed = DelayedTracker(schedule, dt, robot.limits)
    pose, u = np.asarray(crossing.start, dtype=float), np.zeros(2)
    poses, commands, seconds = [pose], [], []
    ticks = int(math.ceil(crossing.limit / dt - 1e-9))
    for k in range(ticks):
        t = crossing.t0 + k * dt
        if delayed.due(k):
            snap = snapshot(replay.at(t), pose, t, loop)
            started = time.perf_counter()
            plan = planner.plan(np.concatenate([pose, u]), goal, snap, schedule.budget)
            seconds.append(time.perf_counter() - started)
            delayed.submit(k, plan)
        out = delayed.command(k, pose, t, u)
        u = robot.limits.decelerate(u, dt) if out is None or not np.all(np.isfinite(out[0])) else out[0]
        pose = robot.integrate(pose, u, dt)
        poses.append(pose)
        commands.append(u)
        if math.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= loop.tolerance:
            break
    n = len(commands)
    return Trace(times=crossing.t0 + dt * np.arange(n + 1), poses=np.array(poses), commands=np.array(commands),
                 goal=goal, plan_seconds=tuple(seconds))


def crossings(replay: CrowdReplay, route: Route, count: int, rng: np.random.Generator, loop: Loop,
              max_tries: int = 10_000) -> list[Crossing]:
    """``count`` episodes on ``route`` (``Route``), drawn with ``rng``; the planner seeds are drawn
    too. Raises when the scene has no time that fits."""
    v_max = float(loop.robot.limits.u_max[0])
    a, b = np.asarray(route.a, dtype=float), np.asarray(route.b, dtype=float)
    t_first, t_last = replay.span
    out: list[Crossing] = []
    for _ in range(max_tries):
        if len(out) == count:
            return out
        ends = (a, b) if rng.random() < 0.5 else (b, a)
        start, goal = (e + rng.uniform(-route.jitter, route.jitter, 2) for e in ends)
        heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
        limit = route.slack * float(np.hypot(*(goal - start))) / v_max + route.extra
        if t_last - limit <= t_first:
            break
        t0 = float(rng.uniform(t_first, t_last - limit))
        seed = int(rng.integers(2**31))
        pose = np.array([start[0], start[1], heading])
        people = replay.at(t0)
        if (np.any(people_distances(loop.robot.footprint, pose, people.positions) < route.clear_start)
                or _near_segment(people.positions, a, b, route.crowd_width) < route.min_people):
            continue
        out.append(Crossing(replay.name, seed, (float(start[0]), float(start[1]), heading),
                            (float(goal[0]), float(goal[1])), t0, limit))
    if len(out) < count:
        raise ValueError(f"crossings: only {len(out)} of {count} episodes fit in {replay.name!r}")
    return out


def _near_segment(points: Array, a: Array, b: Array, width: float) -> int:
    ab = b - a
    s = np.clip((points - a) @ ab / float(ab @ ab), 0.0, 1.0)
    return int(np.sum(np.hypot(*(points - (a + s[:, None] * ab)).T) <= width))
