"""A navigation run's planner (issue 12): Risk-RRT (thesis 5.3.3, Algorithm 1) plans from
``robot.start`` to ``user.goal`` in a receding loop, and the Kanayama tracker turns its plan into
the reference v_r of (7.7) that the controller gets as ``Observation.reference``. With an
``intention`` block too, it plans toward the predicted short-term goal instead, replanned on every
new goal (``sim.intention``: the design card's loop, joystick -> goal -> Risk-RRT -> sharing).

The planner runs in this process with a fixed number of RRT iterations per cycle
(``RiskRRT.solve(..., iterations=n)``), so a run is reproducible from the scenario's seed and does
not depend on the machine; the plan planned from the snapshot at t reaches the tracker
ceil(budget / dt) ticks later (``planners.receding.DelayedTracker``, shared with the crowd
episodes of ``planners.crowds.episode``), as from a planner in its own process. The snapshot: the
world's wall segments (doors are gaps, their frames the segments' ends), and, in a world with
people, everyone where they are now with their velocities and the groups' F-formations, as a
tracker would report them (``planners.riskrrt.people_from_scene``). The planner plans with the
robot's footprint and bounds, and with the social spaces the simulator measures encroachments
with (``configs/social.yaml``).

If the planner raises, the run goes on without its plans (the plan in use and those on their way
are dropped): there is no reference, so the controller leaves the user in control under the
safety levels (its fault ``no_robot_command``), and the tick's faults name the planner
(``planner_failed:riskrrt:<error>``). The next cycle tries again; a planner that fails for good
leaves nothing behind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planners.receding import DelayedTracker, Schedule
from planners.riskrrt.planner import RiskRRT, RiskRRTConfig
from planners.riskrrt.prediction import people_from_scene
from planners.riskrrt.risk import RiskModel
from planners.social_costs import InteractionSpace, PersonalSpace, SocialScene
from qpctl.references import Reference
from qpctl.robots import Unicycle

from .config import NavigationPlannerSpec

Array = NDArray[np.float64]

PLANNER_STREAM = 12  # the planner's generator: default_rng([seed, PLANNER_STREAM]), apart from the users'
# The wall margin of a shared mode's planner (a planner block without wall_margin). The margin is
# the tracker's allowance: in mode autonomous the chair drives the tracked plan, and RiskModel's
# default keeps it off the doorposts (scripts/eval_doors.py: no touch in 120 runs, one without).
# In a shared mode the command sent is the blend (7.7), not the plan, and the QP modes' safety
# levels hold the footprint off the walls on every tick: there the margin only took room, and 12
# of 120 `qp` runs on 0.9 and 1.0 m doors were still in the doorway after 60 s, partly through it
# (none with no margin; none touched either way).
SHARED_WALL_MARGIN = 0.0


@dataclass(frozen=True, eq=False)
class PlannerSetup:
    """What a run's planner loop is built from (checked at load): the spec, the planner's
    configuration (the robot's footprint and bounds), the walls and the control period."""

    spec: NavigationPlannerSpec
    config: RiskRRTConfig
    segments: Array
    dt: float

    @property
    def schedule(self) -> Schedule:
        return Schedule(self.spec.period, self.spec.budget)


def build_planner(spec: NavigationPlannerSpec, segments: Array, robot: Unicycle, dt: float,
                  personal: PersonalSpace | None = None, interaction: InteractionSpace | None = None,
                  autonomous: bool = True) -> PlannerSetup:
    """The setup of ``spec`` for ``robot`` among the wall ``segments`` at control period ``dt``;
    ``personal`` and ``interaction``: the social spaces of a run with people (None: the planner's
    defaults, which matter only with people); ``autonomous``: whether the chair drives the plan
    alone (mode autonomous), which sets the wall margin the spec leaves open
    (``SHARED_WALL_MARGIN`` otherwise)."""
    spaces = {k: v for k, v in (("personal", personal), ("interaction", interaction)) if v is not None}
    margin = spec.wall_margin if spec.wall_margin is not None else (None if autonomous else SHARED_WALL_MARGIN)
    if margin is not None:
        spaces["wall_margin"] = margin
    risk = RiskModel(footprint=robot.footprint, social="cost", **spaces)
    config = RiskRRTConfig(limits=robot.limits, risk=risk)
    return PlannerSetup(spec, config, np.asarray(segments, dtype=float).reshape(-1, 4), dt)


class PlannerLoop:
    """A run's planner, its delayed tracker and the goal; one :meth:`step` per tick."""

    def __init__(self, setup: PlannerSetup, goal: Array, rng: np.random.Generator,
                 planner: RiskRRT | None = None) -> None:
        self.setup = setup
        self.goal = np.asarray(goal, dtype=float)
        self.planner = planner or RiskRRT(setup.config, rng=rng)
        self.delayed = DelayedTracker(setup.schedule, setup.dt, setup.config.limits)
        self.name = setup.spec.name
        self.replan = False  # plan on the next step, off the period's grid (a new goal)

    def retarget(self, goal: Array) -> None:
        """Plan toward ``goal`` from the next step on (the intention's predicted goal); the plan
        in use is tracked until the new one arrives."""
        goal = np.asarray(goal, dtype=float)
        if goal.shape != self.goal.shape or not np.array_equal(goal, self.goal):
            self.goal, self.replan = goal.copy(), True

    def stop(self) -> None:
        """No goal to plan toward: the plans are dropped, and the next goal is planned at once."""
        self.delayed.drop()
        self.replan = True

    def step(self, k: int, t: float, pose: Array, u_prev: Array,
             social: SocialScene | None = None) -> tuple[Reference | None, tuple[str, ...]]:
        """Tick k at time t from ``pose`` after the command ``u_prev``: plan when due (from this
        snapshot), then the tracked reference (None: no plan in use) and the tick's faults."""
        faults: list[str] = []
        state = np.concatenate([np.asarray(pose, dtype=float)[:3], np.asarray(u_prev, dtype=float)[:2]])
        if self.delayed.due(k) or self.replan:
            self.replan = False
            try:
                cycle = self.planner.solve(state, self.goal, self.snapshot(t, social), self.setup.spec.budget,
                                           iterations=self.setup.spec.iterations)
                self.delayed.submit(k, cycle.plan)
            except Exception as exc:  # noqa: BLE001 - any failure of the planner is a fault, not a crash
                self.delayed.drop()
                faults.append(f"planner_failed:{self.name}:{type(exc).__name__}")
        out = self.delayed.command(k, pose, t, u_prev)
        if out is None or not np.all(np.isfinite(out[0])):
            return None, tuple(faults)
        u, stamp = out
        plan = self.delayed.plan
        return Reference(u, stamp, plan.confidence, f"{self.name}_tracked", plan.dt), tuple(faults)

    def snapshot(self, t: float, social: SocialScene | None) -> dict:
        """What the planner sees at t (module docstring)."""
        snap = {"t": float(t), "segments": self.setup.segments}
        if social is not None:
            snap["people"] = people_from_scene(social)
        return snap
