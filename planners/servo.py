"""The servo laws of chapters 3 and 6 as :class:`planners.base.Planner`: a one-slot plan of the
law's command from the features in the snapshot. The goal is what the law regulates to (the
corridor's centre line, the doorway, the group), fixed by its parameters, so ``goal`` is unused."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from qpctl.config import ControllerConfig
from qpctl.features.corridor import desired_theta_m, usable
from qpctl.references.servo import DoorwayServo, GroupServo, corridor_omega
from qpctl.references.sources import TimedPlan


class _Snapshot:
    """The attribute view the laws' sources read (``obs``, ``faults``) over a snapshot."""

    def __init__(self, snapshot) -> None:
        self.obs, self.faults = snapshot, []


def _one_slot(snapshot, dt: float, u, source: str) -> TimedPlan:
    return TimedPlan(float(snapshot.t), dt, np.array([u], dtype=float), float(snapshot.confidence), source)


@dataclass(frozen=True)
class CorridorLaw:
    """The corridor law (3.14, corrected) at v*; ``snapshot``: a :class:`qpctl.controller.Observation`."""

    config: ControllerConfig = ControllerConfig()

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        c = self.config
        if not usable(snapshot.corridor):
            return TimedPlan(float(snapshot.t), c.dt, np.zeros((0, 2)), 0.0, "corridor_law")
        star = desired_theta_m(c.corridor_mount) if c.theta_m_star is None else c.theta_m_star
        omega = corridor_omega(snapshot.corridor, c, star, c.v_star, c.printed_laws)
        return _one_slot(snapshot, c.dt, (c.v_star, omega), "corridor_law")


@dataclass
class DoorwayLaw:
    """The doorway law (3.30, corrected) at v*, with the latches it keeps between plans."""

    config: ControllerConfig = field(default_factory=lambda: ControllerConfig(task="doorway_passing"))

    def __post_init__(self) -> None:
        self._law = DoorwayServo(self.config, single=True)

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        c = self.config
        aim = self._law(_Snapshot(snapshot))
        if aim is None:
            return TimedPlan(float(snapshot.t), c.dt, np.zeros((0, 2)), 0.0, "doorway_law")
        return _one_slot(snapshot, c.dt, (c.v_star, aim.law.omega_at(c.v_star)), "doorway_law")


@dataclass
class GroupLaw:
    """The group-joining law of ``config.group`` (orbit or 6.13), searching when the group is lost."""

    config: ControllerConfig = field(default_factory=lambda: ControllerConfig(task="group_joining",
                                                                               mode="autonomous"))

    def __post_init__(self) -> None:
        self._law = GroupServo(self.config)

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        try:
            aimed = self._law(_Snapshot(snapshot))
        except Exception:  # the printed ramps of (6.14) may not exist: no plan
            aimed = None
        u = self._law.search() if aimed is None else aimed[0].u
        return _one_slot(snapshot, self.config.dt, u, "group_law")
