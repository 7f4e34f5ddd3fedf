"""Sharing strategies: how the user's command, the reference and the task terms become the
command. Each analytic blend of the thesis sits beside its QP recast, one module per form:

* :mod:`.linear`: (7.7) with A from (7.8)-(7.9), analytic and as one QP level;
* :mod:`.projection`: (4.7) / (4.10), analytic and as feature rows above the user;
* :mod:`.doorway`: (4.13)-(4.16), analytic and as (7.7)'s QP;
* :mod:`.interval`: feature intervals above the user (QP only);
* :mod:`.guideline`: the order of chapter 8's guidelines as levels (QP only);
* :mod:`.policy`: policy blending, the all-or-nothing baseline of shared autonomy;
* :mod:`.receding`: (7.7)'s target over a horizon, the ``qp_mpc`` mode (QP only; not imported here);
* :mod:`.result`: :class:`Shared`, the typed result every strategy gives the controller.
"""

from .doorway import DoorwayAssistParams, doorway_alpha, doorway_blend, doorway_weights, qp_doorway
from .guideline import qp_guideline
from .interval import qp_interval
from .linear import blend_tasks, danger_assistance, linear_blend, qp_linear, weighted_track
from .policy import POLICY_MARGIN, policy_assistance, posterior_margin
from .projection import ProjectionBlend, projection_blend, qp_projection
from .result import Shared

__all__ = ["POLICY_MARGIN", "DoorwayAssistParams", "ProjectionBlend", "Shared", "blend_tasks", "danger_assistance",
           "doorway_alpha", "doorway_blend", "doorway_weights", "linear_blend", "policy_assistance", "posterior_margin",
           "projection_blend", "qp_doorway", "qp_guideline", "qp_interval", "qp_linear", "qp_projection",
           "weighted_track"]
