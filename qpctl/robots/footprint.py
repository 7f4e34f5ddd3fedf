"""A base's rectangular footprint in its own frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Footprint:
    """Rectangular footprint in the robot frame: ``length`` along x, ``width`` along y,
    the reference point (axle midpoint) ``axle_from_rear`` metres from the rear edge."""

    length: float = 1.2
    width: float = 0.7
    axle_from_rear: float = 0.35

    def corners(self) -> Array:
        """Corners (4 x 2) in the robot frame: front-left, front-right, rear-right, rear-left."""
        front = self.length - self.axle_from_rear
        rear = -self.axle_from_rear
        half = self.width / 2
        return np.array([[front, half], [front, -half], [rear, -half], [rear, half]])

    def grown(self, margin: float) -> "Footprint":
        """The rectangle grown by ``margin`` on every side, the reference point where it was."""
        return Footprint(self.length + 2.0 * margin, self.width + 2.0 * margin, self.axle_from_rear + margin)

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_lo, y_lo, x_hi, y_hi): the rectangle's extremes in the robot frame, the corners'
        least and greatest coordinates (as floats: the clearances read them every tick)."""
        front, rear, half = self.length - self.axle_from_rear, -self.axle_from_rear, self.width / 2
        return min(front, rear), min(half, -half), max(front, rear), max(half, -half)
