"""The doorway-passing modes (3.3, 4.2): the doorposts seen by the side camera.

Each assisted mode shares the doorway law's omega_r by the weights of (4.13), alpha = P_g
alpha_I alpha_L of the doorpost that counts; omega_r is computed for the speed (4.13a) actually
drives, exp(-alpha) v_op. ``qp`` and ``qp_mpc`` remember the doorposts passed, which still
constrain once out of view.
"""

from __future__ import annotations

import numpy as np

from ..memory.doorposts import DoorpostMemory
from ..mpc import Surroundings
from ..references.reference import weigh
from ..references.servo import DoorwayServo
from ..sharing import guideline
from ..sharing.doorway import doorway_blend, doorway_weights, qp_doorway
from ..sharing.receding import Receding
from ..sharing.result import Shared
from ..terms.doorposts import doorpost_rows
from .base import QP, Mode

ZERO = np.zeros(2)


class _Doorway:
    single = False  # servo one doorpost only (the autonomous law)
    remembers_posts = False

    def __init__(self, config, robot) -> None:
        self.config, self.robot = config, robot
        self.servo = DoorwayServo(config, self.single)
        self.qp = QP(config.solver)
        self.posts = DoorpostMemory(config.door_mount, config.obstacle_memory) if self.remembers_posts else None
        self.memories = (self.posts,) if self.posts is not None else ()

    def aim(self, tick):
        """(alpha, omega_r, diagnostics) of the doorpost that counts, None when none is seen."""
        aim = self.servo(tick)
        if aim is None:
            return None
        alpha = weigh(tick.obs.confidence, aim.alpha)
        omega_r = aim.law.omega_at(float(np.exp(-alpha) * tick.v_op[0]))
        return alpha, omega_r, aim.diagnostics(alpha, omega_r)


class Autonomous(_Doorway):
    """(3.30) alone at v*, on the doorpost nearest at its first sighting."""

    single = True

    def __call__(self, tick) -> Shared:
        v_star = self.config.v_star
        aim = self.servo(tick)
        if aim is None:
            return Shared(np.array([v_star, 0.0]), ZERO)
        omega_r = aim.law.omega_at(v_star)
        return Shared(np.array([v_star, omega_r]), np.array([0.0, 1.0]), None, (), aim.diagnostics(aim.alpha, omega_r))


class Analytic(_Doorway):
    """``analytic``: (4.13)."""

    def __call__(self, tick) -> Shared:
        aimed = self.aim(tick)
        if aimed is None:
            return Shared(tick.v_op, ZERO)
        alpha, omega_r, diag = aimed
        return Shared(doorway_blend(tick.v_op, omega_r, alpha), doorway_weights(alpha), None, (), diag)


class QPDoorway(_Doorway):
    """``qp_doorway``: (4.13) as (7.7)'s QP."""

    def __call__(self, tick) -> Shared:
        aimed = self.aim(tick)
        if aimed is None:
            return Shared(tick.v_op, ZERO)
        alpha, omega_r, diag = aimed
        result = qp_doorway(tick.v_op, omega_r, alpha, *tick.box, self.config.solver, self.qp.warm, tick.coupled)
        return Shared(self.qp.take(result, diag), doorway_weights(alpha), None, result.levels, diag)


class Guideline(_Doorway):
    """``qp``: (4.13)'s weights as the sharing level (v_r = (0, omega_r)), under a barrier on
    each doorpost seen now or remembered; with no doorpost to servo, those passed still
    constrain the user's command."""

    remembers_posts = True

    def __call__(self, tick) -> Shared:
        c = self.config
        aimed = self.aim(tick)
        alpha, omega_r, diag = aimed if aimed is not None else (0.0, 0.0, {})
        A = doorway_weights(alpha) if aimed is not None else ZERO
        posts = doorpost_rows(self.posts.points(), self.robot.footprint, c.wall_safe, c.wall_gamma)
        safety = [posts.task] if posts.task is not None else []
        result = guideline.qp_guideline(safety, [], tick.v_op, np.array([0.0, omega_r]), A, *tick.box, None,
                                        c.solver, self.qp.warm, tick.coupled)
        diag["clearance_model"] = posts.clearance
        return Shared(self.qp.take(result, diag), A, None, result.levels, diag)


class RecedingDoorway(_Doorway):
    """``qp_mpc``: v_r = (0, omega_r) with (4.13)'s weights over a horizon that keeps the doorposts."""

    remembers_posts = True

    def __init__(self, config, robot) -> None:
        super().__init__(config, robot)
        self.receding = Receding(config, robot)

    def __call__(self, tick) -> Shared:
        aimed = self.aim(tick)
        alpha, omega_r, diag = aimed if aimed is not None else (0.0, 0.0, {})
        A = doorway_weights(alpha) if aimed is not None else ZERO
        env = Surroundings(np.zeros((0, 3)), self.posts.points()[: self.config.mpc.max_points])
        return self.receding(tick, np.zeros(3), env, np.array([0.0, omega_r]), A, diag)


TASK = "doorway_passing"
MODES = (
    Mode(TASK, "autonomous", "doorway law at v*", ("doorpost features",), "the law alone", Autonomous),
    Mode(TASK, "analytic", "doorway law", ("doorpost features",), "doorway blend (4.13)", Analytic),
    Mode(TASK, "qp", "doorway law", ("doorpost barriers",), "chapter 8 order", Guideline),
    Mode(TASK, "qp_doorway", "doorway law", ("doorpost features",), "qp_doorway (4.13)", QPDoorway),
    Mode(TASK, "qp_mpc", "doorway law", ("doorposts (remembered)",), "receding horizon (7.7)", RecedingDoorway),
)
