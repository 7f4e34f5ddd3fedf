"""Real pedestrians replayed into a scenario's world (``world.replay``, issue "Risk-RRT"): the
ETH/UCY annotations of :mod:`planners.crowds.replay`, placed in the world by a rigid motion and
started at a chosen time of the recording.

A point p of the recording's ground plane lies in the world at ``R(heading) p + (x, y)``, with
``origin`` = (x, y, heading); velocities turn by R, walking directions by ``heading``. The run's
t = 0 is the recording's ``t0`` (seconds: frame number times the sequence's seconds per frame).
People appear at their first annotation and leave after their last, so the number of people
changes during a run; each keeps one identity (:attr:`ReplayedPeople.identities`), which the
laser's tracker keys its memory on. They do not react to the chair.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planners.crowds.replay import CrowdReplay, PeopleAt
from qpctl.fformation import FFormation
from qpctl.frames import rot_z, wrap_angle

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Placement:
    """A recording (``replay``), the recording's time at the run's t = 0 (``t0`` [s]) and where its
    frame lies in the world (``origin`` = x, y [m], heading [rad]: module docstring)."""

    replay: CrowdReplay
    t0: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.t0) and np.all(np.isfinite(self.origin))):
            raise ValueError("replay: t0 and origin must be finite")

    def at(self, t: float) -> PeopleAt:
        """The people present at the run's time ``t``, in the world frame."""
        p = self.replay.at(self.t0 + t)
        R = rot_z(self.origin[2])[:2, :2]
        return PeopleAt(ids=p.ids, positions=p.positions @ R.T + np.asarray(self.origin[:2]),
                        velocities=p.velocities @ R.T, headings=wrap_angle(p.headings + self.origin[2]),
                        group_of=p.group_of)


@dataclass
class ReplayedPeople:
    """A :class:`Placement` and the run's clock: :meth:`step` moves everyone on by dt."""

    placement: Placement
    t: float = 0.0
    _now: PeopleAt | None = field(default=None, init=False, repr=False)
    _split: tuple | None = field(default=None, init=False, repr=False)  # split() of this tick

    def step(self, dt: float) -> None:
        self.t += dt
        self._now = self._split = None

    def now(self) -> PeopleAt:
        if self._now is None:
            self._now = self.placement.at(self.t)
        return self._now

    @property
    def identities(self) -> int:
        """How many people the recording holds: each person's identity is its index in the
        recording's ``ids`` (:meth:`indices`)."""
        return int(self.placement.replay.ids.size)

    def indices(self) -> IntArray:
        """The identity of each person present now, in the order of :meth:`now`."""
        return np.searchsorted(self.placement.replay.ids, self.now().ids).astype(np.int64)

    def split(self) -> tuple[PeopleAt, tuple[FFormation, ...], Array]:
        """Those present now who walk alone, the F-formations of the walking groups present (two
        members or more at distinct places) and each formation's velocity (its members' mean);
        computed once a tick (the social measures and the social scene both read it)."""
        if self._split is None:
            now = self.now()
            formations, member_of = now.formations()
            velocities = np.array([now.velocities[member_of == j].mean(axis=0) for j in range(len(formations))])
            self._split = (now.subset(member_of < 0), formations, velocities.reshape(-1, 2))
        return self._split
