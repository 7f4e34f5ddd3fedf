"""Autonomous servo laws: corridor following (3.14), doorway passing (3.30), group joining (6.13).

Each law is kept in its printed form (``*_printed``) for comparison, next to the corrected law
that the controller uses by default, one module per task: :mod:`.corridor`, :mod:`.doorway`,
:mod:`.group`. Why each correction is needed is shown by the tests in ``tests/test_laws.py`` and
the true-geometry runs in ``tests/test_thesis_cases.py``. The controller reaches them through
the reference sources of :mod:`qpctl.references.servo`.
"""

from ..features.doorpost import desired_bearing
from .corridor import CorridorLawGains, corridor_following, corridor_following_printed, desired_vanishing_point
from .doorway import (
    DENOMINATOR_FLOOR,
    TANGENT_FLOOR,
    DoorwayLawOutput,
    DoorwayLawParams,
    doorway_coefficients,
    doorway_passing,
    doorway_passing_printed,
    to_axle_point,
)
from .group import (
    OPEN_LOOP_OMEGA,
    PRINTED_STACK,
    RAMP_FLOOR,
    SINGULAR_L,
    GroupJoiningParams,
    GroupLawOutput,
    GroupOrbitParams,
    GroupStackParams,
    SocialConstraintParams,
    group_activations,
    group_joining_stack,
    group_orbit,
    reactive_speed_scale,
)

__all__ = ["DENOMINATOR_FLOOR", "OPEN_LOOP_OMEGA", "PRINTED_STACK", "RAMP_FLOOR", "SINGULAR_L", "TANGENT_FLOOR",
           "CorridorLawGains", "DoorwayLawOutput", "DoorwayLawParams", "GroupJoiningParams", "GroupLawOutput",
           "GroupOrbitParams", "GroupStackParams", "SocialConstraintParams", "corridor_following",
           "corridor_following_printed", "desired_bearing", "desired_vanishing_point", "doorway_coefficients",
           "doorway_passing", "doorway_passing_printed", "group_activations", "group_joining_stack", "group_orbit",
           "reactive_speed_scale", "to_axle_point"]
