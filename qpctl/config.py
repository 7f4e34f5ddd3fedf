"""The controller's configuration: one frozen dataclass per part, thesis values as defaults.

The defaults equal those of ``configs/controllers/default.yaml`` (tests/test_config.py); the
task and mode names are those of the mode registry (:mod:`qpctl.modes`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .activation import interval_activation
from .checks import non_negative, positive
from .corridor_limits import CorridorMargins, theta_m_limits
from .features.corridor import desired_theta_m
from .frames import Mount
from .haptics import ForceParams
from .hqp import DEFAULT_SOLVER, SOLVERS
from .laws import CorridorLawGains, DoorwayLawParams, GroupJoiningParams, GroupStackParams
from .modes import TASK_MODES
from .mpc import MPCParams
from .robots import Footprint
from .sharing.doorway import DoorwayAssistParams

DOORPOST_CLEARANCE = 0.1  # m, side clearance the corrected doorway law keeps from the doorpost (ours)
# the tasks whose modes read the corridor features against theta_m's intervals (4.11)-(4.12)
THETA_M_TASKS = ("corridor_following", "doorway_passing")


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
    reference_max_age: float = 0.5  # s: a bare Observation.v_r older than this (by v_r_t) is not trusted (ours)
    mpc: MPCParams = MPCParams()  # qp_mpc mode: horizon, weights, solver (qpctl.mpc)
    group: GroupJoiningParams = GroupJoiningParams()  # group_joining task (chapter 6)

    def __post_init__(self) -> None:
        modes = TASK_MODES.get(self.task)
        if modes is None:
            raise ValueError(f"task: unknown task {self.task!r} (one of {', '.join(TASK_MODES)})")
        if self.mode not in modes:
            raise ValueError(f"mode: {self.mode!r} is not a mode of task {self.task!r} (its modes: {', '.join(modes)})")
        if not positive(self.dt, self.joystick_timeout, self.fade_time, self.reference_max_age):
            raise ValueError("dt, joystick_timeout, fade_time and reference_max_age must be positive")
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
          :mod:`qpctl.corridor_limits`, from ``margins``, unless ``theta_m`` is given, for the
          tasks that keep theta_m in its interval (``THETA_M_TASKS``; the others never read it,
          and a corridor too narrow for those margins, 1.5 m, is no reason to refuse them);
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
        if theta_m is None and fields.get("task", cls.task) in THETA_M_TASKS:
            theta_m = Interval(*theta_m_limits(corridor_width, corridor_mount, footprint, margins))
        fields["corridor_assist"] = replace(assist, theta_m=theta_m or assist.theta_m, width=corridor_width)
        if fields.get("theta_m_star") is None:
            fields["theta_m_star"] = desired_theta_m(corridor_mount)
        law = fields.pop("doorway_law", None) or DoorwayLawParams()
        if doorpost_clearance is not None:
            law = replace(law, min_radius=footprint.width / 2 + doorpost_clearance)
        fields["doorway_law"] = law
        if laser is not None and fields.get("group") is None:
            fields["group"] = GroupJoiningParams(laser=laser, stack=GroupStackParams(fov=laser.fov))
        return cls(corridor_mount=corridor_mount, door_mount=door_mount, **fields)
