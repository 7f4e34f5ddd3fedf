"""Visual features and their Jacobians: corridor (3.6)-(3.13), doorpost (3.15)-(3.29)."""

from .corridor import (
    CorridorFeatures,
    corridor_interaction_matrix,
    corridor_interaction_matrix_printed,
    corridor_jacobian,
    corridor_jacobian_closed_form,
    corridor_jacobian_printed,
    corridor_width,
    desired_theta_m,
    desired_x_f,
    not_seen,
    theta_m_from_boundaries,
)
from .doorpost import (
    DoorpostFeature,
    desired_bearing,
    desired_bearing_rate_row,
    doorpost_from_image,
    doorpost_jacobian,
)

__all__ = [
    "CorridorFeatures",
    "DoorpostFeature",
    "corridor_interaction_matrix",
    "corridor_interaction_matrix_printed",
    "corridor_jacobian",
    "corridor_jacobian_closed_form",
    "corridor_jacobian_printed",
    "corridor_width",
    "desired_bearing",
    "desired_bearing_rate_row",
    "desired_theta_m",
    "desired_x_f",
    "doorpost_from_image",
    "doorpost_jacobian",
    "not_seen",
    "theta_m_from_boundaries",
]
