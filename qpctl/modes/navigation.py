"""The navigation modes (chapter 7): a reference v_r from a planner or any other source, shared
by (7.7) with A from the distance to danger (7.8)-(7.9) times P_g (7.2.3), and the
policy-blending baseline (:mod:`qpctl.sharing.policy`), all or nothing by the goal's posterior.

The reference comes from the observation (:class:`~qpctl.references.FromObservation`) unless
the controller is given a source of its own. Without a trusted reference (none given, or
older than its max age) the user drives alone, A = 0, still under the barriers of the QP
forms; the fault says which (``no_robot_command``, ``stale_reference:<source>``).
"""

from __future__ import annotations

import numpy as np

from ..clearance import nearest_in_sectors
from ..features.corridor import usable
from ..robots.footprint import Footprint
from ..mpc import Surroundings, corridor_frame, with_people
from ..sharing import guideline
from ..sharing.linear import danger_assistance, linear_blend, qp_linear
from ..sharing.policy import policy_assistance
from ..sharing.receding import Receding
from ..sharing.result import Shared
from ..checks import finite
from ..terms.base import levels
from ..terms.people import INTIMATE_ZONE, people_rows
from ..memory.laser import LaserMemory
from ..terms.walls import walls_scanned, walls_seen
from .base import ANY_ROBOT, QP, Mode

class _Navigation:
    """Any robot: A has one entry per command component, alpha_v of (7.9) on the robot's
    translations and alpha_omega of (7.8) on the others (``RobotModel.translational``)."""

    uniform = False

    def __init__(self, config, robot) -> None:
        self.config, self.robot = config, robot
        self.qp = QP(config.solver)
        self.memories = ()
        kinds = tuple(bool(t) for t in robot.translational)
        self.translational = np.array(kinds)
        # the components logged as alpha_v and alpha_omega: the first of each kind
        self.logged = [(key, kinds.index(kind)) for key, kind in (("alpha_v", True), ("alpha_omega", False))
                       if kind in kinds]
        self.zero = np.zeros(robot.m)
        self.bases = isinstance(robot.body, Footprint)  # walls and people are clearances of a footprint

    def __call__(self, tick) -> Shared:
        ref = tick.reference
        if ref is None:
            return self.alone(tick)
        c = self.config
        A = ref.weigh(danger_assistance(tick.obs.danger_distance, c.danger_min, c.danger_max, self.uniform,
                                        translational=self.translational))
        return self.share(tick, np.asarray(ref.v_r, dtype=float), A, self.diagnostics(A))

    def remember_returns(self) -> None:
        """The laser's returns, remembered out of its view (the walls of the ``qp`` and
        ``qp_mpc`` modes); only a base with a footprint has walls to keep."""
        if self.bases:
            c = self.config
            self.laser = LaserMemory(c.group.laser, self.robot.body, c.group.social.obstacle_reach)
            self.memories = (self.laser,)

    def diagnostics(self, A) -> dict[str, float]:
        return {key: A[j] for key, j in self.logged}

    def alone(self, tick) -> Shared:
        return Shared(tick.v_op, self.zero)


class Autonomous(_Navigation):
    def __call__(self, tick) -> Shared:
        ref = tick.reference
        return self.alone(tick) if ref is None else Shared(np.asarray(ref.v_r, dtype=float), np.ones(self.robot.m))


class Linear(_Navigation):
    """``analytic``: (7.7)."""

    def share(self, tick, v_r, A, diag) -> Shared:
        return Shared(linear_blend(tick.v_op, v_r, A), A, None, (), diag)


class Uniform(Linear):
    """``analytic_uniform``: (7.7) with alpha_v = alpha_omega (the comparison of 7.3.1)."""

    uniform = True


class QPLinear(_Navigation):
    """``qp_linear``: (7.7) as one QP level."""

    def share(self, tick, v_r, A, diag) -> Shared:
        result = qp_linear(tick.v_op, v_r, A, *tick.box, self.config.solver, self.qp.warm, tick.coupled)
        return Shared(self.qp.take(result, diag), A, None, result.levels, diag)


