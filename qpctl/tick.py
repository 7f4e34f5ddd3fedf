"""The state of one control tick, built once by the controller and read by every part."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from .references.reference import Reference
from .robots.base import Level0, planar_twist

Array = NDArray[np.float64]


@dataclass
class Tick:
    """``t``, ``dt``: the time and the period since the last tick [s]; ``v_op``: the user's
    command limited to level 0 (velocity box, rate bounds along its own history); ``level0``:
    the robot's level 0 around ``u_prev`` (:meth:`qpctl.robots.RobotModel.level0`);
    ``state``: the robot's state (``Observation.state``, None when not given); ``obs``: the
    observation as received; ``faults``: this tick's faults so far, which the parts append to;
    ``config``, ``robot``: the controller's; ``reference``: the trusted reference of the modes
    that share one from outside (None: none trusted). Built once per tick by the controller;
    the parts read it and add only faults."""

    t: float
    dt: float
    v_op: Array
    u_prev: Array
    level0: Level0
    state: Array | None
    obs: object
    config: object
    robot: object
    faults: list[str] = field(default_factory=list)
    reference: Reference | None = None

    @property
    def box(self) -> tuple[Array, Array]:
        """Level 0's box (lo, hi)."""
        return self.level0.lo, self.level0.hi

    @property
    def coupled(self) -> tuple[Array, Array] | None:
        """Level 0's coupled rows (G, h), None without (for :func:`qpctl.hqp.solve_hqp`)."""
        return self.level0.coupled

    @cached_property
    def planar(self) -> Array:
        """3 x m: u -> the body twist (vx, vy, omega), :func:`qpctl.robots.planar_twist`."""
        return planar_twist(self.robot, self.state)

    @cached_property
    def people(self) -> Array | None:
        """The people the laser sees, (n, 4) x, y, vx, vy in F_r; None when none (computed once
        per tick, whichever parts read it)."""
        p = self.obs.people
        return None if p is None or not len(p) else np.asarray(p, dtype=float)
