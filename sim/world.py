"""The simulated world: a straight corridor along +x centred on y = 0, doors as gaps in its walls
with their doorposts as points at the gap ends, and extra wall segments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config import WorldSpec

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Door:
    side: str  # "left" (+y wall) or "right" (-y wall)
    at: float  # centre along the corridor [m]
    width: float
    wall_y: float

    @property
    def posts(self) -> Array:
        """The two doorposts (near one first, for a robot driving along +x)."""
        return np.array([[self.at - self.width / 2, self.wall_y], [self.at + self.width / 2, self.wall_y]])

    @property
    def normal_heading(self) -> float:
        """Heading of a robot facing through the door, out of the corridor."""
        return np.pi / 2 if self.side == "left" else -np.pi / 2


@dataclass(frozen=True)
class World:
    width: float
    length: float
    doors: tuple[Door, ...]
    segments: Array  # (n, 4): x1, y1, x2, y2

    @classmethod
    def from_spec(cls, spec: WorldSpec) -> "World":
        c = spec.corridor
        doors = tuple(
            Door(d.side, d.at, d.width, c.width / 2 if d.side == "left" else -c.width / 2)
            for d in sorted(c.doors, key=lambda d: d.at)
        )
        segs = []
        for side, y in (("left", c.width / 2), ("right", -c.width / 2)):
            cuts = sorted((d.at - d.width / 2, d.at + d.width / 2) for d in doors if d.side == side)
            x0 = 0.0
            for a, b in cuts:
                if a > x0:
                    segs.append((x0, y, a, y))
                x0 = max(x0, b)
            if c.length > x0:
                segs.append((x0, y, c.length, y))
        segs += [tuple(w) for w in spec.walls]
        return cls(c.width, c.length, doors, np.array(segs, dtype=float).reshape(-1, 4))

    def doorposts(self) -> Array:
        return np.concatenate([d.posts for d in self.doors]) if self.doors else np.zeros((0, 2))

    def first_door_ahead(self, x: float) -> Door | None:
        return next((d for d in self.doors if d.at > x), None)
