"""The navigation modes (chapter 7): a reference v_r from a planner or any other source, shared
by (7.7) with A from the distance to danger (7.8)-(7.9) times P_g (7.2.3).

The reference comes from the observation (:class:`~qpctl.references.FromObservation`) unless
the controller is given a source of its own. Without a trusted reference (none given, or
older than its max age) the user drives alone, A = 0, still under the barriers of the QP
forms; the fault says which (``no_robot_command``, ``stale_reference:<source>``).
"""

from __future__ import annotations

import numpy as np

from ..features.corridor import usable
from ..mpc import Surroundings, corridor_frame, with_people
from ..sharing import guideline
from ..sharing.linear import danger_assistance, linear_blend, qp_linear
from ..sharing.receding import Receding
from ..sharing.result import Shared
from ..checks import finite
from ..terms.base import levels
from ..terms.people import INTIMATE_ZONE, people_rows
from ..terms.walls import walls_seen
from .base import QP, Mode

ZERO = np.zeros(2)


class _Navigation:
    uniform = False

    def __init__(self, config, robot) -> None:
        self.config, self.robot = config, robot
        self.qp = QP(config.solver)
        self.memories = ()

    def __call__(self, tick) -> Shared:
        ref = tick.reference
        if ref is None:
            return self.alone(tick)
        c = self.config
        A = ref.weigh(danger_assistance(tick.obs.danger_distance, c.danger_min, c.danger_max, self.uniform))
        return self.share(tick, np.asarray(ref.v_r, dtype=float), A, {"alpha_v": A[0], "alpha_omega": A[1]})

    def alone(self, tick) -> Shared:
        return Shared(tick.v_op, ZERO)


class Autonomous(_Navigation):
    def __call__(self, tick) -> Shared:
        ref = tick.reference
        return self.alone(tick) if ref is None else Shared(np.asarray(ref.v_r, dtype=float), np.ones(2))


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
        result = qp_linear(tick.v_op, v_r, A, *tick.box, self.config.solver, self.qp.warm)
        return Shared(self.qp.take(result, diag), A, None, result.levels, diag)


class Guideline(_Navigation):
    """``qp``: barriers on what the chair perceives (the corridor walls from the features when
    they are seen, the intimate zone of each person the laser reports), then (7.7)."""

    def share(self, tick, v_r, A, diag) -> Shared:
        c = self.config
        rows = [walls_seen(tick.obs.corridor, c.corridor_mount, self.robot.footprint, c.corridor_assist.width,
                           c.wall_safe, c.wall_gamma),
                people_rows(tick.people, self.robot.footprint, c.wall_gamma)]
        safety, _ = levels(rows)
        result = guideline.qp_guideline(safety, [], tick.v_op, v_r, A, *tick.box, None, c.solver, self.qp.warm)
        return Shared(self.qp.take(result, diag), A, None, result.levels, diag)

    def alone(self, tick) -> Shared:
        # no reference: the user's command, still under the barriers
        return self.share(tick, tick.v_op, ZERO, {})


class RecedingNavigation(_Navigation):
    """``qp_mpc``: (7.7)'s target over a horizon that keeps the walls (from the features, when
    seen) and people out of their intimate zone."""

    def __init__(self, config, robot) -> None:
        super().__init__(config, robot)
        self.receding = Receding(config, robot)

    def share(self, tick, v_r, A, diag) -> Shared:
        c, obs = self.config, tick.obs
        x0, env = np.zeros(3), Surroundings.none()
        if usable(obs.corridor):
            x0, env = corridor_frame(obs.corridor, c.corridor_mount, c.corridor_assist.width)
        if tick.people is not None and finite(tick.people):
            env = with_people(env, obs.people, x0, c.mpc.max_points, INTIMATE_ZONE)
        return self.receding(tick, x0, env, v_r, A, diag)

    def alone(self, tick) -> Shared:
        return self.share(tick, tick.v_op, ZERO, {})


TASK = "navigation"
_REF = "observation or given source"
MODES = (
    Mode(TASK, "autonomous", _REF, (), "the reference alone", Autonomous, True),
    Mode(TASK, "analytic", _REF, (), "linear (7.7)", Linear, True),
    Mode(TASK, "analytic_uniform", _REF, (), "linear (7.7), alpha_v = alpha_omega", Uniform, True),
    Mode(TASK, "qp", _REF, ("walls (features)", "people"), "chapter 8 order", Guideline, True),
    Mode(TASK, "qp_linear", _REF, (), "qp_linear (7.7)", QPLinear, True),
    Mode(TASK, "qp_mpc", _REF, ("walls (features)", "people"), "receding horizon (7.7)", RecedingNavigation, True),
)
