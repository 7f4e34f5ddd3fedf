"""The intention loop of a navigation run (issue 11, thesis 7.2): the user's joystick -> a
predicted short-term goal -> a planner's plan toward it -> the controller's reference, weighted
by the confidence P_g.

Each tick the predictor (:class:`intent.goals.ShortTermGoalPredictor`, 7.2.2 / 8.5.2, or the
hindsight-optimisation baseline :class:`intent.hindsight.HindsightPredictor`) reads the chair's
pose and the joystick command; its goal goes to the planner through the
:class:`planners.base.Planner` protocol (:class:`planners.goto.GoToGoal`), replanned every
``planner.period`` seconds and on every new goal (with the scenario's ``planner`` block,
Risk-RRT in its receding loop plans toward the goal instead: :mod:`sim.planning`, around the
walls, the door frames and people); the plan carries P_g (``TimedPlan.confidence``,
1 with ``confidence: one``) and the goal's posterior margin, and reaches the controller as the
observation's reference (:class:`qpctl.references.TrackedPlan` samples it each tick), where P_g
scales the assistance in one place (:func:`qpctl.references.reference.weigh`) and the
``policy_blend`` mode thresholds the margin. Without a goal (the predictor has none yet), and
while the stick is released (within the predictor's deadband: the bayes predictor keeps its goal
for later, but there is no intention now to assist, and a chair must not drive off on its own),
there is no reference: the user drives alone (the controller's fault ``no_robot_command``).

Known goals: every door, at the centre of its gap on the wall line, facing out of the corridor;
every group's meeting point (6.3, :func:`intent.goals.meeting_goals`, with the clearance the
group-joining task keeps from the O-space), where the group is at this tick and on the side
nearest the chair; the scenario's own ``poses``. The hindsight baseline's goal set is fixed, as
in ADA: the meeting points where the groups stand at t = 0, seen from the start. Random goals of
the bayes predictor lie only where the chair can be (:class:`planners.free_space.ChairFreeSpace`:
walls, personal spaces and O-spaces, line of sight).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from intent.base import ShortTermGoal, Surroundings
from intent.goals import (CostLikelihood, DirectionLikelihood, FittedDirectionLikelihood, GoalParams,
                          ShortTermGoalPredictor, meeting_goals, stick_released)
from intent.hindsight import HindsightParams, HindsightPredictor
from intent.irl import FeatureMap, LinearCost
from planners.base import Planner
from planners.free_space import ChairFreeSpace
from planners.goto import GoToGoal
from planners.social_costs import InteractionSpace, PersonalSpace, SocialScene, social_scene
from qpctl.references import Reference, TrackedPlan
from qpctl.robots import Footprint, Unicycle
from qpctl.sharing.policy import posterior_margin

from .config import ConfigError, IntentionSpec
from .humans import Crowd, join_clearance
from .planning import PlannerLoop
from .world import World

Array = NDArray[np.float64]

# trajectory.csv columns of a run with intention (docs/outputs.md)
INTENT_COLUMNS = ("goal_x", "goal_y", "goal_theta", "goal_confidence", "goal_margin", "goal_known",
                  "goal_candidates", "goal_event")
INTENT_STREAM = 11  # the intention's generator: default_rng([seed, INTENT_STREAM]), apart from the users'
PLAN_EPS = 1e-9  # s: a plan due at this tick within rounding is due


def door_goals(world: World) -> Array:
    """(k, 3) the doors as known goals: the centre of each gap on its wall line, facing out."""
    return np.array([[d.at, d.wall_y, d.normal_heading] for d in world.doors], dtype=float).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class IntentionSetup:
    """What a run's intention loop is built from (checked at load): the spec, the fixed known
    goals (doors and poses), whether the groups' meeting points are goals and with what
    clearance, the predictors' parameters, the likelihood, the planner and its period."""

    spec: IntentionSpec
    fixed_goals: Array
    meeting_clearance: float | None  # None: the meeting points are not goals
    footprint: Footprint
    walls: Array
    goal_params: GoalParams | None
    hindsight: HindsightParams | None
    planner: GoToGoal
    period: float
    limits: tuple[Array, Array]  # the commands of full reverse / right and full forward / left deflection

    @property
    def likelihood(self):
        s = self.spec
        if s.likelihood == "learned":
            return CostLikelihood(LinearCost(np.array(s.theta), FeatureMap()))
        return FittedDirectionLikelihood() if s.likelihood == "fitted" else DirectionLikelihood()


