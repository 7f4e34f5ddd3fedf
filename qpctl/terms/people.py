"""Barriers on people's intimate zones (5.2, Hall), tightened by each person's approach speed."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import disc_clearance
from ..frames import UNICYCLE_PLANAR
from ..robots import Footprint
from .base import SAFETY, Rows
from .group import social_constraint

Array = NDArray[np.float64]

INTIMATE_ZONE = 0.45  # m, Hall's intimate distance (5.2)


def people_rows(people: Array | None, footprint: Footprint, gamma: float, planar: Array = UNICYCLE_PLANAR) -> Rows:
    """``people``: (n, 4) rows x, y, vx, vy in the robot frame, or None; ``planar``: the
    robot's map from u to its body twist."""
    if people is None or not len(people):
        return Rows(None, SAFETY)
    people = np.asarray(people, dtype=float)
    near = disc_clearance(footprint, people[:, :2], INTIMATE_ZONE, planar)
    # a person walking toward the chair tightens the barrier by their approach speed
    return Rows(social_constraint("people", near, people[:, 2:4], 0.0, gamma), SAFETY, float(np.min(near.d)))
