"""Risk-RRT (thesis 5.3.3, Algorithm 1; Fulgenzi et al. 2010 [FSLT10], Rios-Martinez et al. 2011
[RMSL11]) on OMPL's control planners: a time-indexed tree grown for a fixed time budget per cycle,
biased toward the goal, whose best branch (by probability of success and distance to the goal, J of
``tree``) is the plan.

The tree. ``ompl.control.RRT`` grows states of the compound space

    SE2 (x, y, theta)  +  (v, omega)  +  time  +  probability of success  +  node id,

success of weight 0 in the distance (nearest neighbours see the position, the heading with
``heading_weight`` and the velocity with ``velocity_weight``; the time weighs 1 mm/s, only to break
ties between nodes at one pose, ``_TIME_TIE``, and the id 1 nm per node, ``_ID_TIE``, for nodes
that are equal: children of one parent whose commands saturate at the rate bounds). An edge is ``edge_steps`` node steps
of ``step`` seconds, each of ``slots`` command slots; the propagator follows a commanded velocity
within the velocity box and the acceleration bound slot by slot (``motion``), so every branch
respects both, and wraps the yaw (an unwrapped one breaks OMPL's SO2 distance and its nearest
neighbours, ``../shared/notes/ompl-python.md``).

Sampling and steering. OMPL's Python bindings cannot make control RRT steer toward its samples: the
directed control sampler draws one random control (``SimpleDirectedControlSampler`` and its number
of control samples are not exposed, nor is a state sampler allocator), and random controls give a
tree that random-walks near its root. So the samples come from a sampleable goal region
(``_Sampler``, a Python ``ompl.base.GoalSampleableRegion``) with RRT's own goal bias set to 1: it
draws the goal with probability ``goal_bias``, otherwise a uniform state of the ``Window`` (at
full speed with probability ``cruise_share``, else at a uniform speed), from the numpy
``Generator`` given to the planner, and remembers it; the propagator steers from the nearest node
toward that sample (``motion.steer``: the RRT steering function) or, with probability
``goal_steer``, toward the goal, and ignores OMPL's random control. OMPL still owns the tree, the
nearest-neighbour search and the RRT loop; every random draw is the planner's own, so with
``solve(..., iterations=n)`` (a count in place of a time) the tree is reproducible from the
generator's seed.

Risk. ``tree.NodeTable`` records the nodes and evaluates their risk with ``risk.node_risk`` against
the prediction at each node's time, in batches of ``batch`` nodes between rounds of ``solve`` (one
numpy call costs about as much for one pose as for hundreds: 1.4-2.5 ms, measured). A state's
success slot holds an upper bound of its own: its nearest evaluated ancestor's probability of
success (which never grows along a branch) times ``bound.SuccessBound``'s cheap bound for the steps
since; the propagator refuses a step whose bound is below ``min_success`` or whose node would be
an obstacle (``max_node_risk``: with the social spaces as probabilities, inside a personal space,
at once), that leaves the window or passes the horizon. So a node found in collision or too risky
has no children once its batch is evaluated, and no node is chosen before it is evaluated.

Social spaces: a cost by default. 5.3.3 takes them as virtual obstacles whose occupancy is a
probability of collision (``RiskModel(social="probability")``, kept). Among real crowds
(``bench/crowds.py``, ETH/UCY) that makes every branch through a flow of people die within a few
node steps, the planner stops where it stands, and the people, who do not stop for it, walk into
it (on the tuning scene, hotel: 13 of 16 contacts with the chair stopped, 7 of 15 episodes with a
contact). The default takes the probability of success from physical collisions only and the social
spaces as the branch's discomfort in the cost J (``risk``, ``tree``: its integral over the branch,
``discomfort="integral"``, or its maximum, ``"max"``, weighed by ``weights.social``).

Short-sighted branches: a branch alive at its end may lead only into collisions (too late to stop
or turn). With ``lookahead``, the chosen branch must stay alive that long or end at the goal; when
none does, the branch likeliest to survive the lookahead is chosen, not a brake where the chair
stands (``tree.NodeTable.safest``).

Seed chains. Before growing, these chains from the root are evaluated in one batch and added, each
up to its first dead node, as extra start states of the tree: the last chosen branch replayed
(``seed_branch``, below); the stop (brake, then stand until the horizon), so that staying competes
with its own risk; the fan, full-speed steering toward via points ``fan`` metres to the left of the
line to the goal at ``fan_at`` of the way, then to the goal (the tree alone finds the way around a
person rarely within a budget of ~1000 iterations; ``Cycle.chosen`` and ``bench/riskrrt.py`` say
where the chosen branch ends); with ``turn_drive``, the turn in place to face the goal and the
straight drive to it (``way_in.turn_drive_chain``): a goal 0.6 m away at 80 degrees to the side
was otherwise reached by a 4 m loop (the fan orbits such a goal, the tree drew nothing better).

Rotate-translate-rotate chains (``rtr``). Where walls leave the goal only a narrow approach lane,
more seed chains turn in place, drive to a via point on the lane, turn to face the goal and drive in,
and a node's distance to the goal in (J) follows that way in (``way_in``).

The budget. OMPL's control RRT stops at the first state within the goal threshold: the threshold
is negative (unreachable), so the tree grows for the whole budget (each round stops when
evaluating its nodes and reading the tree would take the rest), then is read from
``ompl.base.PlannerData`` (each vertex's id copied out at once: the handles die with the data).
A goal not reached gives the best partial branch; a goal in a wall or a social space gives the
branch that ends at the least-cost safe node, nearest the goal: never an error. A branch that
reaches the goal (within ``goal_tolerance``), and the root when no node is alive (without a
lookahead), end with a brake to rest at the rate bounds.

The receding loop (Algorithm 1). Each call plans from the present state with a fresh tree: OMPL
cannot re-root a tree from Python (``clear`` drops it; a second ``setStartState`` is ignored). With
``seed_branch``, the last chosen branch is kept as far as one can: its remaining edge commands are
replayed from the new root (``motion``) and re-evaluated against the new prediction, so the new
tree starts with last cycle's plan, re-checked. ``bench/riskrrt.py`` measures whether that helps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from qpctl.references.sources import TimedPlan
from qpctl.robots import Limits, Unicycle

from .bound import SuccessBound
from .motion import Slot, SlotModel, steer
from .prediction import (
    ConstantVelocity,
    Prediction,
    predict_constant_velocity,
    predict_frozen,
    predict_social_force,
    tracked_people,
)
from .risk import RiskModel, node_risk, static_collision
from .tree import Branch, Goal, NodeTable, Weights, capped, node_collision
from .walls import as_segments
from .way_in import WayIn, WayInTable, rtr_chain, turn_drive_chain, way_in

Array = NDArray[np.float64]

_UNREACHABLE = -1.0  # goal threshold: no distance is below it, so the tree grows for the whole budget
_DEAD = -1.0  # success written into a state the propagator rejects
_FINISH_S_PER_NODE = 5e-6  # reading a vertex id out of PlannerData (2.0 us) and its cost J (~2 us)
_DRAWS = 1024  # samples drawn from the generator at a time
# m/s: the time's weight in the distance, only to break ties: the stop chain's nodes share one pose,
# and among equidistant nodes OMPL's nearest-neighbour structure picks by its own random pivots
_TIME_TIE = 1e-3
# m per node id: equal states (one parent's children at saturated commands, mirror images in a
# symmetric scene) are equidistant from every sample, and OMPL's GNAT then returns whichever its
# random pivots reach first (a different tree about one run in 20): the older node wins instead
_ID_TIE = 1e-9


def _wheelchair_limits() -> Limits:
    return Unicycle().limits


def _social_cost() -> RiskModel:
    return RiskModel(social="cost")


@dataclass(frozen=True)
class RiskRRTConfig:
    """Parameters (module docstring). Times in s, lengths in m, speeds in m/s.

    ``step``: a node's time step (the reference implementation's 0.3 s, peers.md), split into
    ``slots`` command slots; ``edge_steps``: node steps per RRT extension; ``horizon``: the
    prediction's and the tree's time bound; the ``Window``, where states are sampled and nodes
    kept, runs from ``behind`` the robot to ``goal_tolerance`` past the goal but at most ``reach``
    ahead, and ``beside`` to either side (peers.md: a 5 m window); ``goal_bias``,
    ``goal_steer``, ``cruise_share``: the sampling shares (module docstring); ``goal_tolerance``:
    reached within this (peers.md: 0.5 m); ``min_success``: nodes below are neither grown from nor
    chosen; ``max_node_risk``: a node whose P_node exceeds it is an obstacle (``tree``);
    ``weights``: of the best-branch cost J (``tree``); ``heading_weight``, ``velocity_weight``: of
    the heading [m/rad] and of (v, omega) in the nearest-neighbour distance (position: 1);
    ``steer_gain``: omega per rad of bearing error [1/s]; ``batch``: nodes per risk evaluation;
    ``prediction``: how people move over the horizon (``"frozen"``: they stay as they are now, the
    no-prediction baseline; ``prediction.predict_frozen``), ``uncertainty``: how fast their position
    uncertainty grows; ``seed_branch``, ``fan``, ``fan_at``, ``turn_drive``: the seed chains (module docstring);
    ``limits``: the velocity box and rate bounds; ``risk``: the footprint and the social spaces
    (a cost by default, module docstring); ``lookahead`` [s]: against short-sighted branches, ``discomfort``: how the
    social cost adds up along a branch (module docstring); ``rtr``: rotate-translate-rotate chains
    at most, ``lane_directions``, ``lane_step`` [m]: how the approach lane is found (``way_in``)."""

    step: float = 0.3
    slots: int = 3
    edge_steps: int = 2
    horizon: float = 8.0
    reach: float = 6.0
    behind: float = 1.0
    beside: float = 2.5
    goal_bias: float = 0.1
    goal_tolerance: float = 0.5
    min_success: float = 0.1
    max_node_risk: float = 0.5
    weights: Weights = field(default_factory=Weights)
    heading_weight: float = 0.1
    velocity_weight: float = 0.1
    steer_gain: float = 1.5
    cruise_share: float = 0.8
    goal_steer: float = 0.2
    batch: int = 256
    prediction: Literal["constant_velocity", "social_force", "frozen"] = "constant_velocity"
    uncertainty: ConstantVelocity = field(default_factory=ConstantVelocity)
    seed_branch: bool = True
    fan: tuple[float, ...] = (0.0, -1.0, 1.0, -2.0, 2.0)
    fan_at: float = 0.5
    turn_drive: bool = True
    limits: Limits = field(default_factory=_wheelchair_limits)
    risk: RiskModel = field(default_factory=_social_cost)
    lookahead: float | None = 1.5
    discomfort: Literal["max", "integral"] = "integral"
    rtr: int = 5
    lane_directions: int = 180
    lane_step: float = 0.05

    def __post_init__(self) -> None:
        if not (self.step > 0 and self.slots >= 1 and self.edge_steps >= 1 and self.horizon >= self.step):
            raise ValueError("risk-rrt: step > 0, slots >= 1, edge_steps >= 1 and horizon >= step")
        if not (self.reach > 0 and self.behind >= 0 and self.beside > 0 and self.goal_tolerance > 0):
            raise ValueError("risk-rrt: reach > 0, behind >= 0, beside > 0 and goal_tolerance > 0")
        if not (0 <= self.goal_bias + self.goal_steer <= 1 and 0 <= self.min_success <= 1
                and 0 < self.max_node_risk <= 1):
            raise ValueError("risk-rrt: goal_bias + goal_steer and min_success in [0, 1], max_node_risk in (0, 1]")
        if not (self.heading_weight >= 0 and self.velocity_weight >= 0 and self.steer_gain > 0 and self.batch >= 1):
            raise ValueError("risk-rrt: weights >= 0, steer_gain > 0 and batch >= 1")
        if not (0 <= self.cruise_share < 1 and 0 < self.fan_at <= 1):
            raise ValueError("risk-rrt: cruise_share in [0, 1) and fan_at in (0, 1]")
        if not ((self.lookahead is None or self.lookahead > 0) and self.discomfort in ("max", "integral")):
            raise ValueError("risk-rrt: lookahead None or > 0, discomfort 'max' or 'integral'")
        if not (self.rtr >= 0 and self.lane_directions >= 4 and self.lane_step > 0):
            raise ValueError("risk-rrt: rtr >= 0, lane_directions >= 4 and lane_step > 0")

    @property
    def slot(self) -> float:
        return self.step / self.slots


@dataclass(frozen=True)
class Cycle:
    """What one planning cycle did: the ``plan``, the chosen ``branch``, whether the goal was
    ``reached`` (by the branch, or already by the robot), the tree's ``nodes`` (PlannerData
    vertices), ``seeded`` and ``fanned`` (start states replayed from the last branch and from the
    fan), where the ``chosen`` branch ends, ``iterations`` of RRT and the seconds spent growing,
    evaluating risks, reading the tree and in all."""

    plan: TimedPlan
    branch: Branch
    reached: bool
    nodes: int
    seeded: int
    fanned: int
    chosen: Literal["root", "stop", "last branch", "fan", "turn", "rtr", "tree"]
    iterations: int
    grow_s: float
    evaluate_s: float
    read_s: float
    total_s: float


@dataclass(frozen=True)
class _Scene:
    prediction: Prediction
    segments: Array


@dataclass(frozen=True)
class _Last:
    """The last chosen branch, for seeding: when it started and its edge commands."""

    t0: float
    node_commands: Array


def _bounds(lo, hi) -> ob.RealVectorBounds:
    b = ob.RealVectorBounds(len(lo))
    for i, (a, c) in enumerate(zip(lo, hi)):
        b.setLow(i, float(a))
        b.setHigh(i, float(c))
    return b


def _compound_space(c: RiskRRTConfig) -> ob.CompoundStateSpace:
    space = ob.CompoundStateSpace()
    se2 = ob.SE2StateSpace()
    se2.setBounds(_bounds([-1.0, -1.0], [1.0, 1.0]))  # moved to the window each cycle
    se2.setSubspaceWeight(1, c.heading_weight)
    space.addSubspace(se2, 1.0)
    vel = ob.RealVectorStateSpace(2)
    vel.setBounds(_bounds(c.limits.u_min, c.limits.u_max))
    space.addSubspace(vel, c.velocity_weight)
    for lo, hi, weight in ((0.0, c.horizon, _TIME_TIE), (_DEAD, 1.0, 0.0), (-1.0, 2.0**52, _ID_TIE)):  # time, success, id
        sub = ob.RealVectorStateSpace(1)
        sub.setBounds(_bounds([lo], [hi]))
        space.addSubspace(sub, weight)
    return space


def _write(state, s: Slot, t: float, success: float, node: int) -> None:
    state[0].setXY(s[0], s[1])
    state[0].setYaw(s[2])
    vel = state[1]
    vel[0], vel[1] = s[3], s[4]
    state[2][0] = t
    state[3][0] = success
    state[4][0] = float(node)


@dataclass(frozen=True)
class Window:
    """A rectangle along the bearing ``heading`` from the robot at (x, y): from ``-behind`` to
    ``ahead`` along it, within ``beside`` across it. Where states are sampled and nodes kept."""

    x: float
    y: float
    heading: float
    behind: float
    ahead: float
    beside: float
    _axis: tuple[float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_axis", (math.cos(self.heading), math.sin(self.heading)))

    @classmethod
    def around(cls, root: Slot, goal: Array, c: RiskRRTConfig) -> Window:
        dx, dy = float(goal[0]) - root[0], float(goal[1]) - root[1]
        ahead = min(math.hypot(dx, dy) + c.goal_tolerance, c.reach)
        return cls(root[0], root[1], math.atan2(dy, dx), c.behind, ahead, c.beside)

    def contains(self, x: float, y: float) -> bool:
        dx, dy = x - self.x, y - self.y
        c, s = self._axis
        along = c * dx + s * dy
        return -self.behind <= along <= self.ahead and abs(c * dy - s * dx) <= self.beside

    def point(self, u: float, w: float) -> tuple[float, float]:
        """The point at fractions (u, w) in [0, 1]^2 of its length and width."""
        along = -self.behind + u * (self.ahead + self.behind)
        across = self.beside * (2.0 * w - 1.0)
        c, s = self._axis
        return self.x + c * along - s * across, self.y + s * along + c * across

    def box(self) -> tuple[list[float], list[float]]:
        """The axis-aligned bounds (low, high) of (x, y) that contain it."""
        corners = [self.point(u, w) for u in (0.0, 1.0) for w in (0.0, 1.0)]
        xs, ys = [p[0] for p in corners], [p[1] for p in corners]
        return [min(xs), min(ys)], [max(xs), max(ys)]


class _Sampler(ob.GoalSampleableRegion):
    """RRT's samples (module docstring), drawn from ``rng``: the goal with probability ``goal_bias``,
    else a uniform (x, y, theta) of the window at a drawn speed; ``target`` (x, y, speed) is where
    the propagator steers this iteration: the sample, or the goal with probability ``goal_steer``.
    Its distance is a constant above the (negative) threshold: the goal is never satisfied."""

    def __init__(self, si, config: RiskRRTConfig, rng: np.random.Generator) -> None:
        super().__init__(si)
        self.setThreshold(_UNREACHABLE)
        self.config, self.rng = config, rng
        self.window = Window(0.0, 0.0, 0.0, 0.0, 1.0, 1.0)
        self.goal = (0.0, 0.0, 0.0)
        self.target = (0.0, 0.0, 0.0)
        self._draws: list[list[float]] = []
        self._next = 0

    def sampleGoal(self, state) -> None:
        if self._next >= len(self._draws):
            self._draws, self._next = self.rng.random((_DRAWS, 5)).tolist(), 0
        coin, u, w, a, s = self._draws[self._next]
        self._next += 1
        c, top = self.config, float(self.config.limits.u_max[0])
        gx, gy, gth = self.goal
        if coin < c.goal_bias:
            _write(state, (gx, gy, gth, top, 0.0), 0.0, 1.0, -1)
            self.target = (gx, gy, top)
            return
        x, y = self.window.point(u, w)
        if coin < c.goal_bias + c.goal_steer:
            speed = top
            self.target = (gx, gy, top)
        else:
            low, cruise = float(c.limits.u_min[0]), c.cruise_share
            speed = top if s < cruise else low + (s - cruise) / (1.0 - cruise) * (top - low)
            self.target = (x, y, speed)
        _write(state, (x, y, math.pi * (2.0 * a - 1.0), speed, 0.0), 0.0, 1.0, -1)

    def maxSampleCount(self) -> int:
        return 2**31 - 1

    def distanceGoal(self, state) -> float:
        return 1.0


class RiskRRT:
    """The Risk-RRT planner (module docstring): a :class:`planners.base.Planner`.

    ``plan(state, goal, snapshot, budget)``: ``state`` the robot's ``[x, y, theta]`` (at rest) or
    ``[x, y, theta, v, omega]``; ``goal`` ``[x, y]`` or ``[x, y, theta]``; ``snapshot`` a mapping with
    the time ``t`` [s], and optionally ``people`` (:class:`planners.riskrrt.People` observed at
    ``t``), ``segments`` (M, 4) static obstacles ``[x1, y1, x2, y2]`` and ``prediction`` (a ready
    :class:`planners.riskrrt.Prediction` whose time 0 is ``t``, instead of ``people``); ``budget``
    the seconds the cycle may take. Returns the branch as a :class:`qpctl.references.TimedPlan`
    (commands and poses per slot of ``config.slot`` s); :meth:`solve` returns the whole
    :class:`Cycle`. ``rng`` draws every sample."""

    def __init__(self, config: RiskRRTConfig | None = None, *, rng: np.random.Generator) -> None:
        self.config = c = config or RiskRRTConfig()
        self.motion = SlotModel(c.limits, c.slot)
        ou.setLogLevel(ou.LogLevel.LOG_WARN)  # OMPL's per-solve progress lines
        self._space = _compound_space(c)
        controls = oc.RealVectorControlSpace(self._space, 2)  # required by OMPL, unused (docstring)
        controls.setBounds(_bounds(c.limits.u_min, c.limits.u_max))
        self._setup = oc.SimpleSetup(controls)
        self._si = si = self._setup.getSpaceInformation()
        si.setPropagationStepSize(c.step)
        si.setMinMaxControlDuration(c.edge_steps, c.edge_steps)
        self._setup.setStatePropagator(self._propagate)
        self._setup.setStateValidityChecker(self._valid)
        rrt = oc.RRT(si)
        rrt.setGoalBias(1.0)  # every sample from _Sampler, which applies config.goal_bias
        self._setup.setPlanner(rrt)
        self._sampler = _Sampler(si, c, rng)
        self._setup.setGoal(self._sampler)
        self._scratch = si.allocState()
        self._table = NodeTable((0.0, 0.0, 0.0, 0.0, 0.0), c.slots)
        self._window = self._sampler.window
        self._bound = SuccessBound(c.step, ((),), (0.0, 0.0), (0.0, 0.0), 0.0)
        self._last: _Last | None = None
        self._grown_from = 1
        self._chain_of: dict[int, str] = {}

    # -- OMPL callbacks ------------------------------------------------------------------------

    def _propagate(self, start, control, duration, result) -> None:
        """One node step from ``start`` toward this iteration's sample. Every tree state carries
        its node id: the parent's pose, velocity and time are read from the table (exact; the
        root's velocity may lie outside the sampling box)."""
        table, c = self._table, self.config
        parent = int(start[4][0])
        bound = table.known_success(parent)
        if math.isnan(bound):
            bound = start[3][0]
        t = table.time[parent] + duration
        origin = table.end(parent)
        tx, ty, speed = self._sampler.target
        vc, wc = steer(origin, tx, ty, speed, c.steer_gain)
        ends = self.motion.rollout(origin, vc, wc, c.slots)
        x, y, th = ends[-1][0], ends[-1][1], ends[-1][2]
        if t <= c.horizon + 1e-9 and bound >= c.min_success:
            bound *= self._bound.factor(x, y, th, t, c.max_node_risk)
        if bound < c.min_success or t > c.horizon + 1e-9 or not self._window.contains(x, y):
            _write(result, ends[-1], min(t, c.horizon), _DEAD, -1)
            return
        _write(result, ends[-1], t, bound, table.add(parent, (vc, wc), t, ends))

    def _valid(self, state) -> bool:
        return state[3][0] >= self.config.min_success

    # -- one cycle -----------------------------------------------------------------------------

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        return self.solve(state, goal, snapshot, budget).plan

    def solve(self, state, goal, snapshot, budget: float, iterations: int | None = None) -> Cycle:
        """One cycle of Algorithm 1 within ``budget`` seconds, or after ``iterations`` RRT
        iterations when given (reproducible; the budget is then ignored)."""
        started = time.perf_counter()
        c = self.config
        root = _root(state)
        g = Goal.of(goal, c.goal_tolerance)
        t_now = float(snapshot["t"])
        if not math.isfinite(t_now) or not (budget >= 0 and math.isfinite(budget)):
            raise ValueError("risk-rrt: snapshot t must be finite and budget finite and >= 0")
        scene = self._scene(snapshot)
        self._bound = SuccessBound.of(c.risk, scene.prediction, c.step)
        table = self._table = NodeTable(root, c.slots, c.discomfort)
        timing = {"evaluate": 0.0, "grow": 0.0, "read": 0.0}
        if math.hypot(root[0] - g.position[0], root[1] - g.position[1]) <= g.tolerance:
            return self._finish(table, 0, g, t_now, started, timing, reached=True, nodes=1, seeded=0, fanned=0,
                                iterations=0)
        self._reset_tree(root, g)
        way = way_in(c, self.motion, self._window, root, g, scene.segments)
        if way is not None:
            table = self._table = WayInTable(root, c.slots, c.discomfort, way)

        def evaluate() -> None:
            t = time.perf_counter()
            table.evaluate(lambda poses, times, slots: self._risk(scene, poses, times, slots))
            timing["evaluate"] += time.perf_counter() - t

        seeds = self._seed(table, root, t_now, g, evaluate, scene.segments, way)
        self._grown_from = len(table)
        done = self._grow(table, started, budget, iterations, evaluate, timing)
        t_read = time.perf_counter()
        data = ob.PlannerData(self._si)
        self._setup.getPlannerData(data)
        ids = np.array([int(data.getVertex(i).getState()[4][0]) for i in range(data.numVertices())], dtype=np.int64)
        del data
        timing["read"] = time.perf_counter() - t_read
        alive = ids[(ids >= 0) & (ids < table.evaluated)]
        best = table.best(alive, g, c.weights, c.min_success, c.lookahead)
        if best == 0 and c.lookahead is not None:
            best = table.safest(g, c.weights, c.lookahead)
        end = table.end(best)
        reached = math.hypot(end[0] - g.position[0], end[1] - g.position[1]) <= g.tolerance
        return self._finish(table, best, g, t_now, started, timing, reached=reached, nodes=int(ids.size),
                            seeded=seeds["last branch"], fanned=seeds["fan"], iterations=done)

    def _reset_tree(self, root: Slot, goal: Goal) -> None:
        c, setup = self.config, self._setup
        setup.clear()
        setup.clearStartStates()
        self._window = window = Window.around(root, goal.position, c)
        self._space.getSubspace(0).setBounds(_bounds(*window.box()))
        heading = goal.heading if goal.heading is not None else math.atan2(goal.position[1] - root[1],
                                                                         goal.position[0] - root[0])
        self._sampler.window = window
        self._sampler.goal = (float(goal.position[0]), float(goal.position[1]), heading)
        self._write_start(root, 0.0, 1.0, 0)

    def _write_start(self, s: Slot, t: float, success: float, node: int) -> None:
        """Add a start state; OMPL's copy has its velocity within the sampling bounds (OMPL skips a
        start outside them), the table keeps the true one."""
        lo, hi = self.config.limits.u_min, self.config.limits.u_max
        v, w = min(max(s[3], lo[0]), hi[0]), min(max(s[4], lo[1]), hi[1])
        _write(self._scratch, (s[0], s[1], s[2], v, w), t, success, node)
        self._setup.addStartState(self._scratch)

    def _seed(self, table: NodeTable, root: Slot, t_now: float, goal: Goal, evaluate, segments: Array,
              way: WayIn | None = None) -> dict[str, int]:
        """Add the seed chains (module docstring) as start states: the last branch replayed from
        the root, the stop (brake, then stand until the horizon), the fan, the turn and drive
        (clear of ``segments``) and the rtr chains through the via points of ``way`` (``way_in``);
        all evaluated in one
        batch, each kept up to its first node below ``min_success`` or outside the window. Returns
        how many states of each kind were added; ``self._chain_of`` maps each chain's first node to
        its kind."""
        c, last = self.config, self._last
        chains: list[tuple[str, list[int]]] = []
        if c.seed_branch and last is not None:
            first = max(int(round((t_now - last.t0) / c.step)), 0)
            remaining = [tuple(u) for u in last.node_commands[first:].tolist()]
            chains.append(("last branch", self._replay(table, root, remaining)))
        chains.append(("stop", self._replay(table, root, [(0.0, 0.0)] * int(math.floor(c.horizon / c.step + 1e-9)))))
        chains += [("fan", self._fanned(table, root, goal, offset)) for offset in c.fan]
        if c.turn_drive:
            chains.append(("turn", turn_drive_chain(c, self.motion, self._window, table, root, goal, segments)))
        vias = way.vias if way is not None else ()
        chains += [("rtr", rtr_chain(c, self.motion, self._window, table, root, goal, way, via)) for via in vias]
        evaluate()
        added = {"last branch": 0, "stop": 0, "fan": 0, "turn": 0, "rtr": 0}
        self._chain_of = {}
        for kind, chain in chains:
            if chain:
                self._chain_of[chain[0]] = kind
            for node in chain:
                end = table.end(node)
                if table.success[node] < c.min_success or not self._window.contains(end[0], end[1]):
                    break
                self._write_start(end, table.time[node], float(table.success[node]), node)
                added[kind] += 1
        return added

    def _replay(self, table: NodeTable, root: Slot, commands: list[tuple[float, float]]) -> list[int]:
        """Nodes from the root under the given edge commands, within the horizon."""
        c, chain, parent, state, t = self.config, [], 0, root, 0.0
        for vc, wc in commands:
            t += c.step
            if t > c.horizon + 1e-9:
                break
            ends = self.motion.rollout(state, vc, wc, c.slots)
            parent, state = table.add(parent, (vc, wc), t, ends), ends[-1]
            chain.append(parent)
        return chain

    def _fanned(self, table: NodeTable, root: Slot, goal: Goal, offset: float) -> list[int]:
        """A fan chain: steer at full speed toward the via point ``offset`` m to the left of the
        root-goal line at ``fan_at`` of the way (at most half the reach), then toward the goal,
        until the goal, the horizon or the window's edge."""
        c, top = self.config, float(self.config.limits.u_max[0])
        gx, gy = float(goal.position[0]), float(goal.position[1])
        d = math.hypot(gx - root[0], gy - root[1])
        ux, uy = ((gx - root[0]) / d, (gy - root[1]) / d) if d > 0 else (1.0, 0.0)
        along = min(c.fan_at * d, 0.5 * c.reach)
        via = (root[0] + along * ux - offset * uy, root[1] + along * uy + offset * ux)
        chain, parent, state, t, target = [], 0, root, 0.0, via
        while t + c.step <= c.horizon + 1e-9:
            if target is via and math.hypot(via[0] - state[0], via[1] - state[1]) <= c.goal_tolerance:
                target = (gx, gy)
            vc, wc = steer(state, target[0], target[1], top, c.steer_gain)
            t += c.step
            ends = self.motion.rollout(state, vc, wc, c.slots)
            parent, state = table.add(parent, (vc, wc), t, ends), ends[-1]
            chain.append(parent)
            arrived = math.hypot(gx - state[0], gy - state[1]) <= goal.tolerance
            if arrived or not self._window.contains(state[0], state[1]):
                break
        return chain

    def _grow(self, table: NodeTable, started: float, budget: float, iterations: int | None, evaluate,
              timing: dict) -> int:
        """Rounds of RRT, each until ``batch`` new nodes, the iteration count, or the moment when
        evaluating the round's nodes and reading the tree would take the rest of the budget (at the
        last evaluation's cost per node), each followed by that evaluation; returns the iterations."""
        c, count = self.config, [0]
        pdef = self._setup.getProblemDefinition()
        end = started + budget
        per_node = [timing["evaluate"] / max(len(table) - 1, 1)]  # the seeds' evaluation, so far

        def late(pending: int) -> bool:
            return time.perf_counter() + pending * per_node[0] + _FINISH_S_PER_NODE * len(table) >= end

        while (count[0] < iterations) if iterations is not None else not late(0):
            target = table.evaluated + c.batch

            def stop() -> bool:
                count[0] += 1
                if iterations is not None:
                    return count[0] > iterations or len(table) >= target
                return len(table) >= target or late(len(table) - table.evaluated)

            t = time.perf_counter()
            self._setup.solve(ob.PlannerTerminationCondition(stop))
            count[0] -= 1  # the call that said stop was not an iteration
            timing["grow"] += time.perf_counter() - t
            pdef.clearSolutionPaths()
            pending, t = len(table) - table.evaluated, time.perf_counter()
            evaluate()
            if pending:
                per_node[0] = (time.perf_counter() - t) / pending
        return count[0]

    def _finish(self, table: NodeTable, best: int, goal: Goal, t_now: float, started: float, timing: dict, *,
                reached: bool, nodes: int, seeded: int, fanned: int, iterations: int) -> Cycle:
        c = self.config
        branch = table.branch(best, goal, c.weights)
        commands, poses = branch.commands, branch.poses
        if reached or best == 0:
            tail = self.motion.brake(table.end(best))
            commands = np.vstack([commands, np.array([s[3:] for s in tail])])
            poses = np.vstack([poses, np.array([s[:3] for s in tail])])
        self._last = _Last(t_now, branch.node_commands) if branch.depth else None
        chosen = ("root" if best == 0 else "tree" if best >= self._grown_from else
                  self._chain_of[table.chain(best)[1]])
        plan = TimedPlan(t_now, c.slot, commands, 1.0, "riskrrt", poses)
        return Cycle(plan=plan, branch=branch, reached=reached, nodes=nodes, seeded=seeded, fanned=fanned,
                     chosen=chosen, iterations=iterations,
                     grow_s=timing["grow"], evaluate_s=timing["evaluate"], read_s=timing["read"],
                     total_s=time.perf_counter() - started)

    # -- the world -----------------------------------------------------------------------------

    def _scene(self, snapshot) -> _Scene:
        c = self.config
        segments = as_segments(snapshot.get("segments", np.zeros((0, 4))))
        prediction = snapshot.get("prediction")
        if prediction is None:
            people = snapshot.get("people")
            people = tracked_people(np.zeros((0, 3))) if people is None else people
            if c.prediction == "social_force":
                prediction = predict_social_force(people, segments, c.horizon, c.step, model=c.uncertainty)
            elif c.prediction == "frozen":
                prediction = predict_frozen(people, c.horizon, c.step)
            else:
                prediction = predict_constant_velocity(people, c.horizon, c.step, c.uncertainty)
        if prediction.horizon < c.horizon - 1e-9:
            raise ValueError(f"risk-rrt: the prediction must cover the horizon ({c.horizon} s)")
        return _Scene(prediction, segments)

    def _risk(self, scene: _Scene, poses: Array, times: Array, slots: Array) -> tuple[Array, Array]:
        """P_node of ``tree`` for N nodes: the risk of the end poses, and the static test at the
        poses along each edge (``slots``: the earlier slot ends and the halfway poses, ``tree``);
        and each node's discomfort D (0 unless the social spaces are a cost)."""
        c = self.config
        risk = node_risk(c.risk, poses, times, scene.prediction, scene.segments)
        at_end = risk.collision
        if slots.shape[1] and scene.segments.shape[0]:
            hits = static_collision(c.risk.walls_footprint, slots.reshape(-1, 3), scene.segments)
            at_end = node_collision(hits.reshape(slots.shape[:2]).max(axis=1), at_end)
        discomfort = risk.discomfort if c.risk.social == "cost" else np.zeros(len(at_end))
        return capped(at_end, c.max_node_risk), discomfort


def _root(state: Any) -> Slot:
    s = np.asarray(state, dtype=float).reshape(-1)
    if s.size not in (3, 5) or not np.all(np.isfinite(s)):
        raise ValueError("risk-rrt: the state must be a finite [x, y, theta] or [x, y, theta, v, omega]")
    v, w = (s[3], s[4]) if s.size == 5 else (0.0, 0.0)
    return (float(s[0]), float(s[1]), math.remainder(float(s[2]), 2 * math.pi), float(v), float(w))
