"""Risk-RRT (thesis 5.3.3, Algorithm 1; Fulgenzi et al. 2010, Rios-Martinez et al. 2011): the
prediction of people over the horizon, the risk of a footprint pose at a time, the tree and its
tracking.

* ``prediction``: tracked ``People`` -> ``Prediction`` (Gaussian positions per time step), by
  constant velocity with growing uncertainty or by the social force (``social_force``) among walls.
* ``risk``: P_collision with each predicted person (``gaussian_polygon``), the personal and
  interaction spaces as virtual obstacles (``social_maximum``), the static test (``walls``), and a
  branch's probability of success.
* ``planner``: the tree grown with OMPL's control RRT (edges of ``motion``, nodes and the best
  branch in ``tree``, an early bound in ``bound``, the rotate-translate-rotate seed chains through
  a narrow way in, a door, in ``way_in``), a :class:`planners.base.Planner`.
* ``tracking``: the Kanayama et al. 1991 law that turns the branch into references within the bounds.

``planner`` and ``tracking`` are imported from their modules (``planner`` needs OMPL).
"""

from .gaussian_polygon import gaussian_polygon_mass, grown_footprint
from .prediction import (
    ConstantVelocity,
    People,
    PredictedAt,
    Prediction,
    people_from_scene,
    predict_constant_velocity,
    predict_frozen,
    predict_social_force,
    tracked_people,
)
from .risk import (
    NodeRisk,
    RiskModel,
    branch_success,
    child_success,
    combined_collision,
    interaction_space_probability,
    node_risk,
    person_collision_probability,
    personal_space_probability,
    risk_at,
    static_collision,
)
from .social_force import SocialForce
from .walls import footprint_hits, nearest_on_segments

__all__ = [
    "ConstantVelocity",
    "NodeRisk",
    "People",
    "PredictedAt",
    "Prediction",
    "RiskModel",
    "SocialForce",
    "branch_success",
    "child_success",
    "combined_collision",
    "footprint_hits",
    "gaussian_polygon_mass",
    "grown_footprint",
    "interaction_space_probability",
    "nearest_on_segments",
    "node_risk",
    "people_from_scene",
    "person_collision_probability",
    "personal_space_probability",
    "predict_constant_velocity",
    "predict_frozen",
    "predict_social_force",
    "risk_at",
    "static_collision",
    "tracked_people",
]
