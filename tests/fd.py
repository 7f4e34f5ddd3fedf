"""Finite differences along the exact unicycle flow, shared by the Jacobian tests."""

from __future__ import annotations

import numpy as np

from qpctl.robots import Unicycle

DT = 1e-5  # central-difference step: truncation ~1e-10 |f'''|, rounding ~1e-11
_ROBOT = Unicycle()


def close(a, b) -> bool:
    """The entry-wise tolerance |a - b| <= 1e-6 + 1e-4 |b| (b the analytic value)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.all(np.abs(a - b) <= 1e-6 + 1e-4 * np.abs(b)))


def flow(pose, u, t: float) -> np.ndarray:
    """Exact unicycle flow for constant u = (v, omega) over time t (t may be negative)."""
    return _ROBOT.integrate(np.asarray(pose, float), np.asarray(u, float), t)


def fd_jacobian(feature, pose) -> np.ndarray:
    """d feature / du by central differences along u = (1, 0) and (0, 1)."""
    units = ((1.0, 0.0), (0.0, 1.0))
    cols = [(np.asarray(feature(flow(pose, u, DT))) - np.asarray(feature(flow(pose, u, -DT)))) / (2 * DT) for u in units]
    return np.column_stack(cols)
