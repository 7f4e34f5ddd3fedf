"""A barrier on each doorpost seen now or remembered (a doorpost leaves the camera's view as the
chair comes alongside it, which is when the footprint can still hit it)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import disc_clearance
from ..robots import Footprint
from ..task import barrier_constraint
from .base import SAFETY, Rows

Array = NDArray[np.float64]


def doorpost_rows(points: Array, footprint: Footprint, d_safe: float, gamma: float) -> Rows:
    posts = disc_clearance(footprint, points, 0.0)
    task = barrier_constraint("doorposts", posts.d, posts.grad, d_safe, gamma) if posts.d.size else None
    return Rows(task, SAFETY, float(np.min(posts.d, initial=np.inf)))