def build_intention(spec: IntentionSpec, world: World, robot: Unicycle, dt: float, n_groups: int) -> IntentionSetup:
    """The setup of ``spec`` for a run in ``world`` (with ``n_groups`` groups) with ``robot`` at
    period ``dt``; a value the predictor refuses (r_min >= r_max, ...) or a hindsight baseline
    without known goals is a :class:`ConfigError` naming ``intention``."""
    fixed = np.vstack([door_goals(world) if spec.goals.doors else np.zeros((0, 3)),
                       np.asarray(spec.goals.poses, dtype=float).reshape(-1, 3)])
    if spec.predictor == "hindsight" and not len(fixed) and not (spec.goals.meeting_points and n_groups):
        raise ConfigError("intention: the hindsight predictor needs known goals (doors, meeting points or poses)")
    p = spec.predictor_params()
    lim = robot.limits
    try:
        if spec.predictor == "bayes":
            given = {k: v for k, v in p.model_dump().items() if k not in ("u_min", "u_max")}
            goal_params = GoalParams(**given, u_min=np.array(p.u_min or lim.u_min),
                                     u_max=np.array(p.u_max or lim.u_max))
            hindsight = None
        else:
            goal_params = None
            hindsight = HindsightParams(v_max=float(lim.u_max[0]), v_reverse=float(-lim.u_min[0]),
                                        omega_max=float(lim.u_max[1]), dt=dt, beta=p.beta, max_prob=p.max_prob)
    except ValueError as exc:
        raise ConfigError(f"intention.params: {exc}") from None
    pl = spec.planner
    planner = GoToGoal(speed=pl.speed, k_v=pl.k_v, k_w=pl.k_w, dt=dt, horizon=pl.horizon)
    clearance = join_clearance(robot.footprint) if spec.goals.meeting_points else None
    stick = (goal_params.u_min, goal_params.u_max) if goal_params is not None else (lim.u_min, lim.u_max)
    return IntentionSetup(spec, fixed, clearance, robot.footprint, world.segments, goal_params, hindsight,
                          planner, pl.period, stick)


def crowd_scene(crowd: Crowd, personal: PersonalSpace, interaction: InteractionSpace) -> SocialScene:
    """The social spaces of everyone where they are now (individuals and walkers with their
    velocities, the groups' F-formations, those replayed: alone, or in their walking groups at
    the members' mean velocity): a scene at its own t = 0."""
    n_static = len(crowd.static)
    walkers = np.array([w.pose() for w in crowd.walkers]).reshape(-1, 3)
    people = [crowd.static.reshape(-1, 3), walkers]
    velocities = [np.zeros((n_static, 2)), np.array([w.velocity() for w in crowd.walkers]).reshape(-1, 2)]
    groups = [g.formation() for g in crowd.groups]
    group_velocities = [g.velocity for g in crowd.groups]
    if crowd.replayed is not None:
        alone, formations, moving = crowd.replayed.split()
        people.append(alone.poses)
        velocities.append(alone.velocities)
        groups += formations
        group_velocities += list(moving)
    return social_scene(np.vstack(people), np.vstack(velocities), groups, np.array(group_velocities).reshape(-1, 2),
                        personal=personal, interaction=interaction)


@dataclass(frozen=True)
class Prediction:
    """One tick of the loop: the goal and the reference the controller gets (None: no goal)."""

    goal: ShortTermGoal
    reference: Reference | None
    faults: tuple[str, ...] = ()  # the planner's (sim.planning: planner_failed:...)

    @property
    def has_goal(self) -> bool:
        return self.goal.index >= 0

    def margin(self) -> float:
        return posterior_margin(self.goal.posterior, self.goal.index) if self.has_goal else 0.0

    def row(self) -> dict:
        """The INTENT_COLUMNS of this tick (NaN where there is no goal)."""
        g = self.goal
        pose = g.pose if self.has_goal else np.full(3, np.nan)
        known = float(g.known[g.index]) if self.has_goal and g.known is not None else np.nan
        n = 0 if g.candidates is None or not self.has_goal else len(g.candidates)
        return {"goal_x": pose[0], "goal_y": pose[1], "goal_theta": pose[2], "goal_confidence": g.confidence,
                "goal_margin": self.margin(), "goal_known": known, "goal_candidates": float(n), "goal_event": g.event}


