"""A plain go-to-goal planner: turn toward the goal and drive to it, slowing on arrival.

The smallest useful :class:`planners.base.Planner`: a unicycle pure pursuit of a point, rolled
out over a short horizon so that the controller can track it between plans."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from qpctl.frames import wrap_angle
from qpctl.references.sources import TimedPlan
from qpctl.robots import Unicycle

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GoToGoal:
    """v = min(speed, k_v d), omega = k_w (bearing error), v reduced while the error is large.
    ``horizon`` steps of ``dt`` seconds per plan."""

    speed: float = 0.4
    k_v: float = 0.5
    k_w: float = 1.5
    dt: float = 0.05
    horizon: int = 20

    def command(self, pose: Array, goal: Array) -> Array:
        d = goal[:2] - pose[:2]
        err = float(wrap_angle(np.arctan2(d[1], d[0]) - pose[2]))
        v = min(self.speed, self.k_v * float(np.hypot(*d))) * max(np.cos(err), 0.0)
        return np.array([v, self.k_w * err])

    def plan(self, state: Array, goal: Array, snapshot, budget: float) -> TimedPlan:
        """``state``: the pose (x, y, theta); ``snapshot``: a mapping with the time ``t``."""
        robot, pose = Unicycle(), np.asarray(state, dtype=float)
        goal = np.asarray(goal, dtype=float)
        poses, commands = [pose], []
        for _ in range(self.horizon):
            u = self.command(poses[-1], goal)
            commands.append(u)
            poses.append(robot.integrate(poses[-1], u, self.dt))
        return TimedPlan(float(snapshot["t"]), self.dt, np.array(commands), 1.0, "go_to_goal", np.array(poses))
