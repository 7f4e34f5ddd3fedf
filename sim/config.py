"""Scenario and parameter files: YAML validated with pydantic at load time.

Keys a scenario omits take the defaults of ``sim/configs/`` (the thesis's values, with the
section beside each; ``configs/`` at the top of a checkout links to it). The files ship inside the
``sim`` package, so a scenario, and the files it refers to (``robot.config:
configs/robots/wheelchair.yaml``, camera files), are found without a checkout; a built-in
scenario can be named without a path (``assisted_corridor_drift``).

Defaults have one source: the dataclass of ``qpctl`` (or ``planners``) that takes the value,
when there is one; the specs below read their defaults from it. Values no dataclass holds
(robot limits, camera intrinsics, the laser's range) are the specs' own. The YAML files of
``sim/configs/`` repeat the values with the thesis's section beside each; tests/test_config.py
asserts they equal the defaults.

This module only reads and validates files: what the controller derives from the robot's
geometry (the theta_m limits of (4.11)-(4.12), theta_m*, the doorway law's radius) is computed by
:meth:`qpctl.controller.ControllerConfig.for_robot`.

Any bad value raises :class:`ConfigError` whose one-line message names the key; the command line
turns it into exit status 2.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, ValidationError, field_validator, model_validator

from intent.goals import GoalParams
from intent.hindsight import HindsightParams
from intent.irl import DEFAULT_FEATURES
from planners.crowds.replay import SCENES as REPLAY_SCENES
from planners.crowds.replay import load_scene
from planners.goto import GoToGoal
from planners.social_costs import InteractionSpace, PersonalSpace
from qpctl.sharing import DoorwayAssistParams
from qpctl.controller import DOORPOST_CLEARANCE, TASK_MODES, ControllerConfig, CorridorAssist, Interval
from qpctl.corridor_limits import CorridorMargins
from qpctl.fformation import BODY_RADIUS, STRIDE
from qpctl.frames import Mount
from qpctl.haptics import ForceParams
from qpctl.laws import (
    CorridorLawGains,
    DoorwayLawParams,
    GroupJoiningParams,
    GroupOrbitParams,
    GroupStackParams,
    SocialConstraintParams,
)
from qpctl.mpc import MPC_SOLVERS, MPCParams
from qpctl.robots import Footprint, Limits, Omnidirectional, Unicycle

from .geometry import footprint_world, polygon_point_distance, polygon_segment_distance
from .replayed import Placement
from .users import DRIVER_FITS, TREMOR_HZ

PACKAGE = Path(__file__).resolve().parent  # "configs/..." paths resolve here when not elsewhere
CONFIGS = PACKAGE / "configs"  # package data; a checkout's top-level configs/ links here
REPO = PACKAGE.parent  # the checkout, when there is one (site-packages in an installed wheel)
SCENARIOS = CONFIGS / "scenarios"


def _default(cls, name: str):
    """The default of field ``name`` of dataclass ``cls``: the one source of that value."""
    f = cls.__dataclass_fields__[name]
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()  # pragma: no cover - no field of these uses a factory


class ConfigError(ValueError):
    """A bad configuration value; the message is one line and names the key."""


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class DoorSpec(Strict):
    side: Literal["left", "right"]
    at: float
    width: float = Field(0.9, gt=0)


class CorridorSpec(Strict):
    width: float = Field(1.8, gt=0)
    length: float = Field(30.0, gt=0)
    doors: list[DoorSpec] = []


class PersonSpec(Strict):
    """A person (sim.humans): standing at ``pose`` [x, y, theta], or walking along ``path``
    (straight segments) at ``speed``, stopping while the chair is within ``stop_distance`` ahead."""

    pose: tuple[float, float, float] | None = None
    path: list[tuple[float, float]] | None = None
    speed: float = Field(0.8, ge=0)
    stop_distance: float = Field(1.0, ge=0)

    @model_validator(mode="after")
    def _one_kind(self) -> "PersonSpec":
        if (self.pose is None) == (self.path is None):
            raise ValueError("a person needs exactly one of pose and path")
        if self.path is not None and len(self.path) < 2:
            raise ValueError("a path needs at least two points")
        if self.path is not None and any(a == b for a, b in zip(self.path, self.path[1:])):
            raise ValueError("a path cannot repeat a point")
        return self


class GroupSpec(Strict):
    """A group in an F-formation: members [x, y, theta] at t = 0, moving rigidly at ``velocity``."""

    members: list[tuple[float, float, float]] = Field(min_length=2)
    velocity: tuple[float, float] = (0.0, 0.0)

    @model_validator(mode="after")
    def _distinct(self) -> "GroupSpec":
        if len({(x, y) for x, y, _ in self.members}) < len(self.members):
            raise ValueError("two members of a group stand at the same place")
        return self


class ReplaySpec(Strict):
    """Real pedestrians replayed (sim.replayed): ETH/UCY ``scene`` (one of
    planners.crowds.replay.SCENES) from the dataset's ``original/`` folder ``data`` (beside the
    scenario file, then from the working directory), the recording's time ``t0`` [s] at the
    run's t = 0, and ``origin`` (x, y [m], heading [rad]): where the recording's frame lies in
    the world."""

    scene: Literal[tuple(REPLAY_SCENES)]  # type: ignore[valid-type]
    data: str
    t0: float = Field(0.0, allow_inf_nan=False)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @field_validator("origin")
    @classmethod
    def _finite(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(np.isfinite(v)):
            raise ValueError("origin must be finite")
        return v


class WorldSpec(Strict):
    corridor: CorridorSpec = CorridorSpec()
    walls: list[tuple[float, float, float, float]] = []
    people: list[PersonSpec] = []
    groups: list[GroupSpec] = []
    replay: ReplaySpec | None = None

    @property
    def crowded(self) -> bool:
        """Anyone in the world: people, groups or a replayed recording."""
        return bool(self.people or self.groups or self.replay is not None)


class LimitsSpec(Strict):
    """Bounds of the command: v (forward, vx), omega, and for an omnidirectional base vy
    (sideways; omitted: that model's own default), with their rate bounds."""

    v: tuple[float, float] = (-0.3, 1.0)
    omega: tuple[float, float] = (-1.0, 1.0)
    dv: float = Field(0.6, gt=0)
    domega: float = Field(2.0, gt=0)
    vy: tuple[float, float] | None = None
    dvy: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _ordered(self) -> "LimitsSpec":
        if self.v[0] > self.v[1] or self.omega[0] > self.omega[1] or (self.vy is not None and self.vy[0] > self.vy[1]):
            raise ValueError("lower bound above upper bound")
        return self

    def limits(self, model: str) -> Limits:
        """The command bounds of ``model``: (v, omega), or (vx, vy, omega) for the omnidirectional base."""
        if model == "unicycle":
            return Limits(u_min=np.array([self.v[0], self.omega[0]]), u_max=np.array([self.v[1], self.omega[1]]),
                          du_max=np.array([self.dv, self.domega]))
        own = Omnidirectional().limits
        vy = self.vy if self.vy is not None else (own.u_min[1], own.u_max[1])
        dvy = self.dvy if self.dvy is not None else own.du_max[1]
        return Limits(u_min=np.array([self.v[0], vy[0], self.omega[0]]), u_max=np.array([self.v[1], vy[1], self.omega[1]]),
                      du_max=np.array([self.dv, dvy, self.domega]))


class FootprintSpec(Strict):
    length: float = Field(_default(Footprint, "length"), ge=0)
    width: float = Field(_default(Footprint, "width"), ge=0)
    axle_from_rear: float = Field(_default(Footprint, "axle_from_rear"), ge=0)


class CameraSpec(Strict):
    """A camera file (configs/cameras/*.yaml): intrinsics and the extrinsics l, w, h, theta of 3.1."""

    width: int = Field(808, gt=0)
    height: int = Field(480, gt=0)
    fx: float = Field(440.9, gt=0)
    fy: float = Field(440.9, gt=0)
    cx: float = 404.0
    cy: float = 240.0
    dist: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    l: float = 0.0
    w: float = 0.0
    h: float = Field(0.5, gt=0)
    theta: float = 0.0
    fov_deg: float | None = Field(None, gt=0, le=360)  # overrides the fov of the intrinsics

    def mount(self) -> Mount:
        fov = np.deg2rad(self.fov_deg) if self.fov_deg is not None else 2 * np.arctan(self.width / (2 * self.fx))
        return Mount(l=self.l, w=self.w, h=self.h, theta=self.theta, fov=float(fov))


class CalibrationError(Strict):
    """Errors added to the controller's model of a camera (never to the true one)."""

    l: float = 0.0
    w: float = 0.0
    h: float = 0.0
    theta: float = 0.0


CAMERA_ROLES = ("corridor", "door_right", "door_left")


PEOPLE_TASKS = ("group_joining", "navigation")  # the tasks whose runs simulate world.people and world.groups

# the models of qpctl.robots a floor-plan world can carry: bases whose state is the pose (the
# bicycle's steering angle and an arm's joints have no place in it yet)
BASE_MODELS = ("unicycle", "omnidirectional")


class RobotSpec(Strict):
    model: Literal[BASE_MODELS] = "unicycle"
    config: str = "configs/robots/wheelchair.yaml"
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    limits: LimitsSpec | None = None
    footprint: FootprintSpec | None = None
    cameras: dict[str, dict[str, Any]] = {}
    calibration_error: dict[str, CalibrationError] = {}
    laser: dict[str, Any] = {}  # overrides of the robot config's laser (configs/sensors/laser.yaml)

    @field_validator("cameras", "calibration_error")
    @classmethod
    def _roles(cls, v: dict) -> dict:
        bad = set(v) - set(CAMERA_ROLES)
        if bad:
            raise ValueError(f"unknown camera role {sorted(bad)[0]!r} (one of {', '.join(CAMERA_ROLES)})")
        return v


USER_PARAMS = {
    "ideal": {"speed", "lookahead"},
    "drift": {"speed", "lookahead", "omega"},
    "jerky": {"speed", "lookahead", "amp", "rate"},
    "weak_right": {"speed", "lookahead", "omega_th"},
    "tremor": {"speed", "lookahead", "amp", "amp_v", "freq", "band"},
    "driver": {"lookahead", "setting"},  # the speed is the WHILL setting's (sim.users.DRIVER_FITS)
    "constant": {"v", "omega"},
}


class UserSpec(Strict):
    model: Literal["ideal", "drift", "jerky", "weak_right", "tremor", "driver", "constant"] = "ideal"
    params: dict[str, float] = {}
    haptic: Literal["none", "active", "passive"] = "none"  # a spring joystick with force feedback (4.8)-(4.10)
    goal: tuple[float, float] | None = None
    route: list[tuple[float, float]] = []  # waypoints [x, y] driven through, in order, before the goal

    @model_validator(mode="after")
    def _known_params(self) -> "UserSpec":
        unknown = set(self.params) - USER_PARAMS[self.model]
        if unknown:
            raise ValueError(f"unknown parameter {sorted(unknown)[0]!r} of user {self.model} "
                             f"(known: {', '.join(sorted(USER_PARAMS[self.model]))})")
        if self.model == "driver" and self.params.get("setting", 1) not in DRIVER_FITS:
            raise ValueError(f"user driver: setting must be one of {', '.join(map(str, DRIVER_FITS))}")
        if self.model == "tremor" and not self.params.get("freq", TREMOR_HZ) > self.params.get("band", 2.0) / 2 >= 0:
            raise ValueError("user tremor: need freq > band / 2 >= 0")
        if self.model == "tremor" and min(self.params.get("amp", 0.0), self.params.get("amp_v", 0.0)) < 0:
            raise ValueError("user tremor: amp and amp_v must be non-negative")
        return self


# -- intention (issue 11: predicted short-term goals feed the planner, P_g weighs A) -------------
class BayesSpec(Strict):
    """intention.params of the ``bayes`` predictor (intent.goals.GoalParams, whose defaults
    these are; 7.2.2, 7.3.1, 8.5.2). u_min, u_max: the commands of full reverse / right and
    full forward / left stick deflection (None: the robot's limits)."""

    r_min: float = Field(_default(GoalParams, "r_min"), gt=0)
    r_max: float = Field(_default(GoalParams, "r_max"), gt=0)
    phi_r: float = Field(_default(GoalParams, "phi_r"), gt=0, le=np.pi)
    d_min: float = Field(_default(GoalParams, "d_min"), gt=0)
    d_max: float = Field(_default(GoalParams, "d_max"), gt=0)
    D: float = Field(_default(GoalParams, "D"), gt=0)
    delta: float = Field(_default(GoalParams, "delta"), gt=0)
    n_random: int = Field(_default(GoalParams, "n_random"), ge=0)
    draws: int = Field(_default(GoalParams, "draws"), ge=1)
    deadband: float = Field(_default(GoalParams, "deadband"), ge=0, lt=1)
    cut_sector_at_d_max: bool = _default(GoalParams, "cut_sector_at_d_max")
    drop_passed: bool = _default(GoalParams, "drop_passed")
    stick_tau: float = Field(_default(GoalParams, "stick_tau"), ge=0)
    u_min: tuple[float, float] | None = None
    u_max: tuple[float, float] | None = None


class HindsightSpec(Strict):
    """intention.params of the ``hindsight`` predictor (intent.hindsight.HindsightParams, whose
    defaults these are); its speeds are the robot's limits and its period the scenario's dt."""

    beta: float = Field(_default(HindsightParams, "beta"), gt=0)
    max_prob: float = Field(_default(HindsightParams, "max_prob"), gt=0, lt=1)


class GoalsSpec(Strict):
    """The known goals: every door (its centre on the wall line, facing out of the corridor),
    the meeting point of every group (6.3, qpctl.fformation), and ``poses`` [x, y, theta]."""

    doors: bool = True
    meeting_points: bool = True
    poses: list[tuple[float, float, float]] = []


class PlannerSpec(Strict):
    """The planner toward the predicted goal (planners.goto.GoToGoal, whose defaults these are),
    replanned every ``period`` seconds (0: every tick) and on every new goal; with the scenario's
    ``planner`` block (Risk-RRT), that planner plans toward the goal instead."""

    speed: float = Field(_default(GoToGoal, "speed"), gt=0)
    k_v: float = Field(_default(GoToGoal, "k_v"), gt=0)
    k_w: float = Field(_default(GoToGoal, "k_w"), gt=0)
    horizon: int = Field(_default(GoToGoal, "horizon"), ge=1)
    period: float = Field(0.0, ge=0)


class IntentionSpec(Strict):
    """``intention``: the predictor (``bayes``, intent.goals; ``hindsight``, the baseline of
    intent.hindsight), its ``params``, the likelihood of the bayes predictor (``fitted``, the
    default: (7.4) with the real drivers' von Mises + uniform shape; ``direction``: (7.4)
    corrected; ``learned``:
    exp(-theta^T f) of (8.6) with ``theta`` over the features of
    intent.irl.DEFAULT_FEATURES), the known goals, the planner, and ``confidence``: ``predicted``
    (P_g weighs the assistance, 7.2.3) or ``one`` (P_g = 1, the assistance of (7.8)-(7.9) alone)."""

    predictor: Literal["bayes", "hindsight"] = "bayes"
    params: dict[str, Any] = {}
    likelihood: Literal["direction", "fitted", "learned"] = "fitted"
    theta: list[float] | None = None
    goals: GoalsSpec = GoalsSpec()
    planner: PlannerSpec = PlannerSpec()
    confidence: Literal["predicted", "one"] = "predicted"

    @model_validator(mode="after")
    def _consistent(self) -> "IntentionSpec":
        spec = BayesSpec if self.predictor == "bayes" else HindsightSpec
        unknown = set(self.params) - set(spec.model_fields)
        if unknown:
            raise ValueError(f"unknown parameter {sorted(unknown)[0]!r} of predictor {self.predictor} "
                             f"(known: {', '.join(spec.model_fields)})")
        if (self.likelihood == "learned") != (self.theta is not None):
            raise ValueError("likelihood learned needs theta, and theta needs likelihood learned")
        if self.theta is not None and (self.predictor != "bayes" or len(self.theta) != len(DEFAULT_FEATURES)):
            raise ValueError(f"theta: {len(DEFAULT_FEATURES)} weights ({', '.join(DEFAULT_FEATURES)}) "
                             "of the bayes predictor's learned cost")
        try:
            self.predictor_params()
        except ValidationError as exc:
            err = exc.errors()[0]
            raise ValueError(f"params.{'.'.join(str(x) for x in err['loc'])}: {err['msg']}") from None
        return self

    def predictor_params(self) -> BayesSpec | HindsightSpec:
        return (BayesSpec if self.predictor == "bayes" else HindsightSpec).model_validate(self.params)


class NavigationPlannerSpec(Strict):
    """``planner``: the planner whose tracked plan is the navigation run's reference v_r (issue
    12, sim.planning): ``riskrrt`` (planners.riskrrt, thesis 5.3.3), a plan every ``period``
    seconds from the snapshot of that tick, delivered ``budget`` seconds later (rounded up to
    ticks, at least one), each grown for ``iterations`` RRT iterations (reproducible), keeping
    ``wall_margin`` metres from walls and door frames (None: ``RiskModel``'s default, the
    tracker's allowance, in mode autonomous, and ``sim.planning.SHARED_WALL_MARGIN`` in the
    shared modes)."""

    name: Literal["riskrrt"] = "riskrrt"
    period: float = Field(0.3, gt=0)  # s; the tree's node step (peers.md: 0.3 s)
    budget: float = Field(0.08, ge=0)  # s; the planning time a cycle stands for
    iterations: int = Field(300, ge=1)
    wall_margin: float | None = Field(None, ge=0, allow_inf_nan=False)  # m

    @model_validator(mode="after")
    def _budget(self) -> "NavigationPlannerSpec":
        if self.budget > self.period:
            raise ValueError(f"budget ({self.budget:g} s) longer than the period ({self.period:g} s)")
        return self


class Scenario(Strict):
    name: str
    seed: int = 0
    dt: float = Field(0.05, gt=0, le=1.0)
    duration: float = Field(40.0, gt=0)
    task: str = "corridor_following"
    mode: str = "analytic"
    world: WorldSpec = WorldSpec()
    robot: RobotSpec = RobotSpec()
    user: UserSpec = UserSpec()
    controller: dict[str, Any] = {}
    intention: IntentionSpec | None = None
    planner: NavigationPlannerSpec | None = None

    @model_validator(mode="after")
    def _task_mode(self) -> "Scenario":
        if self.task not in TASK_MODES:
            raise ValueError(f"task {self.task!r} is not one of {', '.join(TASK_MODES)}")
        if self.mode not in TASK_MODES[self.task]:
            raise ValueError(f"mode {self.mode!r} is not a mode of {self.task} ({', '.join(TASK_MODES[self.task])})")
        if self.task == "doorway_passing" and not self.world.corridor.doors:
            raise ValueError("task doorway_passing needs a door in world.corridor.doors")
        if self.task == "group_joining" and not self.world.groups:
            raise ValueError("task group_joining needs a group in world.groups")
        if self.task not in PEOPLE_TASKS and self.world.crowded:
            # the simulator moves people and reports them to the controller for these tasks
            # only, so elsewhere they would silently be ignored
            raise ValueError(f"world.people, world.groups and world.replay are simulated for tasks {' and '.join(PEOPLE_TASKS)} "
                             f"only, not {self.task}")
        if self.intention is not None and self.task != "navigation":
            raise ValueError(f"intention: the predicted goal is the reference of task navigation, not {self.task}")
        if self.intention is not None and self.robot.model != "unicycle":
            raise ValueError("intention: the predictors read a unicycle's (v, omega) stick; "
                             "robot.model must be unicycle")
        if self.planner is not None and self.task != "navigation":
            raise ValueError(f"planner: the planned reference is the reference of task navigation, not {self.task}")
        if self.planner is not None and self.intention is not None and self.intention.planner != PlannerSpec():
            raise ValueError("intention.planner and planner both plan toward the predicted goal: "
                             "with a planner block, the intention's goals go to it; drop intention.planner")
        if self.planner is not None and self.robot.model != "unicycle":
            raise ValueError("planner: Risk-RRT and its tracker plan for a unicycle; robot.model must be unicycle")
        if self.planner is not None and self.planner.period < self.dt:
            raise ValueError(f"planner.period ({self.planner.period:g} s) shorter than dt ({self.dt:g} s)")
        if self.mode == "policy_blend" and self.intention is None:
            raise ValueError("mode policy_blend blends by the goal's posterior: "
                             "the scenario needs an intention block")
        return self


# -- controller parameters (configs/controllers/*.yaml) -----------------------------------------
class IntervalSpec(Strict):
    lower: float
    lower_safe: float
    upper_safe: float
    upper: float

    @model_validator(mode="after")
    def _ordered(self) -> "IntervalSpec":
        if not self.lower < self.lower_safe <= self.upper_safe < self.upper:
            raise ValueError("need lower < lower_safe <= upper_safe < upper")
        return self


class CorridorAssistSpec(Strict):
    """controller.corridor_assist: qpctl.controller.CorridorAssist and the margins of
    qpctl.corridor_limits.CorridorMargins, whose defaults these are."""

    lam: float = Field(_default(CorridorAssist, "lam"), gt=0)
    interval_gain: float = Field(_default(CorridorAssist, "interval_gain"), gt=0)
    x_f: IntervalSpec = IntervalSpec(**dataclasses.asdict(_default(CorridorAssist, "x_f")))
    theta_m: IntervalSpec | None = None  # None: from the margins by (4.11)-(4.12)
    margin_left: float = Field(_default(CorridorMargins, "margin_left"), ge=0)
    margin_right: float = Field(_default(CorridorMargins, "margin_right"), ge=0)
    margin_act: float = Field(_default(CorridorMargins, "margin_act"), ge=0)
    margins_from_footprint: bool = _default(CorridorMargins, "margins_from_footprint")
    heading_allowance: float = Field(_default(CorridorMargins, "heading_allowance"), ge=0)
    plain_inverse: bool = _default(CorridorAssist, "plain_inverse")
    metric: tuple[PositiveFloat, PositiveFloat] = _default(CorridorAssist, "metric")
    width: float | None = Field(None, gt=0)  # None: the scenario's corridor width

    def margins(self) -> CorridorMargins:
        return CorridorMargins(**{f.name: getattr(self, f.name) for f in dataclasses.fields(CorridorMargins)})


class MPCSpec(Strict):
    """The qp_mpc mode's receding-horizon QP (qpctl.mpc.MPCParams, whose defaults these are)."""

    horizon: int = Field(_default(MPCParams, "horizon"), ge=10)
    track: tuple[PositiveFloat, PositiveFloat] = _default(MPCParams, "track")
    rate: tuple[float, float] = _default(MPCParams, "rate")
    slack_l1: float = Field(_default(MPCParams, "slack_l1"), gt=0)
    slack_l2: float = Field(_default(MPCParams, "slack_l2"), gt=0)
    d_safe: float = Field(_default(MPCParams, "d_safe"), ge=0)
    discs: int = Field(_default(MPCParams, "discs"), ge=1)
    max_points: int = Field(_default(MPCParams, "max_points"), ge=0)
    scan_points: int = Field(_default(MPCParams, "scan_points"), ge=0)
    solver: Literal[MPC_SOLVERS] = _default(MPCParams, "solver")  # type: ignore[valid-type]

    @field_validator("rate")
    @classmethod
    def _non_negative(cls, v: tuple[float, float]) -> tuple[float, float]:
        if min(v) < 0:
            raise ValueError("rate weights must be non-negative")
        return v


_CC = ControllerConfig  # the defaults of the controller's fields


class ControllerSpec(Strict):
    """configs/controllers/*.yaml. Defaults: qpctl.controller.ControllerConfig's; the mappings
    (corridor_law, ...) override the defaults of their qpctl dataclasses key by key."""

    joystick_timeout: float = Field(_default(_CC, "joystick_timeout"), gt=0)
    fade_time: float = Field(_default(_CC, "fade_time"), gt=0)
    reference_max_age: float = Field(_default(_CC, "reference_max_age"), gt=0)
    v_star: float = _default(_CC, "v_star")
    printed_laws: bool = _default(_CC, "printed_laws")
    theta_m_star: float | None = _default(_CC, "theta_m_star")  # None: from the camera's extrinsics
    corridor_law: dict[str, float] = {}
    doorway_law: dict[str, float] = {}
    corridor_assist: CorridorAssistSpec = CorridorAssistSpec()
    doorway_assist: dict[str, float] = {}
    fov_fade: float = Field(_default(_CC, "fov_fade"), gt=0)
    doorpost_clearance: float = Field(DOORPOST_CLEARANCE, ge=0)
    force: dict[str, Any] = {}
    solver: str = _default(_CC, "solver")
    wall_safe: float = Field(_default(_CC, "wall_safe"), ge=0)
    wall_gamma: float = Field(_default(_CC, "wall_gamma"), gt=0)
    obstacle_memory: float = Field(_default(_CC, "obstacle_memory"), ge=0)
    wall_danger: tuple[float, float] = _default(_CC, "wall_danger")
    danger: tuple[float, float] = (_default(_CC, "danger_min"), _default(_CC, "danger_max"))
    mpc: MPCSpec = MPCSpec()
    group_joining: dict[str, Any] = {}


def _read_yaml(path: Path, what: str) -> dict:
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{what}: file not found: {path}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark else ""
        raise ConfigError(f"{what}: not valid YAML{where}: {path}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{what}: expected a mapping at the top of {path}")
    return data


def _resolve(path: str, base: Path) -> Path:
    """A path a config file names: beside that file, then from the working directory, then
    inside the package (``configs/...`` is the package data, installed or in a checkout)."""
    p = Path(path)
    if p.is_absolute():
        return p
    for root in (base, Path.cwd(), PACKAGE):
        if (root / p).exists():
            return root / p
    return PACKAGE / p


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped in the package (sim/configs/scenarios/NAME.yaml)."""
    return sorted(p.stem for p in SCENARIOS.glob("*.yaml"))


def scenario_path(path: str | Path) -> Path:
    """A scenario's file: ``path`` itself when it exists; else a built-in scenario's name
    (``assisted_corridor_drift``, with or without ``.yaml``), or a path inside the package data
    (``configs/scenarios/assisted_corridor_drift.yaml`` run outside a checkout)."""
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    if len(p.parts) == 1:
        named = SCENARIOS / (p.name if p.suffix == ".yaml" else f"{p.name}.yaml")
        if named.exists():
            return named
    if (PACKAGE / p).exists():
        return PACKAGE / p
    return p


def validate(model: type[BaseModel], data: dict, what: str):
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(x) for x in err["loc"]) or "(top)"
        raise ConfigError(f"{what}: {key}: {err['msg']}") from None


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_scenario(path: str | Path) -> tuple[Scenario, Path]:
    """A scenario (a file, or a built-in scenario's name: :func:`scenario_path`) and its folder."""
    path = scenario_path(path)
    if not path.exists() and len(path.parts) == 1:
        raise ConfigError(f"scenario: no file {path} and no built-in scenario of that name "
                          f"(one of {', '.join(builtin_scenarios())})")
    data = _read_yaml(path, "scenario")
    return validate(Scenario, data, f"scenario {path.name}"), path.resolve().parent


def _build(factory, data: dict, what: str):
    # YAML sequences become tuples, the type of the dataclasses' fields (so that a config read
    # from a file equals the same config built in code)
    data = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return factory(**data)
    except TypeError as exc:
        raise ConfigError(f"{what}: {exc}") from None
    except ValueError as exc:
        raise ConfigError(f"{what}: {exc}") from None


def load_robot(spec: RobotSpec, base: Path) -> tuple[Unicycle | Omnidirectional, dict[str, Mount], dict[str, Mount]]:
    """The true robot, its true cameras by role, and the controller's models of them."""
    rpath = _resolve(spec.config, base)
    rdata = _read_yaml(rpath, "robot config")
    limits = validate(LimitsSpec, rdata.get("limits", {}), f"robot config {rpath.name}: limits")
    foot = validate(FootprintSpec, rdata.get("footprint", {}), f"robot config {rpath.name}: footprint")
    limits = spec.limits or limits
    foot = spec.footprint or foot
    cams: dict[str, Mount] = {}
    for role in CAMERA_ROLES:
        entry = rdata.get("cameras", {}).get(role)
        cdata: dict = {}
        if isinstance(entry, str):
            cpath = _resolve(entry, rpath.parent)
            cdata = _read_yaml(cpath, f"camera {role}")
        elif isinstance(entry, dict):
            cdata = entry
        cdata = _deep_merge(cdata, spec.cameras.get(role, {}))
        cams[role] = validate(CameraSpec, cdata, f"camera {role}").mount()
    models = {
        role: cams[role].with_errors(e.l, e.w, e.h, e.theta) if (e := spec.calibration_error.get(role)) else cams[role]
        for role in CAMERA_ROLES
    }
    footprint = Footprint(foot.length, foot.width, foot.axle_from_rear)
    cls = Unicycle if spec.model == "unicycle" else Omnidirectional
    return cls(limits=limits.limits(spec.model), footprint=footprint), cams, models


def check_start(scn: Scenario, footprint: Footprint, segments: np.ndarray) -> None:
    """Refuse a start the chair could only leave through an obstacle: the reference point beyond
    a wall line, or the footprint touching a wall segment (``segments``: the world's, x1, y1, x2,
    y2) or a person's disc (radius ``BODY_RADIUS``, where a person or a walker is at t = 0).
    Without this the simulator integrates the chair out through the wall and the run can still
    report its goal reached."""
    pose = np.asarray(scn.robot.start, dtype=float)
    half = scn.world.corridor.width / 2
    if abs(pose[1]) >= half:
        raise ConfigError(f"scenario {scn.name}: robot.start: y = {pose[1]:g} m is not inside the corridor "
                          f"(|y| < {half:g} m, world.corridor.width)")
    poly = footprint_world(pose, footprint.corners())
    for seg in segments:
        if polygon_segment_distance(poly, seg[:2], seg[2:]) <= 0.0:
            raise ConfigError(f"scenario {scn.name}: robot.start: the footprint overlaps the wall from "
                              f"({seg[0]:g}, {seg[1]:g}) to ({seg[2]:g}, {seg[3]:g})")
    people = [("world.people", i, p.pose[:2] if p.pose is not None else p.path[0])
              for i, p in enumerate(scn.world.people)]
    people += [(f"world.groups.{g}.members", i, m[:2])
               for g, spec in enumerate(scn.world.groups) for i, m in enumerate(spec.members)]
    for key, i, centre in people:
        if polygon_point_distance(poly, np.asarray(centre, dtype=float)) <= BODY_RADIUS:
            raise ConfigError(f"scenario {scn.name}: robot.start: the footprint overlaps the person {key}.{i} "
                              f"at ({centre[0]:g}, {centre[1]:g}) (a {BODY_RADIUS:g} m disc)")


def load_replay(scn: Scenario, base: Path, footprint: Footprint) -> Placement | None:
    """The recording ``world.replay`` places (None without one): its files read and checked,
    ``t0`` within the recording, nobody replayed on the chair's footprint at the start."""
    spec = scn.world.replay
    if spec is None:
        return None
    where = f"scenario {scn.name}: world.replay"
    root = _resolve(spec.data, base)
    try:
        replay = load_scene(root, spec.scene)
    except OSError as exc:
        raise ConfigError(f"{where}.data: cannot read {spec.scene}'s files under {root} ({exc.strerror or exc}); "
                          "give the ETH/UCY original/ folder (OpenTraj's annotations)") from None
    except ValueError as exc:
        raise ConfigError(f"{where}: {spec.scene}: {exc}") from None
    first, last = replay.span
    if not first <= spec.t0 <= last:
        raise ConfigError(f"{where}.t0: {spec.t0:g} s is outside the recording of {spec.scene} "
                          f"({first:g} to {last:g} s)")
    placement = Placement(replay, spec.t0, spec.origin)
    poly = footprint_world(np.asarray(scn.robot.start, dtype=float), footprint.corners())
    now = placement.at(0.0)
    for pid, centre in zip(now.ids, now.positions):
        if polygon_point_distance(poly, centre) <= BODY_RADIUS:
            raise ConfigError(f"{where}: the footprint at robot.start overlaps {spec.scene}'s person {pid} "
                              f"at ({centre[0]:.2f}, {centre[1]:.2f}) at t = 0 (a {BODY_RADIUS:g} m disc)")
    return placement


_LASER = _default(GroupJoiningParams, "laser")  # the group sensor's default mount (qpctl.laws)


class LaserSpec(Strict):
    """The group sensor (configs/sensors/laser.yaml): mount l, w, h, theta of 3.1 / 6.4.1,
    field of view and range."""

    l: float = _LASER.l
    w: float = _LASER.w
    h: float = Field(_LASER.h, gt=0)
    theta: float = _LASER.theta
    fov_deg: float = Field(240.0, gt=0, le=360)  # GroupJoiningParams's laser: deg2rad(240)
    range: float = Field(5.6, gt=0)
    rate: float = Field(10.0, gt=0)

    def mount(self) -> Mount:
        return Mount(l=self.l, w=self.w, h=self.h, theta=self.theta, fov=float(np.deg2rad(self.fov_deg)))


def load_laser(spec: RobotSpec, base: Path) -> tuple[Mount, float]:
    """The laser's mount and range: the robot config's ``laser`` (a file or a mapping), then the
    scenario's ``robot.laser`` overrides."""
    rpath = _resolve(spec.config, base)
    entry = _read_yaml(rpath, "robot config").get("laser", {})
    data = _read_yaml(_resolve(entry, rpath.parent), "laser") if isinstance(entry, str) else dict(entry or {})
    laser = validate(LaserSpec, _deep_merge(data, spec.laser), "laser")
    return laser.mount(), laser.range


class GroupJoiningSpec(Strict):
    """controller.group_joining (qpctl.laws.GroupJoiningParams)."""

    law: Literal["orbit", "stack", "printed"] = _default(GroupJoiningParams, "law")
    lam: float = Field(_default(GroupOrbitParams, "lam"), gt=0)  # both laws' lambda (GroupStackParams's too)
    orbit: dict[str, float] = {}
    stack: dict[str, Any] = {}
    social: dict[str, float] = {}
    reactive: tuple[float, float] | None = None


def group_params(data: dict, laser: Mount) -> GroupJoiningParams:
    spec = validate(GroupJoiningSpec, data, "controller.group_joining")
    return _build(GroupJoiningParams, dict(
        law=spec.law, laser=laser, reactive=spec.reactive,
        orbit=_build(GroupOrbitParams, {"lam": spec.lam, **spec.orbit}, "controller.group_joining.orbit"),
        stack=_build(GroupStackParams, {"lam": spec.lam, "fov": laser.fov, **spec.stack},
                     "controller.group_joining.stack"),
        social=_build(SocialConstraintParams, spec.social, "controller.group_joining.social"),
    ), "controller.group_joining")


def load_controller(scn: Scenario, base: Path, robot: Unicycle | Omnidirectional,
                    models: dict[str, Mount]) -> ControllerConfig:
    """Controller parameters: configs/controllers/default.yaml, then the scenario's overrides,
    given to :meth:`ControllerConfig.for_robot` with the robot's footprint, the controller's
    camera models, the laser and the corridor width (which computes the rest)."""
    cdata = _read_yaml(CONFIGS / "controllers" / "default.yaml", "controller config")
    cdata = _deep_merge(cdata, scn.controller)
    spec = validate(ControllerSpec, cdata, "controller")
    a = spec.corridor_assist
    try:
        margins = a.margins()
    except ValueError as exc:
        raise ConfigError(f"controller: {exc}") from None
    assist = CorridorAssist(
        x_f=Interval(**a.x_f.model_dump()),
        lam=a.lam,
        interval_gain=a.interval_gain,
        plain_inverse=a.plain_inverse,
        metric=tuple(a.metric),
    )
    laser = load_laser(scn.robot, base)[0]
    return _build(
        ControllerConfig.for_robot,
        dict(
            footprint=robot.footprint,
            corridor_mount=models["corridor"],
            # the door camera is chosen by sim.runner.prepare, from the side of the task's door
            door_mount=models["door_right"],
            corridor_width=a.width or scn.world.corridor.width,
            laser=laser,
            margins=margins,
            theta_m=Interval(**a.theta_m.model_dump()) if a.theta_m is not None else None,
            doorpost_clearance=None if "min_radius" in spec.doorway_law else spec.doorpost_clearance,
            task=scn.task,
            mode=scn.mode,
            dt=scn.dt,
            joystick_timeout=spec.joystick_timeout,
            fade_time=spec.fade_time,
            reference_max_age=spec.reference_max_age,
            v_star=spec.v_star,
            printed_laws=spec.printed_laws,
            corridor_law=_build(CorridorLawGains, spec.corridor_law, "controller.corridor_law"),
            theta_m_star=spec.theta_m_star,
            doorway_law=_build(DoorwayLawParams, spec.doorway_law, "controller.doorway_law"),
            corridor_assist=assist,
            doorway_assist=_build(DoorwayAssistParams, spec.doorway_assist, "controller.doorway_assist"),
            fov_fade=spec.fov_fade,
            force=_build(ForceParams, spec.force, "controller.force"),
            solver=spec.solver,
            wall_safe=spec.wall_safe,
            wall_gamma=spec.wall_gamma,
            obstacle_memory=spec.obstacle_memory,
            wall_danger=spec.wall_danger,
            danger_min=spec.danger[0],
            danger_max=spec.danger[1],
            mpc=MPCParams(**spec.mpc.model_dump()),
            group=group_params(spec.group_joining, laser),
        ),
        "controller",
    )


# -- social spaces (configs/social.yaml) --------------------------------------------------------
class PersonalSpaceSpec(Strict):
    front: float = Field(_default(PersonalSpace, "front"), gt=0)
    side: float = Field(_default(PersonalSpace, "side"), gt=0)
    rear: float = Field(_default(PersonalSpace, "rear"), gt=0)
    speed_gain: float = Field(_default(PersonalSpace, "speed_gain"), ge=0)
    dominant: Literal["none", "left", "right"] = _default(PersonalSpace, "dominant")
    dominant_ratio: float = Field(_default(PersonalSpace, "dominant_ratio"), gt=0, le=1)
    blend: float = Field(_default(PersonalSpace, "blend"), ge=0)
    amplitude: float = Field(_default(PersonalSpace, "amplitude"), gt=0)


class InteractionSpaceSpec(Strict):
    amplitude: float = Field(_default(InteractionSpace, "amplitude"), gt=0)
    min_radius: float = Field(_default(InteractionSpace, "min_radius"), gt=0)


class FFormationSpec(Strict):
    stride: float = Field(STRIDE, gt=0)
    body_radius: float = Field(BODY_RADIUS, ge=0)
    clearance_margin: float = Field(0.1, ge=0)


class SocialSpec(Strict):
    level: float = Field(_default(PersonalSpace, "level"), gt=0, lt=1)
    personal_space: PersonalSpaceSpec = PersonalSpaceSpec()
    interaction_space: InteractionSpaceSpec = InteractionSpaceSpec()
    fformation: FFormationSpec = FFormationSpec()

    def personal(self) -> PersonalSpace:
        return PersonalSpace(level=self.level, **self.personal_space.model_dump())

    def interaction(self) -> InteractionSpace:
        return InteractionSpace(level=self.level, **self.interaction_space.model_dump())


def load_social(overrides: dict | None = None) -> SocialSpec:
    """Social-space and F-formation parameters: configs/social.yaml, then ``overrides``. The
    simulator measures personal-space encroachments with its personal space."""
    data = _deep_merge(_read_yaml(CONFIGS / "social.yaml", "social config"), overrides or {})
    return validate(SocialSpec, data, "social")
