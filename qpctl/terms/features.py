"""The corridor features as a task term: the latest trusted features and the weight that fades
the task when they are lost, their activations (4.3), and their intervals as rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..features.corridor import CorridorFeatures, usable
from ..task import interval
from .base import TASK, Rows

Array = NDArray[np.float64]

FEATURE_MARGIN = 0.01  # qp mode: features are kept this far inside their hard limits (x_f, rad)
FADED = 1e3  # a feature that is not seen fades out: its interval widens by this much at visibility 0


class CorridorView:
    """The latest trusted corridor features, and the visibility weight in [0, 1] that fades
    the task in and out over ``fade_time`` seconds as they are seen or lost."""

    def __init__(self, fade_time: float) -> None:
        self.fade_time = fade_time
        self.seen = 1.0
        self.last: CorridorFeatures | None = None

    def __call__(self, tick) -> CorridorFeatures | None:
        ok = usable(tick.obs.corridor)
        step = tick.dt / self.fade_time
        self.seen = float(np.clip(self.seen + (step if ok else -step), 0.0, 1.0))
        if ok:
            self.last = tick.obs.corridor
        else:
            tick.faults.append("corridor_features_lost")
        return self.last


def activations(f: CorridorFeatures, assist, seen: float) -> Array:
    """h = (h_xf, h_theta_m) of (4.3), faded by the visibility."""
    return seen * np.array([assist.x_f.activation(f.x_f), assist.theta_m.activation(f.theta_m)])


def widened(s: Array, lower, upper, seen: float) -> tuple[Array, Array]:
    """[lower, upper] stretched to hold the features s (a feature outside its interval may come
    back, not be thrown back) and widened to nothing as the features fade."""
    far = (1.0 - seen) * FADED
    return np.minimum(lower, s) - far, np.maximum(upper, s) + far


def hard_limit_rows(f: CorridorFeatures, J: Array, seen: float, assist) -> Rows:
    """The features kept inside their hard limits, ``FEATURE_MARGIN`` in: a user who keeps
    pushing holds a feature on its bound, where the true geometry's second-order motion within
    a tick overshoots by ~1e-9."""
    s = f.as_array()
    lower, upper = widened(s, [assist.x_f.lower + FEATURE_MARGIN, assist.theta_m.lower + FEATURE_MARGIN],
                           [assist.x_f.upper - FEATURE_MARGIN, assist.theta_m.upper - FEATURE_MARGIN], seen)
    g = assist.interval_gain
    return Rows(interval("features", J, g * (lower - s), g * (upper - s)), TASK)


def safe_bounds(f: CorridorFeatures, seen: float, assist) -> tuple[Array, Array]:
    """The safe intervals of (4.3) as the bounds of the interval task (qp_interval)."""
    return widened(f.as_array(), np.array([assist.x_f.lower_safe, assist.theta_m.lower_safe]),
                   np.array([assist.x_f.upper_safe, assist.theta_m.upper_safe]), seen)
