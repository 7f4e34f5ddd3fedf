"""A cheap upper bound of a node's probability of success, so that the planner can refuse at once a
step into a personal space (thesis 5.3.3) instead of waiting for its batch (``tree``).

Every Gaussian of the personal-space model (``planners.social_costs.PersonalSpace``: front or rear
sigma_x, left or right sigma_y) is at least exp(-r^2 / (2 sigma_min^2)) at distance r from the person,
sigma_min the smallest of the four, and a convex blend of them is too; so the model's maximum over
the footprint R is at least its value at R's point nearest the person, and

    P_ps,j >= w (exp(-d_j^2 / (2 sigma_min,j^2)) - 0.01),

d_j the distance from R to person j's predicted mean, w the social weight, 0.01 covering the 0.8 %
by which ``social_maximum`` may fall below the blended model's maximum. With P_node >= P_ps,j for
every j, a child's probability of success is at most its parent's times prod_j (1 - that bound):
``success_bound``. The batch evaluation then gives the exact value, never above the bound
(``tests/test_riskrrt_planner.py``). With the social spaces as a cost (``risk``), they are not in
P_node and the bound is 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .prediction import Prediction
from .risk import RiskModel
from .walls import footprint_box

_MODEL_SLACK = 0.01  # social_maximum's shortfall from the blended model's maximum is at most 0.008


@dataclass(frozen=True)
class SuccessBound:
    """Per prediction step k: the people's means and 1 / (2 sigma_min^2); the footprint box; w."""

    step: float
    people: tuple[tuple[tuple[float, float, float], ...], ...]  # [k][j] = (x, y, 1 / (2 sigma_min^2))
    centre: tuple[float, float]
    half: tuple[float, float]
    weight: float

    @classmethod
    def of(cls, model: RiskModel, prediction: Prediction, step: float) -> SuccessBound:
        """On the planner's grid k ``step`` over the prediction's horizon."""
        centre, half = footprint_box(model.footprint)
        times = step * np.arange(int(math.floor(prediction.horizon / step + 1e-9)) + 1)
        if (model.personal is None or model.social_weight == 0 or model.social == "cost"
                or prediction.means.shape[1] == 0):
            rows: tuple = tuple(() for _ in times)
        else:
            at = prediction.at(times)
            sigma = np.minimum.reduce(model.personal.sigmas(at.speeds))  # (T, P)
            inv = 1.0 / (2.0 * sigma * sigma)
            rows = tuple(tuple(zip(at.means[k, :, 0].tolist(), at.means[k, :, 1].tolist(), inv[k].tolist()))
                         for k in range(times.size))
        return cls(float(step), rows, (float(centre[0]), float(centre[1])), (float(half[0]), float(half[1])),
                   float(model.social_weight))

    def factor(self, x: float, y: float, th: float, t: float, cap: float = 1.0) -> float:
        """prod_j (1 - the bound on P_ps,j) for the footprint at (x, y, th) at time t (a multiple of
        the prediction step, as every node's time is); 0 when a bound exceeds ``cap`` (the node
        would then be an obstacle, ``tree``)."""
        people = self.people[min(int(round(t / self.step)), len(self.people) - 1)]
        if not people:
            return 1.0
        c, s = math.cos(th), math.sin(th)
        bx, by = x + c * self.centre[0] - s * self.centre[1], y + s * self.centre[0] + c * self.centre[1]
        hx, hy = self.half
        out = 1.0
        for px, py, inv in people:
            dx, dy = px - bx, py - by
            gx = max(abs(c * dx + s * dy) - hx, 0.0)
            gy = max(abs(c * dy - s * dx) - hy, 0.0)
            p = math.exp(-(gx * gx + gy * gy) * inv) - _MODEL_SLACK
            if p > 0.0:
                if self.weight * p > cap:
                    return 0.0
                out *= 1.0 - self.weight * p
        return out
