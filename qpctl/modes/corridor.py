"""The corridor-following modes (3.2, 4.1): the corridor features seen by the front camera.

Every mode reads the features through one :class:`~qpctl.terms.features.CorridorView`, which
fades the task when they are lost; ``qp`` and ``qp_mpc`` also remember the corridor pose, so
that the walls stay a constraint while the camera faces a wall.
"""

from __future__ import annotations

import numpy as np

from ..clearance import wall_clearance_at
from ..features.corridor import corridor_jacobian, desired_theta_m
from ..memory.corridor_pose import CorridorPose
from ..mpc import corridor_walls
from ..references.reference import weigh
from ..references.servo import corridor_omega
from ..sharing import guideline
from ..sharing.interval import qp_interval
from ..sharing.linear import danger_assistance
from ..sharing.projection import projection_blend, qp_projection
from ..sharing.receding import Receding
from ..sharing.result import Shared
from ..terms.features import CorridorView, activations, hard_limit_rows, safe_bounds
from ..terms.walls import walls_at_pose
from .base import QP, Mode

ZERO = np.zeros(2)


class _Corridor:
    """What every corridor mode holds: the view of the features, theta_m* and the QP's warm start."""

    remembers_pose = False

    def __init__(self, config, robot) -> None:
        self.config, self.robot = config, robot
        self.view = CorridorView(config.fade_time)
        self.theta_m_star = desired_theta_m(config.corridor_mount) if config.theta_m_star is None else config.theta_m_star
        self.qp = QP(config.solver)
        self.pose = CorridorPose(config.corridor_mount) if self.remembers_pose else None
        self.memories = (self.pose,) if self.pose is not None else ()

    def __call__(self, tick) -> Shared:
        f = self.view(tick)
        if f is None:
            return self.unseen(tick)
        return self.share(tick, f, self.view.seen)

    def unseen(self, tick) -> Shared:
        return Shared(tick.v_op, ZERO)

    def features(self, f, seen: float):
        """J of (3.12), e = (x_f, theta_m - theta_m*) and the activations h of (4.3)."""
        J = corridor_jacobian(f, self.config.corridor_mount)
        e = np.array([f.x_f, f.theta_m - self.theta_m_star])
        return J, e, activations(f, self.config.corridor_assist, seen)


class Autonomous(_Corridor):
    """The corridor law alone at v* (3.14 printed, or corrected), faded when the features are lost."""

    def unseen(self, tick) -> Shared:
        return Shared(np.array([self.config.v_star, 0.0]), ZERO)

    def share(self, tick, f, seen) -> Shared:
        c = self.config
        w = corridor_omega(f, c, self.theta_m_star, c.v_star, c.printed_laws)
        return Shared(np.array([c.v_star, seen * w]), np.array([0.0, 1.0]) * seen, None, (),
                      {"omega_r": w, "visibility": seen})


class Projection(_Corridor):
    """``analytic``: (4.7) with the continuous inverse (4.4), or (4.10) with the stick's v_f."""

    def share(self, tick, f, seen) -> Shared:
        a = self.config.corridor_assist
        J, e, h = self.features(f, seen)
        h = weigh(tick.obs.confidence, h)
        blend = projection_blend(tick.v_op, J, e, h, a.lam, tick.obs.v_f, plain=a.plain_inverse,
                                 metric=np.array(a.metric))
        diag = {"h_xf": h[0], "h_theta_m": h[1], "v_r": blend.v_r[0], "omega_r": blend.v_r[1], "visibility": seen}
        return Shared(blend.u, np.clip(np.diag(blend.JpJ), 0.0, 1.0), float(np.linalg.norm(blend.JpJ, 2)), (), diag)


def _qp_shared(u, result, v_op, share, diag) -> Shared:
    # a mixture of subset commands (qp_projection) is put into level 0 afterwards: report the
    # mixture as the blend's output, so that the clamp shows as one
    blend = u if result.unclipped is None else result.unclipped
    return Shared(blend, (np.abs(u - v_op) > 1e-6).astype(float), share, result.levels, diag)


class QPProjection(_Corridor):
    """``qp_projection``: (4.7) as feature rows above the user, mixed over the subsets of (4.4)."""

    def share(self, tick, f, seen) -> Shared:
        c, a, lim = self.config, self.config.corridor_assist, self.robot.limits
        J, e, h = self.features(f, seen)
        h = weigh(tick.obs.confidence, h)
        diag = {"h_xf": h[0], "h_theta_m": h[1], "visibility": seen}
        result = qp_projection(tick.v_op, J, e, h, a.lam, *tick.box, np.array(a.metric), c.solver, self.qp.warm,
                               (lim.u_min, lim.u_max))
        u = self.qp.take(result, diag)
        return _qp_shared(u, result, tick.v_op, float(np.max(h)), diag)


