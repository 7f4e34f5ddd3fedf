"""SharedController: one ``step()`` per control tick.

It limits the user's command to the bounds before any blend (the velocity box, and the rate
bounds along the user's own limited command, see :meth:`SharedController._limit_user`), runs the task and mode it was configured with, enforces level 0 on the output,
and never raises inside the loop: untrusted inputs (NaN, infinity, a stale joystick) give a
command that decelerates toward rest within the bounds and a recorded fault; a feature that is
not seen fades its task out (over ``fade_time``) with a fault, without stopping the chair.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .activation import interval_activation, ramp
from .blend.analytic import (
    DoorwayAssistParams,
    danger_assistance,
    doorway_alpha,
    doorway_blend,
    linear_blend,
    projection_blend,
)
from .checks import non_negative, positive
from .corridor_limits import CorridorMargins, theta_m_limits
from .features.corridor import CorridorFeatures, corridor_jacobian, desired_theta_m
from .features.doorpost import DoorpostFeature, doorpost_points
from .frames import Mount, wrap_angle
from .blend.qp import qp_doorway, qp_guideline, qp_interval, qp_linear, qp_projection
from .clearance import disc_clearance, nearest_obstacles, pose_from_features, wall_clearance, wall_clearance_at
from .haptics import ForceParams, force_feedback
from .hqp import DEFAULT_SOLVER, SOLVERS, HQPResult, solve_hqp
from .task import Task, barrier_constraint, interval
from .laws import (
    CorridorLawGains,
    DoorwayLawParams,
    corridor_following,
    corridor_following_printed,
    doorway_passing,
    doorway_passing_printed,
)
from .robot import Footprint, Unicycle
from .features.group import GroupFeatures, to_robot_frame
from .laws import (
    OPEN_LOOP_OMEGA,
    GroupJoiningParams,
    GroupStackParams,
    group_joining_stack,
    group_orbit,
    group_qp_levels,
    reactive_speed_scale,
    social_constraint,
)
from .mpc import MPCParams, RecedingHorizon, Surroundings, corridor_frame, corridor_walls, with_people

Array = NDArray[np.float64]

X_F_AT_INFINITY = 1e3
WALL_MODES = ("qp", "qp_mpc")  # the modes whose wall rows use the corridor pose
FEATURE_MARGIN = 0.01  # qp mode: features are kept this far inside their hard limits (x_f, rad)
DOORPOST_CLEARANCE = 0.1  # m, side clearance the corrected doorway law keeps from the doorpost (ours)
INTIMATE_ZONE = 0.45  # m, Hall's intimate distance (5.2)
OBSTACLE_CELL = 0.05  # m: the laser's remembered obstacle points keep one per cell of this side

TASK_MODES = {
    "corridor_following": ("none", "autonomous", "analytic", "qp", "qp_projection", "qp_interval", "qp_mpc"),
    "doorway_passing": ("none", "autonomous", "analytic", "qp", "qp_doorway", "qp_mpc"),
    "navigation": ("none", "autonomous", "analytic", "analytic_uniform", "qp", "qp_linear", "qp_mpc"),
    "group_joining": ("autonomous", "qp"),
}


class _Unsafe(Exception):
    """Raised inside a tick when the blend cannot give a trusted command (a failed QP)."""


@dataclass(frozen=True)
class Interval:
    """Activation interval of (4.3): hard limits lower < upper, safe interval inside."""

    lower: float
    lower_safe: float
    upper_safe: float
    upper: float

    def __post_init__(self) -> None:
        # refused here, not at the first tick inside the loop (NaN fails every comparison)
        if not self.lower < self.lower_safe <= self.upper_safe < self.upper:
            raise ValueError(f"interval: need lower < lower_safe <= upper_safe < upper, got {self}")

    def activation(self, x: float) -> float:
        return float(interval_activation(x, self.lower, self.lower_safe, self.upper_safe, self.upper))


@dataclass(frozen=True)
class CorridorAssist:
    """Assisted corridor following (4.1): intervals of (4.3) for x_f and theta_m, gain lambda.
    ``plain_inverse`` replaces the continuous inverse (4.4) by pinv(H J) H of (4.1), for
    comparison only. The theta_m default is 4.1.5's own numbers with its lower labels put
    right; :meth:`ControllerConfig.for_robot` (which ``sim.config`` calls) derives the interval
    from the footprint, the corridor camera and the width by (4.11)-(4.12) instead
    (:mod:`qpctl.corridor_limits`)."""

    x_f: Interval = Interval(-0.9, -0.3, 0.3, 0.9)
    theta_m: Interval = Interval(-0.8, -0.55, -0.2, 0.3)
    lam: float = 0.3
    # interval tasks (qp modes): a feature may approach its bound at most at this rate times its
    # distance to it. Not lam: at 0.3 the x_f row binds mid-interval, where J is nearly
    # singular, and the vertex it makes with the theta_m row moves fast (see tests/test_blend_qp)
    interval_gain: float = 1.0
    plain_inverse: bool = False
    metric: tuple[float, float] = (10.0, 1.0)  # weights of (v, omega) in the inverses, see projection_blend
    width: float = 1.8  # corridor width the controller assumes (estimated at the start, 4.1.5)


@dataclass(frozen=True)
class ControllerConfig:
    task: str = "corridor_following"
    mode: str = "analytic"
    dt: float = 0.05
    joystick_timeout: float = 0.5
    fade_time: float = 0.5
    v_star: float = 0.2
    corridor_mount: Mount = Mount(l=0.4, w=0.32, h=0.8, theta=0.0, fov=np.deg2rad(85.0))
    door_mount: Mount = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88, fov=np.deg2rad(100.0))
    printed_laws: bool = False
    corridor_law: CorridorLawGains = CorridorLawGains()
    theta_m_star: float | None = None  # None: from the model's extrinsics
    doorway_law: DoorwayLawParams = DoorwayLawParams()
    corridor_assist: CorridorAssist = CorridorAssist()
    doorway_assist: DoorwayAssistParams = DoorwayAssistParams()
    fov_fade: float = 0.15  # a doorpost's weight fades over this angle before the image edge [rad]
    force: ForceParams = ForceParams()
    solver: str = DEFAULT_SOLVER  # QP modes: any name of qpctl.hqp.SOLVERS
    wall_safe: float = 0.05  # qp mode: footprint clearance the wall barrier keeps [m]
    wall_gamma: float = 2.0  # qp mode: barrier rate d_dot >= -gamma (d - d_safe) [1/s]
    wall_danger: tuple[float, float] = (0.05, 0.3)  # qp mode: d_A_min, d_A_max of (7.8) for walls [m]
    danger_min: float = 0.5  # d_A_min of (7.8), 7.3.1
    danger_max: float = 3.0  # d_A_max of (7.8), 7.3.1
    obstacle_memory: float = 3.0  # qp mode: an obstacle out of view is kept while this near, moved by odometry [m]
    mpc: MPCParams = MPCParams()  # qp_mpc mode: horizon, weights, solver (qpctl.mpc)
    group: GroupJoiningParams = GroupJoiningParams()  # group_joining task (chapter 6)

    def __post_init__(self) -> None:
        modes = TASK_MODES.get(self.task)
        if modes is None:
            raise ValueError(f"task: unknown task {self.task!r} (one of {', '.join(TASK_MODES)})")
        if self.mode not in modes:
            raise ValueError(f"mode: {self.mode!r} is not a mode of task {self.task!r} ({', '.join(modes)})")
        if not positive(self.dt, self.joystick_timeout, self.fade_time):
            raise ValueError("dt, joystick_timeout and fade_time must be positive")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: {self.solver!r} is not one of {', '.join(SOLVERS)}")
        for name, (lo, hi) in (("danger", (self.danger_min, self.danger_max)), ("wall_danger", self.wall_danger)):
            if not 0 <= lo < hi:
                raise ValueError(f"{name}: need 0 <= d_A_min < d_A_max, got {lo}, {hi}")
        if not (positive(self.fov_fade, self.wall_gamma) and non_negative(self.wall_safe, self.obstacle_memory)):
            raise ValueError("fov_fade and wall_gamma must be positive, wall_safe and obstacle_memory non-negative")
        a = self.corridor_assist
        if not positive(a.metric, a.lam, a.interval_gain):
            raise ValueError("corridor_assist: metric weights, lam and interval_gain must be positive")

    @classmethod
    def for_robot(
        cls,
        footprint: Footprint,
        corridor_mount: Mount,
        door_mount: Mount,
        corridor_width: float,
        *,
        laser: Mount | None = None,
        margins: CorridorMargins = CorridorMargins(),
        theta_m: Interval | None = None,
        doorpost_clearance: float | None = DOORPOST_CLEARANCE,
        **fields,
    ) -> "ControllerConfig":
        """The configuration of a robot, with what depends on its geometry computed from it.

        ``footprint``: the robot's; ``corridor_mount`` / ``door_mount``: the controller's models of
        the corridor and door cameras; ``corridor_width`` [m]: the corridor width the controller
        assumes (estimated at the start, 4.1.5); ``laser``: the group sensor (group_joining).
        ``fields``: any other field of the config (task, mode, dt, gains, ...), defaults otherwise.

        Computed here:

        * ``corridor_assist.theta_m``: (4.11)-(4.12) with the corrections of
          :mod:`qpctl.corridor_limits`, from ``margins``, unless ``theta_m`` is given;
          ``corridor_assist.width`` is ``corridor_width`` (the rest of ``corridor_assist``,
          e.g. x_f and lam, comes from the ``corridor_assist`` field or its defaults);
        * ``theta_m_star``: from the corridor camera's extrinsics (3.2.4) unless given;
        * ``doorway_law.min_radius``: half the footprint's width plus ``doorpost_clearance``
          (None: the ``doorway_law`` field's own min_radius is kept);
        * ``group``: with ``laser``, and no ``group`` field, the defaults for that sensor (its mount,
          and k1 = fov / 120 of (6.15) from its field of view).

        Raises ValueError (a message naming the key) on a bad value, as the constructor does.
        """
        assist = fields.pop("corridor_assist", None) or CorridorAssist()
        if theta_m is None:
            theta_m = Interval(*theta_m_limits(corridor_width, corridor_mount, footprint, margins))
        fields["corridor_assist"] = replace(assist, theta_m=theta_m, width=corridor_width)
        if fields.get("theta_m_star") is None:
            fields["theta_m_star"] = desired_theta_m(corridor_mount)
        law = fields.pop("doorway_law", None) or DoorwayLawParams()
        if doorpost_clearance is not None:
            law = replace(law, min_radius=footprint.width / 2 + doorpost_clearance)
        fields["doorway_law"] = law
        if laser is not None and fields.get("group") is None:
            fields["group"] = GroupJoiningParams(laser=laser, stack=GroupStackParams(fov=laser.fov))
        return cls(corridor_mount=corridor_mount, door_mount=door_mount, **fields)


@dataclass(frozen=True)
class Observation:
    """What the controller receives each tick. ``v_op`` is the raw joystick command sampled at
    ``joystick_t``; ``v_f`` is the part of it caused by the feedback force (passive form 4.10);
    ``v_r`` and ``danger_distance`` feed the (7.7) sharing; ``confidence`` is P_g (7.2.3)."""

    t: float
    v_op: Array
    joystick_t: float
    corridor: CorridorFeatures | None = None
    doorposts: tuple[DoorpostFeature, ...] = ()
    v_f: Array | None = None
    v_r: Array | None = None
    danger_distance: float | None = None
    confidence: float = 1.0
    group: GroupFeatures | None = None  # group_joining: the group the laser sees (6.4.2)
    people: Array | None = None  # (n, 4) people the laser sees: x, y, vx, vy in the robot frame
    obstacles: Array | None = None  # (n, 2) the laser's other returns (walls) in F_r; None: no scan this tick


@dataclass(frozen=True)
class Command:
    u: Array  # the command sent, inside level 0
    assist: Array  # (alpha_v, alpha_omega) the mode applied
    force: Array  # joystick force (f_x, f_y) [N]
    u_blend: Array  # the blend's output before the level-0 clamp
    v_op: Array  # the user's command as the blend received it (limited to level 0)
    clamped: bool  # level 0 changed the blend's output
    diagnostics: dict[str, float] = field(default_factory=dict)
    faults: tuple[str, ...] = ()


def _finite(*values) -> bool:
    # (math.isfinite for the scalars: numpy costs microseconds per call on them)
    return all(math.isfinite(v) if isinstance(v, float) else bool(np.isfinite(np.asarray(v, dtype=float)).all())
               for v in values if v is not None)


class SharedController:
    """Runs ``config.task`` in ``config.mode`` for a unicycle; holds u_prev and the latches."""

    def __init__(self, config: ControllerConfig, robot: Unicycle | None = None) -> None:
        self.config = config
        self.robot = robot or Unicycle()
        # qp_mpc: the casadi model is built once, here, never in the loop
        self._mpc = (RecedingHorizon(config.mpc, self.robot.limits, self.robot.footprint)
                     if config.mode == "qp_mpc" else None)
        self.reset()

    def reset(self, u0: Array | None = None) -> None:
        self.u_prev = np.zeros(self.robot.m) if u0 is None else np.asarray(u0, dtype=float)
        self._v_op_prev = self.u_prev.copy()
        self._t_prev: float | None = None
        self._corridor_seen = 1.0
        self._corridor_last: CorridorFeatures | None = None
        self._circular: dict[int, bool] = {}
        self._posts: dict[int, Array] = {}  # doorpost -> its point in F_r, seen or remembered
        self._laser_points = np.zeros((0, 2))  # the laser's obstacle points in F_r, seen or remembered
        self._hold: dict[int, float] = {}
        self._target: int | None = None
        self._last_level: dict[int, float] = {}
        self._warm: tuple = ()
        self._plan: Array | None = None  # qp_mpc: last tick's inputs over the horizon
        self._corridor_pose: Array | None = None  # (0, y, theta) from the centre line, carried by odometry
        self._group_z_max: float | None = None  # group_joining: Z_max of (6.14), latched at first sighting
        self._group_last: GroupFeatures | None = None

    @property
    def theta_m_star(self) -> float:
        c = self.config
        return desired_theta_m(c.corridor_mount) if c.theta_m_star is None else c.theta_m_star

    # -- the tick ---------------------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        dt = self.config.dt
        faults: list[str] = []
        try:
            dt = self._tick(obs.t)
            # what the chair remembers moves with it on every tick, safe stops included
            self._carry_memories(dt)
            if not _finite(obs.t, obs.v_op, obs.joystick_t, obs.v_f, obs.v_r, obs.confidence, obs.people,
                           obs.obstacles):
                return self._safe(dt, "non_finite_input")
            if obs.people is not None and len(obs.people) and np.shape(obs.people)[1:] != (4,):
                return self._safe(dt, "bad_people_input")  # rows of x, y, vx, vy in F_r
            if obs.obstacles is not None and len(obs.obstacles) and np.shape(obs.obstacles)[1:] != (2,):
                return self._safe(dt, "bad_obstacles_input")  # rows of x, y in F_r
            self._see_obstacles(obs)
            if obs.t - obs.joystick_t > self.config.joystick_timeout:
                return self._safe(dt, "stale_joystick")
            limits = self.robot.limits
            v_op = self._limit_user(np.asarray(obs.v_op, dtype=float), dt)
            box = limits.level0_box(self.u_prev, dt)
            u_blend, assist, force, diag = self._blend(obs, v_op, dt, box, faults)
            u = limits.clamp(u_blend, self.u_prev, dt)
            if "share" in diag:
                # the force points along the correction actually applied, after the clamp
                force = force_feedback(u, v_op, diag["share"], self.config.force)
            if not _finite(u_blend, u, assist, force):
                return self._safe(dt, "non_finite_output", faults)
        except _Unsafe as exc:
            return self._safe(dt, str(exc), faults)
        except Exception as exc:  # the loop must never raise: record and stop safely
            return self._safe(dt, f"internal_error:{type(exc).__name__}", faults)
        clamped = bool(np.any(np.abs(u - u_blend) > 1e-12))
        self.u_prev = u
        return Command(u, assist, force, u_blend, v_op, clamped, diag, tuple(faults))

    def _limit_user(self, v_op: Array, dt: float) -> Array:
        """The user's command inside the velocity box, rate-limited along its own history.

        Limiting it around u_prev instead (level 0 of the output) would feed the blend's own
        output back as the user's wish: under a partial assistance A the blend then settles at
        omega_r + (1 - A) du dt / A instead of (1 - A) omega_op + A omega_r, so the robot keeps
        the turn it started (seen in the 4.2.3 runs). When nothing is active the output equals
        this command, which moves by at most du dt per tick like any level-0 command.
        """
        lim = self.robot.limits
        step = lim.du_max * dt
        v = np.clip(np.clip(v_op, lim.u_min, lim.u_max), self._v_op_prev - step, self._v_op_prev + step)
        self._v_op_prev = v
        return v

    def _tick(self, t: float) -> float:
        """The period since the last tick; the nominal one when the stamp cannot be trusted, and
        then the clock moves on by that period, so the next tick's rate box is not widened."""
        dt = self.config.dt
        if self._t_prev is not None and np.isfinite(t) and 0 < t - self._t_prev < 10 * self.config.dt:
            dt = t - self._t_prev
        if np.isfinite(t):
            self._t_prev = t
        elif self._t_prev is not None:
            self._t_prev += dt
        return dt

    def _safe(self, dt: float, fault: str, faults: list[str] | None = None) -> Command:
        u = self.robot.limits.decelerate(self.u_prev, dt)
        self.u_prev = u
        # the user's limited command restarts from what the chair does: otherwise, once inputs
        # are trusted again, it would ramp back from its old value even if the user asks for 0
        self._v_op_prev = u.copy()
        zero = np.zeros(self.robot.m)
        return Command(u, zero, zero, u, zero, False, {}, tuple((faults or []) + [fault]))

    # -- modes ------------------------------------------------------------------------------
    def _blend(self, obs: Observation, v_op: Array, dt: float, box, faults: list[str]):
        c = self.config
        zero = np.zeros(2)
        if c.mode == "none":
            return v_op, zero, zero, {}
        if c.mode == "qp_mpc":
            return self._receding(obs, v_op, dt, box, faults)
        if c.task == "corridor_following":
            return self._corridor(obs, v_op, dt, box, faults)
        if c.task == "doorway_passing":
            return self._doorway(obs, v_op, box, faults)
        if c.task == "group_joining":
            return self._group(obs, box, faults)
        return self._navigation(obs, v_op, box, faults)

    def _qp(self, result: HQPResult, diag: dict[str, float]) -> Array:
        """The QP's command, or the safe command when the solve failed."""
        if not result.ok:  # a level not solved: the safe command, and the fault names the level
            kind, level = result.status.split(":")[:2]  # "truncated: level 3: why" -> qp_truncated_level_3
            raise _Unsafe(f"qp_{kind}_{level.strip().replace(' ', '_')}")
        self._warm = result.warm
        diag["solve_us"] = result.solve_time * 1e6
        for i, level in enumerate(result.levels):
            diag[f"residual_{i + 1}"] = level.residual
        return result.u

    def _receding(self, obs: Observation, v_op: Array, dt: float, box, faults: list[str]):
        """qp_mpc: v_r and A as the task's (7.7) / (4.13) sharing gives them, the walls (from
        the corridor features), the doorposts or the people (navigation, kept out of their
        intimate zone) it sees, then one receding-horizon QP of :mod:`qpctl.mpc` about last
        tick's plan. A failed solve is unsafe (the safe command)."""
        c, zero = self.config, np.zeros(2)
        x0, env = np.zeros(3), Surroundings.none()
        if c.task == "doorway_passing":
            _, A, _, diag = self._doorway(obs, v_op, box, faults)
            v_r = np.array([0.0, diag.get("omega_r", 0.0)])
            env = Surroundings(np.zeros((0, 3)), self._remembered_posts(obs)[: c.mpc.max_points])
        elif c.task == "navigation":
            _, A, _, diag = self._navigation(obs, v_op, box, faults)
            v_r = v_op if obs.v_r is None or not _finite(obs.v_r) else np.asarray(obs.v_r, dtype=float)
            f = obs.corridor
            if f is not None and f.valid and _finite(f.x_f, f.theta_m) and abs(f.x_f) < X_F_AT_INFINITY:
                x0, env = corridor_frame(f, c.corridor_mount, c.corridor_assist.width)
            if obs.people is not None and len(obs.people) and _finite(obs.people):
                env = with_people(env, obs.people, x0, c.mpc.max_points, INTIMATE_ZONE)
        else:
            f = self._corridor_features(obs, dt, faults)
            if f is None:
                return v_op, zero, zero, {}
            seen = self._corridor_seen
            x0, env = self._corridor_pose, corridor_walls(c.corridor_assist.width)
            omega = corridor_following(f, c.corridor_mount, float(v_op[0]), self.theta_m_star, c.corridor_law)
            v_r = np.array([v_op[0], omega])
            clearance = wall_clearance_at(*x0[1:], self.robot.footprint, c.corridor_assist.width).smallest
            A = danger_assistance(clearance, *c.wall_danger, confidence=obs.confidence) * seen
            diag = {"omega_r": omega, "visibility": seen, "clearance_model": clearance}
        result = self._mpc.solve(x0, (1.0 - A) * v_op + A * v_r, self.u_prev, dt, env, self._plan)
        if not result.ok:
            self._plan = None
            raise _Unsafe(f"qp_mpc_{result.status}")
        self._plan = result.plan
        diag.update({"alpha_v": A[0], "alpha_omega": A[1], "mpc_rows": float(result.rows), "mpc_slack": result.slack,
                     "solve_us": result.solve_time * 1e6})
        # the stick feels the correction the plan applies, as in the other modes
        diag.setdefault("share", float(np.max(A)))
        return result.u, A, zero, diag

    def _corridor_features(self, obs: Observation, dt: float, faults: list[str]) -> CorridorFeatures | None:
        """Latest trusted corridor features, and the visibility weight that fades the task."""
        f = obs.corridor
        # a vanishing point this far out is at infinity: the chair faces a wall (3.2.3)
        seen = f is not None and f.valid and _finite(f.x_f, f.theta_m, f.y_f) and abs(f.x_f) < X_F_AT_INFINITY
        step = dt / self.config.fade_time
        self._corridor_seen = float(np.clip(self._corridor_seen + (step if seen else -step), 0.0, 1.0))
        if seen:
            self._corridor_last = f
            if self.config.mode in WALL_MODES:
                # without features (the camera faces a wall) this pose, carried by odometry
                # (_carry_memories), keeps the walls a constraint
                self._corridor_pose = np.array([0.0, *pose_from_features(f, self.config.corridor_mount)])
        else:
            faults.append("corridor_features_lost")
        return self._corridor_last

    def _corridor(self, obs: Observation, v_op: Array, dt: float, box, faults: list[str]):
        c = self.config
        f = self._corridor_features(obs, dt, faults)
        seen = self._corridor_seen
        if f is None:
            return (np.array([c.v_star, 0.0]) if c.mode == "autonomous" else v_op), np.zeros(2), np.zeros(2), {}
        if c.mode == "autonomous":
            if c.printed_laws:
                w = corridor_following_printed(f, c.corridor_mount, c.v_star, c.corridor_law.lam, self.theta_m_star)
            else:
                w = corridor_following(f, c.corridor_mount, c.v_star, self.theta_m_star, c.corridor_law)
            u = np.array([c.v_star, seen * w])
            return u, np.array([0.0, 1.0]) * seen, np.zeros(2), {"omega_r": w, "visibility": seen}
        a = c.corridor_assist
        J = corridor_jacobian(f, c.corridor_mount)
        e = np.array([f.x_f, f.theta_m - self.theta_m_star])
        h = seen * np.array([a.x_f.activation(f.x_f), a.theta_m.activation(f.theta_m)])
        if c.mode in ("qp", "qp_projection", "qp_interval"):
            return self._corridor_qp(f, J, e, h, seen, v_op, box, obs.confidence)
        blend = projection_blend(v_op, J, e, h, a.lam, obs.v_f, plain=a.plain_inverse, metric=np.array(a.metric))
        diag = {"h_xf": h[0], "h_theta_m": h[1], "v_r": blend.v_r[0], "omega_r": blend.v_r[1],
                "visibility": seen, "share": float(np.linalg.norm(blend.JpJ, 2))}
        return blend.u, np.clip(np.diag(blend.JpJ), 0.0, 1.0), np.zeros(2), diag

    def _corridor_qp(self, f: CorridorFeatures, J: Array, e: Array, h: Array, seen: float, v_op: Array, box,
                     confidence: float):
        c, a = self.config, self.config.corridor_assist
        diag = {"h_xf": h[0], "h_theta_m": h[1], "visibility": seen}
        metric = np.array(a.metric)
        if c.mode == "qp":
            return self._corridor_guideline(f, J, seen, v_op, box, confidence, diag)
        if c.mode == "qp_projection":
            lim = self.robot.limits
            result = qp_projection(v_op, J, e, h, a.lam, *box, metric, c.solver, self._warm, (lim.u_min, lim.u_max))
            diag["share"] = float(np.max(h))
        else:
            s = f.as_array()
            lower = np.array([a.x_f.lower_safe, a.theta_m.lower_safe])
            upper = np.array([a.x_f.upper_safe, a.theta_m.upper_safe])
            # a feature that is not seen fades out: its interval widens to nothing
            far = (1.0 - seen) * 1e3
            result = qp_interval(v_op, J, s, np.minimum(lower, s) - far, np.maximum(upper, s) + far, a.interval_gain, *box,
                                 metric, c.solver, self._warm)
            diag["share"] = 1.0
        u = self._qp(result, diag)
        # a mixture of subset commands (qp_projection) is put into level 0 afterwards: report
        # the mixture as the blend's output, so that the clamp shows as one
        blend = u if result.unclipped is None else result.unclipped
        return blend, (np.abs(u - v_op) > 1e-6).astype(float), np.zeros(2), diag

    def _corridor_guideline(self, f, J, seen, v_op, box, confidence, diag):
        """The chapter 8 order (:func:`qp_guideline`) for the corridor: (1) the walls, a
        barrier on each footprint corner's clearance from the pose the features give (carried
        by odometry while they are lost, so the walls never fade); (2) the
        features kept inside their hard limits; (3) the corrected corridor law's omega shared
        with the user's by A P_g of (7.8)-(7.9), from the smallest clearance."""
        c, a = self.config, self.config.corridor_assist
        wc = wall_clearance_at(*self._corridor_pose[1:], self.robot.footprint, a.width)
        walls = barrier_constraint("walls", wc.d, wc.grad, c.wall_safe, c.wall_gamma)
        s = f.as_array()
        far = (1.0 - seen) * 1e3  # a feature that is not seen fades out: its interval widens
        # held a margin inside the hard limits: a user who keeps pushing holds a feature on its
        # bound, where the true geometry's second-order motion within a tick overshoots by ~1e-9
        lower = np.minimum([a.x_f.lower + FEATURE_MARGIN, a.theta_m.lower + FEATURE_MARGIN], s) - far
        upper = np.maximum([a.x_f.upper - FEATURE_MARGIN, a.theta_m.upper - FEATURE_MARGIN], s) + far
        g = a.interval_gain
        keep = interval("features", J, g * (lower - s), g * (upper - s))
        omega = corridor_following(f, c.corridor_mount, float(v_op[0]), self.theta_m_star, c.corridor_law)
        A = danger_assistance(wc.smallest, *c.wall_danger, confidence=confidence) * seen
        result = qp_guideline([walls], [keep], v_op, np.array([v_op[0], omega]), A, *box, np.array(a.metric),
                              c.solver, self._warm)
        u = self._qp(result, diag)
        diag.update({"clearance_model": wc.smallest, "omega_r": omega, "alpha_v": A[0], "alpha_omega": A[1],
                     "share": float(A[1])})
        return u, A, np.zeros(2), diag

    def _doorway(self, obs: Observation, v_op: Array, box, faults: list[str]):
        """(3.30) alone (autonomous) or shared by (4.13) with alpha per doorpost, largest used."""
        c = self.config
        law = doorway_passing_printed if c.printed_laws else doorway_passing
        seen = [f for f in obs.doorposts if f.valid and _finite(f.phi_d, f.r) and f.r > 0]
        if c.mode == "autonomous":
            # the autonomous law servos one doorpost: the nearest at its first sighting (3.3)
            if self._target is None and seen:
                self._target = min(seen, key=lambda f: f.r).ident
            seen = [f for f in seen if f.ident == self._target]
        best = None
        for f in seen:
            was_circular = self._circular.get(f.ident, False)
            out = law(f, c.door_mount, c.doorway_law, was_circular)
            self._circular[f.ident] = out.circular
            alpha, a_i, a_l = doorway_alpha(f.r, out.error, self._hold.get(f.ident), c.doorway_assist)
            if not out.circular:
                self._last_level[f.ident] = a_l
            elif not was_circular and not c.printed_laws:
                # (4.16): alpha_L keeps the value it had when r reached m, before the switch
                self._hold[f.ident] = self._last_level.get(f.ident, a_l)
                alpha, a_i, a_l = doorway_alpha(f.r, out.error, self._hold[f.ident], c.doorway_assist)
            elif not was_circular:
                self._hold[f.ident] = a_l
            if not c.printed_laws:
                alpha *= doorpost_weight(f, c.door_mount, c.fov_fade)
            if best is None or alpha > best[0]:
                best = (alpha, a_i, a_l, out, f)
        if best is None:
            faults.append("doorpost_not_seen")
            if c.mode == "qp":  # no doorpost to servo, but those passed still constrain
                return self._doorway_guideline(obs, v_op, 0.0, np.zeros(2), box, {})
            u = np.array([c.v_star, 0.0]) if c.mode == "autonomous" else v_op
            return u, np.zeros(2), np.zeros(2), {}
        alpha, a_i, a_l, out, f = best
        v = c.v_star if c.mode == "autonomous" else float(np.exp(-alpha) * v_op[0])
        omega_r = out.omega_at(v)
        diag = {"alpha": alpha, "alpha_I": a_i, "alpha_L": a_l, "omega_r": omega_r, "phi_d": f.phi_d,
                "phi_star": out.phi_star, "phi_error": out.error, "r": f.r, "circular": out.branch}
        if c.mode == "autonomous":
            return np.array([c.v_star, omega_r]), np.array([0.0, 1.0]), np.zeros(2), diag
        # omega_r is computed for the speed (4.13a) actually drives, exp(-alpha) v_op
        assist = np.array([1.0 - np.exp(-alpha), alpha])
        if c.mode == "qp_doorway":
            return self._qp(qp_doorway(v_op, omega_r, alpha, *box, c.solver, self._warm), diag), assist, np.zeros(2), diag
        if c.mode == "qp":
            return self._doorway_guideline(obs, v_op, omega_r, assist * obs.confidence, box, diag)
        return doorway_blend(v_op, omega_r, alpha), assist, np.zeros(2), diag

    def _doorway_guideline(self, obs: Observation, v_op: Array, omega_r: float, A: Array, box, diag):
        """(4.13)'s weights as the sharing level (v_r = (0, omega_r)), under a barrier on each
        doorpost seen now or remembered."""
        c = self.config
        posts = disc_clearance(self.robot.footprint, self._remembered_posts(obs), 0.0)
        safety = [barrier_constraint("doorposts", posts.d, posts.grad, c.wall_safe, c.wall_gamma)] if posts.d.size else []
        result = qp_guideline(safety, [], v_op, np.array([0.0, omega_r]), A, *box, None, c.solver, self._warm)
        diag["clearance_model"] = float(np.min(posts.d, initial=np.inf))
        return self._qp(result, diag), A, np.zeros(2), diag

    def _carry_memories(self, dt: float) -> None:
        """Move what was perceived before by the command sent over the last tick (odometry):
        the remembered doorposts (F_r), dropped beyond ``obstacle_memory`` m, the laser's
        remembered obstacle points, and the pose in the corridor frame that the wall rows of qp
        and qp_mpc use."""
        if not self._posts and self._corridor_pose is None and not len(self._laser_points):
            return
        step = self.robot.integrate(np.zeros(3), self.u_prev, dt)
        c, s = np.cos(step[2]), np.sin(step[2])
        self._laser_points = (self._laser_points - step[:2]) @ np.array([[c, -s], [s, c]])
        moved = {}
        for ident, p in self._posts.items():
            q = p - step[:2]
            q = np.array([c * q[0] + s * q[1], -s * q[0] + c * q[1]])
            if np.hypot(*q) <= self.config.obstacle_memory:
                moved[ident] = q
        self._posts = moved
        if self._corridor_pose is not None:
            self._corridor_pose = self.robot.integrate(self._corridor_pose, self.u_prev, dt)

    def _remembered_posts(self, obs: Observation) -> Array:
        """The doorposts in F_r: those seen now, and those seen before and still remembered
        (:meth:`_carry_memories`), nearest first. A doorpost leaves the camera's view as the
        chair comes alongside it, which is when the footprint can still hit it; a time limit
        would let a user who keeps pushing drive into it."""
        for f in obs.doorposts:
            point = doorpost_points((f,), self.config.door_mount, 1)
            if len(point):
                self._posts[f.ident] = point[0]
        points = np.array(list(self._posts.values())).reshape(-1, 2)
        return points[np.argsort(np.hypot(points[:, 0], points[:, 1]))]

    def _see_obstacles(self, obs: Observation) -> None:
        """Merge this tick's laser returns into the obstacle points remembered in F_r (moved by
        odometry, :meth:`_carry_memories`): the laser has a blind rear sector, which the chair's
        back swings into when it turns in place beside a wall. Within the field of view the
        scan replaces the memory; out of it, the memory stays while within the group QP's
        reach. A tick without a scan (``obstacles`` None: the laser is slower than the control
        loop) leaves the memory as it is; a scan without returns clears the view."""
        if obs.obstacles is None:
            return
        laser, reach = self.config.group.laser, self.config.group.social.obstacle_reach
        old = self._laser_points
        bearing = wrap_angle(np.arctan2(old[:, 1] - laser.w, old[:, 0] - laser.l) - laser.theta)
        old = old[np.abs(bearing) > laser.fov / 2]
        # out of view, one point per cell is memory enough and bounds it whatever the chair
        # does: the one remembered longest (first in the memory), so that it moves on with
        # the chair's motion instead of being replaced, tick after tick, by the point that has
        # just left the view; thinned apart from the scan, whose points leave the view next tick
        _, first = np.unique(np.floor(old / OBSTACLE_CELL), axis=0, return_index=True)
        points = np.vstack([old[np.sort(first)], np.asarray(obs.obstacles, dtype=float).reshape(-1, 2)])
        self._laser_points = points[disc_clearance(self.robot.footprint, points, 0.0).d <= reach]

    def _navigation(self, obs: Observation, v_op: Array, box, faults: list[str]):
        """(7.7) with A from the distance to danger (7.8)-(7.9), scaled by P_g (7.2.3)."""
        c = self.config
        d = obs.danger_distance  # +inf: nothing dangerous in range
        if obs.v_r is None or d is None or np.isnan(d) or d == -np.inf:
            faults.append("no_robot_command")
            return v_op, np.zeros(2), np.zeros(2), {}
        v_r = np.asarray(obs.v_r, dtype=float)
        if c.mode == "autonomous":
            return v_r, np.ones(2), np.zeros(2), {}
        A = danger_assistance(obs.danger_distance, c.danger_min, c.danger_max, c.mode == "analytic_uniform",
                              obs.confidence)
        diag = {"alpha_v": A[0], "alpha_omega": A[1]}
        if c.mode == "qp_linear":
            return self._qp(qp_linear(v_op, v_r, A, *box, c.solver, self._warm), diag), A, np.zeros(2), diag
        if c.mode == "qp":
            result = qp_guideline(self._obstacles(obs), [], v_op, v_r, A, *box, None, c.solver, self._warm)
            return self._qp(result, diag), A, np.zeros(2), diag
        return linear_blend(v_op, v_r, A), A, np.zeros(2), diag

    def _obstacles(self, obs: Observation) -> list[Task]:
        """Barriers on what the chair perceives: the corridor walls (from the features, when
        they are seen) and the intimate zone of each person the laser reports (5.2, Hall)."""
        c, out = self.config, []
        f = obs.corridor
        if f is not None and f.valid and _finite(f.x_f, f.theta_m) and abs(f.x_f) < X_F_AT_INFINITY:
            wc = wall_clearance(f, c.corridor_mount, self.robot.footprint, c.corridor_assist.width)
            out.append(barrier_constraint("walls", wc.d, wc.grad, c.wall_safe, c.wall_gamma))
        if obs.people is not None and len(obs.people):
            people = np.asarray(obs.people, dtype=float)
            near = disc_clearance(self.robot.footprint, people[:, :2], INTIMATE_ZONE)
            # a person walking toward the chair tightens the barrier by their approach speed
            out.append(social_constraint("people", near, people[:, 2:4], 0.0, c.wall_gamma))
        return out

    def _group(self, obs: Observation, box, faults: list[str]):
        """Group joining (chapter 6): the law of ``config.group`` on the laser's group features.
        A group not seen: turn in place toward where it was last seen (6.4.3: the robot first
        faces the group). ``qp`` puts either command under the safety and social constraints
        of :func:`qpctl.laws.group_qp_levels`: the laser's returns, remembered once out of view
        (:meth:`_see_obstacles`, the nearest per sector), people's intimate zones and, when
        the group is seen, its O-space."""
        c, g, zero = self.config, self.config.group, np.zeros(2)
        people = None
        if obs.people is not None and len(obs.people):
            people = disc_clearance(self.robot.footprint, np.asarray(obs.people, dtype=float)[:, :2], 0.0)
        f = obs.group
        o_space = o_vel = None
        if f is None or not f.valid or not _finite(f.as_array()):
            faults.append("group_not_seen")
            side = 1.0 if self._group_last is None else -np.sign(self._group_last.x_h) or 1.0
            u_r, diag = np.array([0.0, side * OPEN_LOOP_OMEGA]), {}
            if c.mode != "qp":
                return u_r, zero, zero, diag
        else:
            out, diag = self._group_law(f, faults)
            if c.mode == "autonomous":
                u = out.u.copy()
                if g.reactive is not None:
                    u[0] *= reactive_speed_scale(people, *g.reactive) if u[0] > 0 else 1.0
                return u, np.ones(2), zero, diag
            u_r = out.u
            o_space = disc_clearance(self.robot.footprint, to_robot_frame(g.laser, f.o_center), f.o_radius)
            o_vel = to_robot_frame(g.laser, f.velocity) - to_robot_frame(g.laser, (0.0, 0.0))
        p_vel = None if people is None else np.asarray(obs.people, dtype=float)[:, 2:4]
        _, walls = nearest_obstacles(self.robot.footprint, self._laser_points, g.social.obstacle_reach)
        levels = group_qp_levels(u_r, people, p_vel, o_space, o_vel, g.social, obstacles=walls)
        u = self._qp(solve_hqp(levels, *box, c.solver, warm=self._warm), diag)
        return u, (np.abs(u - u_r) > 1e-6).astype(float), zero, diag

    def _group_law(self, f: GroupFeatures, faults: list[str]):
        """The command of ``config.group.law`` for the group seen as ``f``, and its diagnostics."""
        g = self.config.group
        self._group_last = f
        if self._group_z_max is None and f.z_h > 0:
            self._group_z_max = float(np.hypot(f.x_h, f.z_h))
        if g.law == "orbit":
            out = group_orbit(f, g.laser, g.orbit)
        else:
            try:
                out = group_joining_stack(f, g.laser, self._group_z_max, g.stack_params())
            except ValueError:  # the printed ramps of (6.14) do not exist for Z_max <= 4 Z_h*
                raise _Unsafe("group_ramps_undefined") from None
        diag = {"z_h": f.z_h, "x_h": f.x_h, "l_h": f.l_h, "h_zh": float(out.h[0]), "h_xh": float(out.h[1]),
                **out.diagnostics}
        if out.move != "closed_loop":
            faults.append(f"group_open_loop_{out.move}")
        return out, diag


def doorpost_weight(f: DoorpostFeature, mount: Mount, fade: float) -> float:
    """How much a doorpost counts in the assisted doorway (corrects 4.2.2): its weight fades
    over ``fade`` rad before the edge of the field of view, and as it falls behind the wheel
    axis (bearing beyond -+pi/2 from the heading), where driving forward cannot hit it. As
    printed, a doorpost behind the camera still counts and the blend can settle circling it."""
    in_view = float(ramp(abs(f.phi_d), mount.fov / 2, mount.fov / 2 - fade))
    bearing = abs(float(np.arctan2(np.sin(mount.theta - f.phi_d), np.cos(mount.theta - f.phi_d))))
    ahead = float(ramp(bearing, np.pi / 2 + 2 * fade, np.pi / 2))
    return in_view * ahead
