"""ORCA (optimal reciprocal collision avoidance; van den Berg, Guy, Lin and Manocha, "Reciprocal
n-body collision avoidance", ISRR 2009 / STAR 2011) as a crowd-navigation baseline, through
``pyrvo`` (the bindings of the authors' RVO2 library, 2.0.3).

Each cycle builds one RVO2 simulation of the present instant: the chair as a disc agent at the
steered point (``holonomic``: the footprint's centre) whose radius is the footprint's circumscribed
radius about that point plus ``margin``, moving at the point's present velocity, preferring the
velocity toward the goal at full speed (slowed to stop at the goal at the rate bound); every person
as a disc agent of their body radius at their measured velocity, which they also prefer (people keep
walking); walls as RVO2 line obstacles. One ``doStep`` gives the chair's new velocity, the ORCA
optimum: the velocity nearest the preferred one outside every neighbour's velocity obstacle
truncated at ``time_horizon`` seconds (``time_horizon_obstacles`` for walls), sharing each
avoidance half and half with the other agent, as ORCA assumes (the replayed people do not do their
half: the method's known weakness among non-reactive people). The plan holds that velocity for the
point (``holonomic``), in unicycle commands within the bounds.

The RVO2 parameters ``neighbor_distance`` and ``max_neighbors`` bound whom an agent considers; the
defaults are the ORCA policy's of CrowdNav (Chen et al. 2019: 10 m, 10 neighbours, 5 s horizons),
with the footprint's disc in place of its 0.3 m one. ``pyrvo`` computes in single precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pyrvo

from qpctl.references.sources import TimedPlan
from qpctl.robots import Unicycle

from ..riskrrt.motion import SlotModel
from ..riskrrt.walls import as_segments, footprint_box
from .holonomic import PointAhead, as_start, plan_holding, point, point_velocity, toward_goal


def _wheelchair() -> Unicycle:
    return Unicycle()


@dataclass(frozen=True)
class OrcaConfig:
    """RVO2's parameters (module docstring; times in s, lengths in m) and the steered point."""

    time_horizon: float = 5.0
    time_horizon_obstacles: float = 5.0
    neighbor_distance: float = 10.0
    max_neighbors: int = 10
    margin: float = 0.05
    point: PointAhead = field(default_factory=PointAhead)
    robot: Unicycle = field(default_factory=_wheelchair)

    def __post_init__(self) -> None:
        if not (self.time_horizon > 0 and self.time_horizon_obstacles > 0 and self.neighbor_distance > 0
                and self.max_neighbors >= 1 and self.margin >= 0):
            raise ValueError("orca: horizons and neighbour distance > 0, max_neighbors >= 1, margin >= 0")


class OrcaPlanner:
    """The planner of the module docstring; a :class:`planners.base.Planner`."""

    def __init__(self, config: OrcaConfig | None = None) -> None:
        self.config = c = config or OrcaConfig()
        self.motion = SlotModel(c.robot.limits, c.point.slot)
        self.d = c.point.distance(c.robot.footprint)
        centre, half = footprint_box(c.robot.footprint)
        # the footprint's circumscribed radius about the steered point (d ahead of the axle)
        self.radius = float(math.hypot(abs(centre[0] - self.d) + half[0], abs(centre[1]) + half[1])) + c.margin

    def velocity(self, start, goal, snapshot) -> tuple[float, float]:
        """The chair point's ORCA velocity (module docstring)."""
        c = self.config
        v_max = float(c.robot.limits.u_max[0])
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(c.point.slot)
        here = point(start, self.d)
        chair = sim.add_agent(here, c.neighbor_distance, c.max_neighbors, c.time_horizon, c.time_horizon_obstacles,
                              self.radius, v_max, point_velocity(start, self.d))
        sim.set_agent_pref_velocity(chair, toward_goal(here, goal, v_max, float(c.robot.limits.du_max[0])))
        people = snapshot.get("people")
        if people is not None:
            for p, v, r in zip(people.positions.tolist(), people.velocities.tolist(), people.radii.tolist()):
                agent = sim.add_agent(p, c.neighbor_distance, c.max_neighbors, c.time_horizon,
                                      c.time_horizon_obstacles, r, max(math.hypot(*v), 1e-3), v)
                sim.set_agent_pref_velocity(agent, v)
        segments = as_segments(snapshot.get("segments", np.zeros((0, 4))))
        for x1, y1, x2, y2 in segments.tolist():
            sim.add_obstacle([(x1, y1), (x2, y2)])
        if segments.shape[0]:
            sim.process_obstacles()
        sim.do_step()
        w = sim.get_agent_velocity(chair)
        return float(w.x), float(w.y)

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        start = as_start(state)
        g = np.asarray(goal, dtype=float).reshape(-1)[:2]
        w = self.velocity(start, g, snapshot)
        slots = int(round(self.config.point.hold / self.config.point.slot))
        return plan_holding(self.motion, start, self.d, lambda k, s: w, slots, float(snapshot["t"]), "orca")
