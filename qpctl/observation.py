"""What the controller receives each tick and what it sends back."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .features.corridor import CorridorFeatures
from .features.doorpost import DoorpostFeature
from .features.group import GroupFeatures
from .references.reference import Reference

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Observation:
    """What the controller receives each tick. ``v_op`` is the raw joystick command sampled at
    ``joystick_t``; ``v_f`` is the part of it caused by the feedback force (passive form 4.10).
    The reference of the (7.7) sharing (navigation) is ``reference`` when given, else the bare
    ``v_r`` computed at ``v_r_t`` (None: this tick) with P_g ``confidence`` (7.2.3);
    ``danger_distance`` is d of (7.8) [m, +inf: nothing dangerous in range]. ``confidence`` is
    also the P_g of the servo laws' references (the other tasks)."""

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
    v_r_t: float | None = None  # when v_r was computed [s]; None: at t
    reference: Reference | None = None  # a timed reference; supersedes v_r, v_r_t and confidence
    # the robot's state (RobotModel.state_size: a base's pose, an arm's joint angles); needed
    # every tick by robots whose level 0 depends on it (RobotModel.needs_state)
    state: Array | None = None


@dataclass(frozen=True)
class Command:
    u: Array  # the command sent, inside level 0
    assist: Array  # the assistance the mode applied per command component ((alpha_v, alpha_omega))
    force: Array  # joystick force (f_x, f_y) [N]
    u_blend: Array  # the blend's output before the level-0 clamp
    v_op: Array  # the user's command as the blend received it (limited to level 0)
    clamped: bool  # level 0 changed the blend's output
    diagnostics: dict[str, float] = field(default_factory=dict)
    faults: tuple[str, ...] = ()
