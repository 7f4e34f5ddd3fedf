"""Reactive crowd-navigation baselines on the :class:`planners.base.Planner` protocol (issue
"Risk-RRT", item 5): ORCA (van den Berg, Guy, Lin and Manocha 2011, through ``pyrvo``, the RVO2
library's bindings) and the social force (Helbing and Molnar 1995, the project's own
``planners.riskrrt.social_force``). Both steer a point ahead of the axle as a holonomic agent and
turn its velocity into unicycle commands within the bounds (``holonomic``)."""

from .holonomic import PointAhead
from .orca import OrcaConfig, OrcaPlanner
from .social_force import SocialForceConfig, SocialForcePlanner

__all__ = ["OrcaConfig", "OrcaPlanner", "PointAhead", "SocialForceConfig", "SocialForcePlanner"]
