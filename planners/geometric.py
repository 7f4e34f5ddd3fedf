"""A geometric OMPL planner with no risk: the baseline Risk-RRT is measured against (issue "Risk-RRT",
item 5).

Each cycle plans afresh a collision-free path of the footprint in SE2 from the robot's pose to the
goal with ``ompl.geometric.RRTConnect`` (or ``RRTstar``), then OMPL's path simplifier, within the
budget; the validity of a pose is that the footprint rectangle meets no wall segment
(``planners.riskrrt.walls.footprint_hits``, exact) and keeps ``margin`` metres between its edge and
every person's body disc as the snapshot has them now (people are static obstacles: no prediction,
no uncertainty, no social spaces); motions are checked every ``resolution`` metres of the SE2
distance. The goal is the goal point at any of ``goal_headings`` headings (an ``ompl.base.
GoalStates``). The path becomes a timed plan by pure pursuit inside the bounds (``planners.
pursuit``), for the same Kanayama tracker as Risk-RRT's branches; pursuit may cut the path's corners
(the path's SE2 headings are not the unicycle's), which the wider ``margin`` allows for, and where it would
come within ``stop_margin`` of a body (or meet a wall), the plan brakes to rest before it (from the
last slot whose brake stays clear).

Degenerate cases, never an error: a person already nearer the start footprint than the margin
keeps, for that cycle, the distance the start has (otherwise the start is invalid and nothing is
planned; no motion then comes nearer), and one already touching it is ignored (the way out is what
is needed); a goal whose every heading is invalid moves toward the start, ``goal_step`` at a
time, to the first point where one is valid; no path within the budget gives a plan that brakes
to rest.

OMPL samples with its own generator (``ompl.util.RNG``), which cannot be handed a numpy
``Generator`` from Python (the bindings expose no state-sampler allocator for the geometric
planners): a run is reproducible only under ``ompl.util.RNG.setSeed`` called once, before any
planning, by the program (``bench/crowds.py`` does), and for a time budget only on a machine as
fast.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from qpctl.references.sources import TimedPlan
from qpctl.robots import Footprint, Limits, Unicycle

from .pursuit import Pursuit, along
from .riskrrt.motion import SlotModel
from .riskrrt.walls import as_segments, footprint_box, footprint_hits

Array = NDArray[np.float64]


def _wheelchair() -> Unicycle:
    return Unicycle()


@dataclass(frozen=True)
class GeometricConfig:
    """Parameters (module docstring): ``planner``; ``margin`` [m] between footprint and bodies
    on the path, ``stop_margin`` [m] on the timed plan;
    ``border`` [m] around the start and goal's bounding box, where poses are sampled;
    ``resolution`` [m] of the motion checks; ``goal_headings``; ``goal_step`` [m]; ``simplify``:
    whether to simplify the path with the remaining budget; ``pursuit``; the ``robot`` (limits and
    footprint)."""

    planner: Literal["rrt_connect", "rrt_star"] = "rrt_connect"
    margin: float = 0.3
    stop_margin: float = 0.05
    border: float = 3.0
    resolution: float = 0.05
    goal_headings: int = 8
    goal_step: float = 0.25
    simplify: bool = True
    pursuit: Pursuit = field(default_factory=Pursuit)
    robot: Unicycle = field(default_factory=_wheelchair)

    def __post_init__(self) -> None:
        if not (0 <= self.stop_margin <= self.margin and self.border > 0 and self.resolution > 0
                and self.goal_headings >= 1 and self.goal_step > 0):
            raise ValueError("geometric: 0 <= stop_margin <= margin, border, resolution, goal_step > 0, "
                             "goal_headings >= 1")

    @property
    def limits(self) -> Limits:
        return self.robot.limits

    @property
    def footprint(self) -> Footprint:
        return self.robot.footprint


class _Obstacles:
    """The validity test of the module docstring, in scalar arithmetic (OMPL calls it per state)."""

    def __init__(self, footprint: Footprint, people: list[tuple[float, float, float]], segments: Array) -> None:
        centre, half = footprint_box(footprint)
        self.cx, self.cy = float(centre[0]), float(centre[1])
        self.hx, self.hy = float(half[0]), float(half[1])
        self.people = people  # (x, y, the distance the footprint must keep from the centre)
        self.segments = segments
        self.footprint = footprint

    def gap(self, x: float, y: float, th: float, px: float, py: float) -> float:
        """The distance from the footprint at (x, y, th) to the point (px, py); 0 inside."""
        c, s = math.cos(th), math.sin(th)
        dx = px - (x + c * self.cx - s * self.cy)
        dy = py - (y + s * self.cx + c * self.cy)
        return math.hypot(max(abs(c * dx + s * dy) - self.hx, 0.0), max(abs(c * dy - s * dx) - self.hy, 0.0))

    def free(self, x: float, y: float, th: float) -> bool:
        for px, py, reach in self.people:
            if self.gap(x, y, th, px, py) < reach:
                return False
        if self.segments.shape[0]:
            return not bool(footprint_hits(self.footprint, np.array([[x, y, th]]), self.segments)[0])
        return True

    def from_start(self, x: float, y: float, th: float) -> _Obstacles:
        """The test for a cycle starting at (x, y, th): a person nearer than their reach keeps the
        reach the start has (a hair less), so the start is valid and no motion comes nearer; one
        touching the footprint is ignored (module docstring)."""
        kept = []
        for px, py, reach in self.people:
            g = self.gap(x, y, th, px, py)
            if g >= reach:
                kept.append((px, py, reach))
            elif g > _START_SLACK:
                kept.append((px, py, g - _START_SLACK))
        return _Obstacles(self.footprint, kept, self.segments)


_START_SLACK = 1e-3  # m: a reach shrunk to the start's gap is this much shorter, so the start is valid


class GeometricPlanner:
    """The planner of the module docstring; a :class:`planners.base.Planner`."""

    def __init__(self, config: GeometricConfig | None = None) -> None:
        self.config = c = config or GeometricConfig()
        self.motion = SlotModel(c.limits, c.pursuit.slot)
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
        self.last_path: Array | None = None

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        c = self.config
        s = np.asarray(state, dtype=float).reshape(-1)
        g = np.asarray(goal, dtype=float).reshape(-1)[:2]
        if s.size not in (3, 5) or not np.all(np.isfinite(s)) or not np.all(np.isfinite(g)):
            raise ValueError("geometric: the state must be a finite [x, y, theta] or [x, y, theta, v, omega]")
        if not (budget >= 0 and math.isfinite(budget)):
            raise ValueError("geometric: the budget must be finite and >= 0")
        start = (float(s[0]), float(s[1]), _so2(float(s[2])),
                 float(s[3]) if s.size == 5 else 0.0, float(s[4]) if s.size == 5 else 0.0)
        t0 = float(snapshot["t"])
        obstacles = self._obstacles(snapshot, c.margin).from_start(*start[:3])
        path = self._path(start, g, obstacles, budget)
        self.last_path = path
        if path is None:
            return self._brake(start, t0)
        keep = self._obstacles(snapshot, c.stop_margin).from_start(*start[:3])
        return self._stop_short(along(c.pursuit, self.motion, start, path, t0, "geometric"), start, keep)

    def _obstacles(self, snapshot, margin: float) -> _Obstacles:
        people = snapshot.get("people")
        rows = [] if people is None else [(float(p[0]), float(p[1]), float(r) + margin)
                                         for p, r in zip(people.positions, people.radii)]
        return _Obstacles(self.config.footprint, rows, as_segments(snapshot.get("segments", np.zeros((0, 4)))))

    def _goal_poses(self, start, goal: Array, obstacles: _Obstacles) -> list[tuple[float, float, float]]:
        """Valid goal poses at the goal point, or at the first point toward the start with one."""
        c = self.config
        d = float(np.hypot(goal[0] - start[0], goal[1] - start[1]))
        unit = (np.array([start[0], start[1]]) - goal) / d if d > 0 else np.zeros(2)
        headings = [_so2(2 * math.pi * k / c.goal_headings) for k in range(c.goal_headings)]
        for back in np.arange(0.0, d + c.goal_step, c.goal_step):
            x, y = (goal + min(back, d) * unit).tolist()
            poses = [(x, y, h) for h in headings if obstacles.free(x, y, h)]
            if poses:
                return poses
        return []

    def _path(self, start, goal: Array, obstacles: _Obstacles, budget: float) -> Array | None:
        c = self.config
        goals = self._goal_poses(start, goal, obstacles)
        if not goals:
            return None
        space = ob.SE2StateSpace()
        xs = [start[0]] + [p[0] for p in goals]
        ys = [start[1]] + [p[1] for p in goals]
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, min(xs) - c.border)
        bounds.setHigh(0, max(xs) + c.border)
        bounds.setLow(1, min(ys) - c.border)
        bounds.setHigh(1, max(ys) + c.border)
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(lambda st: obstacles.free(st.getX(), st.getY(), st.getYaw()))
        si = setup.getSpaceInformation()
        si.setStateValidityCheckingResolution(c.resolution / space.getMaximumExtent())
        root = space.allocState()
        root.setXY(start[0], start[1])
        root.setYaw(start[2])
        setup.setStartState(root)
        target = ob.GoalStates(si)
        for x, y, h in goals:
            st = space.allocState()
            st.setXY(x, y)
            st.setYaw(h)
            target.addState(st)
        setup.setGoal(target)
        planner = og.RRTConnect(si) if c.planner == "rrt_connect" else og.RRTstar(si)
        setup.setPlanner(planner)
        started = time.perf_counter()
        solved = setup.solve(max(budget, 1e-3))
        if not (solved and setup.haveExactSolutionPath()):
            return None
        if c.simplify:
            setup.simplifySolution(max(budget - (time.perf_counter() - started), 0.0))
        path = setup.getSolutionPath()
        return np.array([[path.getState(i).getX(), path.getState(i).getY()] for i in range(path.getStateCount())])

    def _brake(self, start, t0: float) -> TimedPlan:
        ends = [start] + self.motion.brake(start)
        poses = np.array([e[:3] for e in ends], dtype=float)
        commands = np.array([e[3:] for e in ends[1:]], dtype=float)
        return TimedPlan(t0, self.config.pursuit.slot, commands, 1.0, "geometric", poses)

    def _stop_short(self, plan: TimedPlan, start, obstacles: _Obstacles) -> TimedPlan:
        """The plan, or, when pursuit cuts a corner into an obstacle, the plan up to the last slot
        from which braking at the rate bounds stays clear, then that brake (from the start: a brake)."""
        bad = next((k for k, q in enumerate(plan.poses) if not obstacles.free(*q)), None)
        if bad is None:
            return plan
        for j in range(bad - 1, 0, -1):
            tail = self.motion.brake((*plan.poses[j], *plan.commands[j - 1]))  # arriving at pose j
            if all(obstacles.free(*e[:3]) for e in tail):
                poses = np.vstack([plan.poses[: j + 1], [e[:3] for e in tail]])
                commands = np.vstack([plan.commands[:j], [e[3:] for e in tail]])
                return TimedPlan(plan.t0, plan.dt, commands, 1.0, plan.source, poses)
        return self._brake(start, plan.t0)


def _so2(angle: float) -> float:
    """The angle in [-pi, pi), OMPL's SO2 bounds (pi itself is out of them)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