class QPInterval(_Corridor):
    """``qp_interval``: the safe intervals of (4.3) as inequality rows above the user. No
    reference: P_g does not apply."""

    def share(self, tick, f, seen) -> Shared:
        c, a = self.config, self.config.corridor_assist
        J, _, h = self.features(f, seen)
        diag = {"h_xf": h[0], "h_theta_m": h[1], "visibility": seen}
        lower, upper = safe_bounds(f, seen, a)
        result = qp_interval(tick.v_op, J, f.as_array(), lower, upper, a.interval_gain, *tick.box,
                             np.array(a.metric), c.solver, self.qp.warm, tick.coupled)
        u = self.qp.take(result, diag)
        return _qp_shared(u, result, tick.v_op, 1.0, diag)


class Guideline(_Corridor):
    """``qp``, chapter 8's order: (1) the walls, a barrier on each footprint corner's clearance
    from the remembered pose (so the walls never fade); (2) the features kept inside their hard
    limits; (3) the corrected corridor law's omega shared with the user's by A P_g of
    (7.8)-(7.9), from the smallest clearance."""

    remembers_pose = True

    def share(self, tick, f, seen) -> Shared:
        c, a, v_op = self.config, self.config.corridor_assist, tick.v_op
        J, _, h = self.features(f, seen)
        diag = {"h_xf": h[0], "h_theta_m": h[1], "visibility": seen}
        walls = walls_at_pose(self.pose.pose, self.robot.footprint, a.width, c.wall_safe, c.wall_gamma)
        keep = hard_limit_rows(f, J, seen, a)
        omega = corridor_omega(f, c, self.theta_m_star, float(v_op[0]), jacobian=J)
        A = weigh(tick.obs.confidence, danger_assistance(walls.clearance, *c.wall_danger)) * seen
        result = guideline.qp_guideline([walls.task], [keep.task], v_op, np.array([v_op[0], omega]), A, *tick.box,
                                        np.array(a.metric), c.solver, self.qp.warm, tick.coupled)
        u = self.qp.take(result, diag)
        diag.update({"clearance_model": walls.clearance, "omega_r": omega, "alpha_v": A[0], "alpha_omega": A[1]})
        return Shared(u, A, float(A[1]), result.levels, diag)


class RecedingCorridor(_Corridor):
    """``qp_mpc``: the corridor law's omega at the user's speed, shared by A P_g of (7.8) from the
    walls' clearance, over a horizon that keeps the walls (from the remembered pose)."""

    remembers_pose = True

    def __init__(self, config, robot) -> None:
        super().__init__(config, robot)
        self.receding = Receding(config, robot)

    def share(self, tick, f, seen) -> Shared:
        c, width, v_op = self.config, self.config.corridor_assist.width, tick.v_op
        x0 = self.pose.pose
        omega = corridor_omega(f, c, self.theta_m_star, float(v_op[0]))
        clearance = wall_clearance_at(*x0[1:], self.robot.footprint, width).smallest
        A = weigh(tick.obs.confidence, danger_assistance(clearance, *c.wall_danger)) * seen
        diag = {"omega_r": omega, "visibility": seen, "clearance_model": clearance}
        return self.receding(tick, x0, corridor_walls(width), np.array([v_op[0], omega]), A, diag)


TASK = "corridor_following"
MODES = (
    Mode(TASK, "autonomous", "corridor law at v*", ("corridor features",), "the law alone", Autonomous),
    Mode(TASK, "analytic", "-lambda J^(+H) e", ("corridor feature equalities",), "projection (4.7)", Projection),
    Mode(TASK, "qp", "corridor law", ("walls (pose)", "feature hard limits"), "chapter 8 order", Guideline),
    Mode(TASK, "qp_projection", "-lambda J e", ("corridor feature equalities",), "qp_projection (4.7)",
         QPProjection),
    Mode(TASK, "qp_interval", "none", ("feature safe intervals",), "qp_interval", QPInterval),
    Mode(TASK, "qp_mpc", "corridor law", ("walls (pose)",), "receding horizon (7.7)", RecedingCorridor),
)
