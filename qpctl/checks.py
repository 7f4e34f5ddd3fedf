"""Parameter checks that NaN cannot pass.

``x <= 0`` is False for NaN, so a check written that way lets a NaN parameter through when a
dataclass is built in code (configs refuse NaN at load, code does not); ``not x > 0`` is True
for it. Python's ``min`` is no help either: ``min(nan, 1.0)`` is nan but ``min(1.0, nan)`` is 1.0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def positive(*values: float | Iterable[float]) -> bool:
    """Whether every value (or every element of an iterable value) is > 0 (False for NaN)."""
    return all(v > 0 for v in _flat(values))


def non_negative(*values: float | Iterable[float]) -> bool:
    """Whether every value (or every element of an iterable value) is >= 0 (False for NaN)."""
    return all(v >= 0 for v in _flat(values))


def _flat(values):
    for v in values:
        if isinstance(v, Iterable):
            yield from v
        else:
            yield v


SMALL = 16  # arrays up to this size are checked through a Python sum: numpy's reductions cost more


def finite(*values) -> bool:
    """Whether every value given (scalars or arrays; None skipped) is finite. (math.isfinite
    of the scalars and of an array's sum, which is NaN or infinite exactly when an element is,
    or when finite elements near 1e308 overflow, which no measured quantity comes near: one
    reduction with no temporary array, a Python sum for small arrays, on which numpy's calls
    cost microseconds, and this runs every tick.)"""
    for v in values:
        if v is None:
            continue
        if isinstance(v, float):
            if not math.isfinite(v):
                return False
        elif isinstance(v, np.ndarray) and v.dtype == np.float64 and v.size <= SMALL:
            if not math.isfinite(sum(v.ravel().tolist())):
                return False
        else:
            a = v if isinstance(v, np.ndarray) and v.dtype == np.float64 else np.asarray(v, dtype=float)
            if not math.isfinite(np.add.reduce(a, axis=None)):  # one reduction, no temporary array
                return False
    return True
