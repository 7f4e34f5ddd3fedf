"""Where the chair can be: the :class:`intent.base.FreeSpace` test that the goal predictor uses to
keep random short-term goals (figure 7.2) out of walls, personal spaces and O-spaces.

A pose is free when the footprint there meets no wall segment (the exact separating-axis test of
:func:`planners.riskrrt.walls.footprint_hits`), when the footprint enters no personal space and
no O-space (:meth:`planners.social_costs.SocialScene.encroachment` on the sampled footprint, the
``social_encroachments`` rule of ARCHITECTURE.md), and, with ``line_of_sight``, when the segment
from the chair to the pose crosses no wall: a point behind a wall is not a short-term goal the
user can be heading to. The predictor (``intent``) sees only the protocol; this module builds it
from the planners' geometry, so intent imports nothing but ``qpctl``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qpctl.robots import Footprint

from .riskrrt.walls import as_segments, footprint_hits, segments_cross
from .social_costs import SocialScene, polygon_samples

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ChairFreeSpace:
    """The free-space test at time ``t`` (module docstring). ``walls`` (M, 4) segments
    ``[x1, y1, x2, y2]``; ``scene`` people and groups (None: nobody); ``spacing`` the pitch of
    the footprint samples for the social-space test [m]."""

    footprint: Footprint = field(default_factory=Footprint)
    walls: Array = field(default_factory=lambda: np.zeros((0, 4)))
    scene: SocialScene | None = None
    t: float = 0.0
    spacing: float = 0.05
    line_of_sight: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "walls", as_segments(self.walls))
        if not self.spacing > 0:
            raise ValueError("free space: spacing must be positive")

    def _samples(self) -> Array:
        return polygon_samples(self.footprint.corners(), self.spacing)

    def __call__(self, state: ArrayLike, poses: ArrayLike) -> NDArray[np.bool_]:
        q = np.asarray(poses, dtype=float).reshape(-1, 3)
        ok = ~footprint_hits(self.footprint, q, self.walls)
        if self.line_of_sight:
            ok &= ~segments_cross(np.asarray(state, dtype=float)[:2], q[:, :2], self.walls)
        if self.scene is not None and (self.scene.n_people or self.scene.n_groups):
            local = self._samples()
            for k in np.flatnonzero(ok):
                c, s = np.cos(q[k, 2]), np.sin(q[k, 2])
                world = local @ np.array([[c, s], [-s, c]]) + q[k, :2]
                ok[k] = not self.scene.encroachment(world, self.t).any
        return ok