class Guideline(_Navigation):
    """``qp``: barriers on what a base perceives (the walls from the laser's returns, remembered
    out of its view, once a scan has come; before that from the corridor features when they are
    seen; the intimate zone of each person the laser reports), then (7.7). A robot without a
    footprint (an arm) has no such terms: (7.7) under level 0 alone."""

    def __init__(self, config, robot) -> None:
        super().__init__(config, robot)
        self.remember_returns()

    def walls(self, tick):
        c, body, planar = self.config, self.robot.body, tick.planar
        if self.laser.scanned:
            return walls_scanned(self.laser.points, body, c.group.social.obstacle_reach, c.wall_safe, c.wall_gamma,
                                 planar, self.laser.distances)
        return walls_seen(tick.obs.corridor, c.corridor_mount, body, c.corridor_assist.width, c.wall_safe,
                          c.wall_gamma, planar)

    def share(self, tick, v_r, A, diag) -> Shared:
        c = self.config
        safety = []
        if self.bases:
            body, planar = self.robot.body, tick.planar
            safety, _ = levels([self.walls(tick), people_rows(tick.people, body, c.wall_gamma, planar)])
        result = guideline.qp_guideline(safety, [], tick.v_op, v_r, A, *tick.box, None, c.solver, self.qp.warm,
                                        tick.coupled)
        return Shared(self.qp.take(result, diag), A, None, result.levels, diag)

    def alone(self, tick) -> Shared:
        # no reference: the user's command, still under the barriers
        return self.share(tick, tick.v_op, self.zero, {})


class PolicyBlend(_Navigation):
    """``policy_blend``: the shared-autonomy baseline, A = I when the reference's goal leads the
    posterior's runner-up by more than the margin, else A = 0 (:mod:`qpctl.sharing.policy`),
    whatever the distance to danger and P_g. A reference that carries no posterior margin gives
    no assistance and the fault ``no_goal_posterior:<source>``."""

    def __call__(self, tick) -> Shared:
        ref = tick.reference
        if ref is None:
            return self.alone(tick)
        if ref.margin is None:
            tick.faults.append(f"no_goal_posterior:{ref.source}")
            return self.alone(tick)
        A = policy_assistance(ref.margin, self.robot.m)
        return Shared(linear_blend(tick.v_op, np.asarray(ref.v_r, dtype=float), A), A, None, (), self.diagnostics(A))


class RecedingNavigation(_Navigation):
    """``qp_mpc``: (7.7)'s target over a horizon that keeps the walls and people out of their
    intimate zone: the walls as the laser's returns (remembered, the nearest in each sector, as
    the ``qp`` mode's barrier takes them: a door's opening free, its frame a wall) once a scan
    has come, before that the features' two unbroken lines when seen."""

    def __init__(self, config, robot) -> None:
        super().__init__(config, robot)
        self.receding = Receding(config, robot)
        self.remember_returns()

    def share(self, tick, v_r, A, diag) -> Shared:
        c, obs = self.config, tick.obs
        x0, env = np.zeros(3), Surroundings.none()
        if self.bases and self.laser.scanned:
            points = nearest_in_sectors(self.robot.body, self.laser.points, c.group.social.obstacle_reach,
                                        distances=self.laser.distances)
            env = Surroundings(np.zeros((0, 3)), points[: c.mpc.scan_points])
        elif usable(obs.corridor):
            x0, env = corridor_frame(obs.corridor, c.corridor_mount, c.corridor_assist.width)
        if tick.people is not None and finite(tick.people):
            env = with_people(env, obs.people, x0, c.mpc.max_points, INTIMATE_ZONE)
        return self.receding(tick, x0, env, v_r, A, diag)

    def alone(self, tick) -> Shared:
        return self.share(tick, tick.v_op, self.zero, {})


TASK = "navigation"
_REF = "observation or given source"
MODES = (
    Mode(TASK, "autonomous", _REF, (), "the reference alone", Autonomous, True, ANY_ROBOT),
    Mode(TASK, "analytic", _REF, (), "linear (7.7)", Linear, True, ANY_ROBOT),
    Mode(TASK, "analytic_uniform", _REF, (), "linear (7.7), alpha_v = alpha_omega", Uniform, True, ANY_ROBOT),
    Mode(TASK, "qp", _REF, ("walls (laser returns, remembered; features before a scan)", "people"),
         "chapter 8 order", Guideline, True, ANY_ROBOT),
    Mode(TASK, "qp_linear", _REF, (), "qp_linear (7.7)", QPLinear, True, ANY_ROBOT),
    Mode(TASK, "qp_mpc", _REF, ("walls (laser returns, remembered; features before a scan)", "people"),
         "receding horizon (7.7)", RecedingNavigation, True),
    Mode(TASK, "policy_blend", "a reference with its goal's posterior margin", (),
         "policy blending (all or nothing)", PolicyBlend, True, ANY_ROBOT),
)
