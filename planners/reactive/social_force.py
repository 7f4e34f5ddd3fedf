"""The social force as a crowd-navigation baseline (Helbing and Molnar 1995, [HM95] of the thesis;
the robot as one more pedestrian, as SocNavBench's social-force planner drives it).

The chair's steered point (``holonomic``) is a pedestrian of radius the footprint's circumscribed
radius about it, whose desired velocity points to the goal at full speed (slowed to stop at the
goal at the rate bound), pushed by the people and walls through the project's social-force model
(``planners.riskrrt.social_force.accelerations``: [HM95]'s driving term, the elliptical
people repulsion of Johansson, Helbing and Shukla 2007, walls). A cycle integrates the point's
velocity under that acceleration slot by slot over the plan's ``hold`` seconds, with the people
extrapolated at constant velocity, the speed capped at the chair's top speed; the plan drives the
point at that velocity, in unicycle commands within the bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from qpctl.references.sources import TimedPlan
from qpctl.robots import Unicycle

from ..riskrrt.motion import Slot, SlotModel
from ..riskrrt.social_force import SocialForce, accelerations
from ..riskrrt.walls import as_segments, footprint_box
from .holonomic import PointAhead, as_start, plan_holding, point, point_velocity, toward_goal


def _wheelchair() -> Unicycle:
    return Unicycle()


@dataclass(frozen=True)
class SocialForceConfig:
    """The force model ([HM95] defaults), the steered point and the robot."""

    force: SocialForce = field(default_factory=SocialForce)
    point: PointAhead = field(default_factory=PointAhead)
    robot: Unicycle = field(default_factory=_wheelchair)


class SocialForcePlanner:
    """The planner of the module docstring; a :class:`planners.base.Planner`."""

    def __init__(self, config: SocialForceConfig | None = None) -> None:
        self.config = c = config or SocialForceConfig()
        self.motion = SlotModel(c.robot.limits, c.point.slot)
        self.d = c.point.distance(c.robot.footprint)
        centre, half = footprint_box(c.robot.footprint)
        self.radius = float(math.hypot(abs(centre[0] - self.d) + half[0], abs(centre[1]) + half[1]))

    def plan(self, state, goal, snapshot, budget: float) -> TimedPlan:
        c = self.config
        start = as_start(state)
        g = np.asarray(goal, dtype=float).reshape(-1)[:2]
        people = snapshot.get("people")
        segments = as_segments(snapshot.get("segments", np.zeros((0, 4))))
        n = 0 if people is None else people.count
        p0 = np.zeros((0, 2)) if n == 0 else people.positions
        v0 = np.zeros((0, 2)) if n == 0 else people.velocities
        radii = np.concatenate([[self.radius], np.zeros(0) if n == 0 else people.radii])
        member_of = np.concatenate([[-1], np.zeros(0, dtype=np.int64) if n == 0 else people.member_of])
        headings = np.concatenate([[start[2]], np.zeros(0) if n == 0 else people.headings])
        v_max, decel, dt = float(c.robot.limits.u_max[0]), float(c.robot.limits.du_max[0]), c.point.slot
        wish = [point_velocity(start, self.d)]

        def velocity(k: int, s: Slot) -> tuple[float, float]:
            here = point(s, self.d)
            positions = np.vstack([[here], p0 + (k * dt) * v0])
            velocities = np.vstack([[wish[-1]], v0])
            desired = np.vstack([[toward_goal(here, g, v_max, decel)], v0])
            a = accelerations(c.force, positions, velocities, desired, headings, radii, member_of, segments)[0]
            vx, vy = wish[-1][0] + dt * float(a[0]), wish[-1][1] + dt * float(a[1])
            speed = math.hypot(vx, vy)
            if speed > v_max:
                vx, vy = vx * v_max / speed, vy * v_max / speed
            wish.append((vx, vy))
            return vx, vy

        slots = int(round(c.point.hold / c.point.slot))
        return plan_holding(self.motion, start, self.d, velocity, slots, float(snapshot["t"]), "social_force")