class IntentionLoop:
    """A run's predictor, planner and tracked plan (module docstring); one :meth:`step` per tick."""

    def __init__(self, setup: IntentionSetup, rng: np.random.Generator, crowd: Crowd | None, start: Array,
                 planner: Planner | None = None, planning: PlannerLoop | None = None) -> None:
        self.setup, self.crowd = setup, crowd
        self.planner = planner or setup.planner
        self.planning = planning  # the scenario's planner block (Risk-RRT) plans toward the goal instead
        self.tracked = TrackedPlan()
        self.goal: Array | None = None  # the goal the current plan leads to
        if setup.goal_params is not None:
            self.predictor = ShortTermGoalPredictor(setup.goal_params, rng, setup.likelihood)
        else:
            self.predictor = HindsightPredictor(self.known_goals(start), setup.hindsight)

    def released(self, v_op: Array) -> bool:
        """The stick is within the deadband (no direction: GoalParams.deadband, the bayes
        predictor's, or its default for the baseline)."""
        s = self.setup
        p = s.goal_params or GoalParams()
        lim = s.limits
        return stick_released(v_op, lim[0], lim[1], p.deadband)

    def known_goals(self, pose: Array) -> Array:
        """The known goals at this tick seen from ``pose`` (module docstring)."""
        s = self.setup
        if s.meeting_clearance is None or self.crowd is None or not self.crowd.groups:
            return s.fixed_goals
        meeting = meeting_goals([g.formation() for g in self.crowd.groups], pose, s.meeting_clearance)
        return np.vstack([s.fixed_goals, meeting])

    def step(self, t: float, pose: Array, v_op: Array, social: SocialScene | None, k: int = 0,
             u_prev: Array | None = None) -> Prediction:
        """Tick ``k`` at ``t``; ``u_prev``, the command sent last tick, is what Risk-RRT plans
        from (None: at rest)."""
        s = self.setup
        if s.goal_params is not None:
            free = ChairFreeSpace(s.footprint, s.walls, social)
            goal = self.predictor.predict(pose, v_op, Surroundings(t, self.known_goals(pose), free))
        else:
            goal = self.predictor.predict(pose, v_op)
        out = Prediction(goal, None)
        if not out.has_goal:
            self.tracked.plan, self.goal = None, None
            if self.planning is not None:
                self.planning.stop()
            return out
        if self.released(v_op):
            return out
        if self.planning is not None:
            return self.planned(out, k, t, pose, np.zeros(2) if u_prev is None else u_prev, social)
        plan = self.tracked.plan
        if plan is None or self.goal is None or not np.array_equal(self.goal, goal.pose) \
                or t - plan.t0 >= s.period - PLAN_EPS:
            plan = self.planner.plan(pose, goal.pose, {"t": t}, s.period)
            self.goal = goal.pose.copy()
        self.tracked.plan = replace(plan, confidence=self.confidence(goal), margin=out.margin(), source="intention")
        return replace(out, reference=self.tracked.plan.sample(t))

    def confidence(self, goal: ShortTermGoal) -> float:
        """What weighs the assistance: the goal's P_g, or 1 with ``confidence: one``."""
        return 1.0 if self.setup.spec.confidence == "one" else goal.confidence

    def planned(self, out: Prediction, k: int, t: float, pose: Array, u_prev: Array,
                social: SocialScene | None) -> Prediction:
        """Risk-RRT's tracked plan toward the predicted goal (:class:`sim.planning.PlannerLoop`,
        replanned every period and on every new goal), weighed by the goal's P_g."""
        self.planning.retarget(out.goal.pose)
        ref, faults = self.planning.step(k, t, pose, u_prev, social)
        if ref is not None:
            ref = replace(ref, confidence=self.confidence(out.goal), margin=out.margin(), source="intention")
        return replace(out, reference=ref, faults=faults)
