"""The group-joining modes (chapter 6): the laser's group features, people and wall returns.

No user command is shared: the law joins the group, ``qp`` keeps it under the safety and
social constraints, the terms of :mod:`qpctl.terms.group` (the laser's returns, remembered once
out of view, people's intimate zones and, when the group is seen, its O-space).
"""

from __future__ import annotations

import numpy as np

from ..clearance import disc_clearance
from ..features.group import to_robot_frame
from ..hqp import solve_hqp
from ..laws import reactive_speed_scale
from ..memory.laser import LaserMemory
from ..references.servo import GroupServo
from ..sharing.result import Shared
from ..terms.group import group_levels, intimate_rows, o_space_rows
from ..terms.walls import walls_scanned
from .base import QP, Mode

ZERO = np.zeros(2)


class _Group:
    def __init__(self, config, robot) -> None:
        self.config, self.robot = config, robot
        self.servo = GroupServo(config)
        self.memories = ()

    def people(self, tick):
        p = tick.people
        return None if p is None else disc_clearance(self.robot.footprint, p[:, :2], 0.0)


class Autonomous(_Group):
    """The law alone; with ``group.reactive``, v slowed by the clearance to people ahead."""

    def __call__(self, tick) -> Shared:
        people = self.people(tick)
        aimed = self.servo(tick)
        if aimed is None:
            return Shared(self.servo.search(), ZERO)
        out, diag = aimed
        u = out.u.copy()
        g = self.config.group
        if g.reactive is not None:
            u[0] *= reactive_speed_scale(people, *g.reactive) if u[0] > 0 else 1.0
        return Shared(u, np.ones(2), None, (), diag)


class Guideline(_Group):
    """``qp``: the law's command (or the search turn) under the social constraints."""

    def __init__(self, config, robot) -> None:
        super().__init__(config, robot)
        self.qp = QP(config.solver)
        self.laser = LaserMemory(config.group.laser, robot.footprint, config.group.social.obstacle_reach)
        self.memories = (self.laser,)

    def __call__(self, tick) -> Shared:
        g, footprint = self.config.group, self.robot.footprint
        people = self.people(tick)
        aimed = self.servo(tick)
        o_space = o_vel = None
        if aimed is None:
            u_r, diag = self.servo.search(), {}
        else:
            out, diag = aimed
            f = tick.obs.group
            u_r = out.u
            o_space = disc_clearance(footprint, to_robot_frame(g.laser, f.o_center), f.o_radius)
            o_vel = to_robot_frame(g.laser, f.velocity) - to_robot_frame(g.laser, (0.0, 0.0))
        p_vel = None if people is None else tick.people[:, 2:4]
        walls = walls_scanned(self.laser.points, footprint, g.social.obstacle_reach, g.social.obstacle, g.social.gamma,
                              tick.planar, self.laser.distances, name="obstacles")
        rows = [walls, intimate_rows(people, p_vel, g.social),
                o_space_rows(o_space, o_vel, g.social)]
        result = solve_hqp(group_levels(u_r, rows), *tick.box, self.config.solver, warm=self.qp.warm,
                           coupled=tick.coupled)
        u = self.qp.take(result, diag)
        return Shared(u, (np.abs(u - u_r) > 1e-6).astype(float), None, result.levels, diag)


TASK = "group_joining"
MODES = (
    Mode(TASK, "autonomous", "group law (orbit or 6.13)", (), "the law alone", Autonomous),
    Mode(TASK, "qp", "group law (orbit or 6.13)", ("laser returns (remembered)", "people", "O-space"),
         "strict priority: constraints, then the law", Guideline),
)
