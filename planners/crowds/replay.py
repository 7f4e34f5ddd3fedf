"""Real pedestrians replayed: the ETH (BIWI/EWAP, Pellegrini et al. 2009) and UCY (Lerner et al.
2007) annotations as people with positions and velocities at any time, and their walking groups.

The files (the original annotations, as OpenTraj ships them; not the re-sampled copies of the
trajectory-prediction benchmarks, whose ``biwi_eth.txt`` keeps every 10th frame number of a sequence
annotated every 6th, so that its rows are 0.667 s apart, not 0.4 s):

* ``obsmat.txt``: one row per person per annotated frame, whitespace separated,

      frame  person_id  pos_x  pos_z  pos_y  v_x  v_z  v_y

  positions in metres on the world ground plane (the homography ``H.txt`` maps image to world),
  velocities in m/s; ``pos_z`` and ``v_z`` are unused (0). Rows need not be sorted.
* ``groups.txt``: one line per walking group, the space-separated person ids of its members (a line
  with one id, or none, is no group).

Time. A row's time is ``frame * frame_period``: the annotation is every 0.4 s, which is every 6th
video frame in ETH's ``seq_eth`` (``frame_period`` = 0.4 / 6 s) and every 10th in ``seq_hotel`` and
the UCY scenes (0.04 s, 25 fps video); ``SCENES`` holds the five sequences' folders and periods.

Between annotations a person moves on the straight segment between them at the segment's constant
velocity: the replayed position is the linear interpolation of the annotated positions, and the
replayed velocity is its derivative, (p_{k+1} - p_k) / (t_{k+1} - t_k) on [t_k, t_{k+1}). The
files' own velocity columns are finite-difference estimates whose scheme differs by scene (central
differences in ETH, backward in zara01/02, forward in students03, measured on the files: agreement to
1e-5 m/s), so they are not used: the replay's velocity is always the slope of its own position.
A person exists from their first to their last annotated time (with one annotation: at that
instant only) and is absent outside.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from qpctl.fformation import FFormation, fformation

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

_OBSMAT_COLUMNS = 8
_X, _Y = 2, 4  # pos_x and pos_y columns of obsmat.txt (pos_z, column 3, is unused)


@dataclass(frozen=True)
class Sequence:
    """Where a sequence's files lie under the dataset's ``original/`` folder, and ``frame_period``,
    the seconds per video frame number (module docstring)."""

    folder: str
    frame_period: float


# the five original sequences (module docstring): name -> folder and seconds per frame number
SCENES: dict[str, Sequence] = {
    "eth": Sequence("ETH/seq_eth", 0.4 / 6),
    "hotel": Sequence("ETH/seq_hotel", 0.04),
    "zara01": Sequence("UCY/zara01", 0.04),
    "zara02": Sequence("UCY/zara02", 0.04),
    "students03": Sequence("UCY/students03", 0.04),
}


def parse_obsmat(text: str) -> Array:
    """The rows of an ``obsmat.txt`` (module docstring) as an (N, 8) array; raises on a row of
    another width or a non-finite value."""
    rows = [line.split() for line in text.splitlines() if line.strip()]
    if any(len(r) != _OBSMAT_COLUMNS for r in rows):
        raise ValueError(f"obsmat: every row must have {_OBSMAT_COLUMNS} columns")
    table = np.array(rows, dtype=float).reshape(-1, _OBSMAT_COLUMNS)
    if not np.all(np.isfinite(table)):
        raise ValueError("obsmat: values must be finite")
    return table


def parse_groups(text: str) -> tuple[tuple[int, ...], ...]:
    """The groups of a ``groups.txt``: one tuple of person ids per line with two ids or more."""
    groups = []
    for line in text.splitlines():
        ids = tuple(int(float(w)) for w in line.split())
        if len(ids) >= 2:
            groups.append(ids)
    return tuple(groups)


@dataclass(frozen=True)
class PeopleAt:
    """The people present at one time: ``ids`` (P,), ``positions`` (P, 2) [m], ``velocities``
    (P, 2) [m/s], ``headings`` (P,) [rad] (the walking direction; a person at rest keeps the last
    one they walked in, or their first), ``group_of`` (P,) the index into the replay's ``groups`` of
    each person's group, -1 for none."""

    ids: IntArray
    positions: Array
    velocities: Array
    headings: Array
    group_of: IntArray

    @property
    def count(self) -> int:
        return int(self.ids.size)

    def subset(self, keep) -> PeopleAt:
        """The people where the boolean mask ``keep`` (P,) holds."""
        m = np.asarray(keep, dtype=bool)
        return PeopleAt(ids=self.ids[m], positions=self.positions[m], velocities=self.velocities[m],
                        headings=self.headings[m], group_of=self.group_of[m])

    @property
    def poses(self) -> Array:
        """(P, 3) ``[x, y, heading]``."""
        return np.column_stack([self.positions, self.headings])

    def formations(self) -> tuple[tuple[FFormation, ...], IntArray]:
        """The F-formations (``qpctl.fformation``) of the walking groups with two members or more
        present, and each person's index into them (-1: none); members at one point form none."""
        formations, member_of = [], np.full(self.count, -1, dtype=np.int64)
        for g in np.unique(self.group_of[self.group_of >= 0]):
            rows = np.flatnonzero(self.group_of == g)
            xy = self.positions[rows]
            if rows.size < 2 or np.max(np.linalg.norm(xy - xy[0], axis=1)) == 0.0:
                continue
            member_of[rows] = len(formations)
            formations.append(fformation(self.poses[rows]))
        return tuple(formations), member_of


@dataclass(frozen=True)
class CrowdReplay:
    """Annotated people replayed (module docstring). Build with :meth:`from_obsmat`.

    Rows sorted by person, then time: ``person`` (N,) index into ``ids``, ``times`` (N,) [s],
    ``positions`` (N, 2) [m], ``slopes`` (N, 2) the velocity over [t_k, t_{k+1}) (the last row of a
    person repeats the previous slope, for the instant t = its last time), ``headings`` (N,);
    per person ``ids`` (P,), ``first`` and ``last`` row, ``start`` and ``end`` times; ``groups``:
    member ids of each walking group."""

    name: str
    ids: IntArray
    person: IntArray
    times: Array
    positions: Array
    slopes: Array
    headings: Array
    first: IntArray
    last: IntArray
    groups: tuple[tuple[int, ...], ...] = ()

    @classmethod
    def from_obsmat(cls, table: Array, frame_period: float, groups: tuple[tuple[int, ...], ...] = (),
                    name: str = "") -> CrowdReplay:
        """From the (N, 8) rows of ``parse_obsmat`` and ``frame_period`` seconds per frame number;
        a row repeating a person's frame is refused."""
        a = np.asarray(table, dtype=float).reshape(-1, _OBSMAT_COLUMNS)
        if not (frame_period > 0 and np.isfinite(frame_period)) or a.shape[0] == 0:
            raise ValueError("crowd replay: frame_period must be positive and the table not empty")
        order = np.lexsort((a[:, 0], a[:, 1]))
        a = a[order]
        ids, person = np.unique(a[:, 1].astype(np.int64), return_inverse=True)
        times = a[:, 0] * frame_period
        same = person[1:] == person[:-1]
        if np.any(same & (np.diff(times) <= 0)):
            raise ValueError("crowd replay: a person has two rows at one frame")
        first = np.flatnonzero(np.r_[True, ~same])
        last = np.r_[first[1:] - 1, a.shape[0] - 1]
        positions = a[:, [_X, _Y]]
        slopes = np.zeros_like(positions)
        inner = np.flatnonzero(same)  # rows k with a successor k + 1 of the same person
        slopes[inner] = (positions[inner + 1] - positions[inner]) / (times[inner + 1] - times[inner])[:, None]
        ends = last[last > first]
        slopes[ends] = slopes[ends - 1]
        headings = _headings(slopes, person, first, last)
        known = set(ids.tolist())
        kept = tuple(g for g in (tuple(i for i in grp if i in known) for grp in groups) if len(g) >= 2)
        out = cls(name=name, ids=ids, person=person, times=times, positions=positions, slopes=slopes,
                  headings=headings, first=first, last=last, groups=kept)
        for field_name in ("ids", "person", "times", "positions", "slopes", "headings", "first", "last"):
            getattr(out, field_name).setflags(write=False)
        return out

    @property
    def start(self) -> Array:
        return self.times[self.first]

    @property
    def end(self) -> Array:
        return self.times[self.last]

    @property
    def span(self) -> tuple[float, float]:
        """The first and last annotated times [s]."""
        return float(self.times.min()), float(self.times.max())

    def at(self, t: float) -> PeopleAt:
        """The people present at time ``t`` (module docstring)."""
        if not np.isfinite(t):
            raise ValueError("crowd replay: t must be finite")
        present = np.flatnonzero((self.start <= t) & (self.end >= t))
        rows = np.empty(present.size, dtype=np.int64)
        for n, p in enumerate(present):  # the row whose interval [t_k, t_k+1) holds t
            lo, hi = self.first[p], self.last[p]
            rows[n] = lo + np.searchsorted(self.times[lo : hi + 1], t, side="right") - 1
        rows = np.minimum(rows, self.last[present])
        nxt = np.minimum(rows + 1, self.last[present])
        span = self.times[nxt] - self.times[rows]
        w = np.where(span > 0, (t - self.times[rows]) / np.where(span > 0, span, 1.0), 0.0)
        positions = self.positions[rows] + w[:, None] * (self.positions[nxt] - self.positions[rows])
        ids = self.ids[present]
        return PeopleAt(ids=ids, positions=positions, velocities=self.slopes[rows].copy(),
                        headings=self.headings[rows].copy(), group_of=self._group_of(ids))

    def _group_of(self, ids: IntArray) -> IntArray:
        index = {pid: g for g, members in enumerate(self.groups) for pid in members}
        return np.array([index.get(int(i), -1) for i in ids], dtype=np.int64)


_MOVING = 0.05  # m/s: a slower slope leaves the heading where it was


def _headings(slopes: Array, person: IntArray, first: IntArray, last: IntArray) -> Array:
    """The walking direction of each row; at rest, the person's last direction before (or, before
    they first move, their first one)."""
    out = np.zeros(slopes.shape[0])
    moving = np.hypot(slopes[:, 0], slopes[:, 1]) > _MOVING
    angle = np.arctan2(slopes[:, 1], slopes[:, 0])
    for lo, hi in zip(first, last):
        idx = np.arange(lo, hi + 1)
        mv = idx[moving[idx]]
        if mv.size == 0:
            continue
        # forward fill the last moving row's angle; rows before the first moving row take it too
        source = np.maximum.accumulate(np.where(moving[idx], idx, mv[0]))
        out[idx] = angle[source]
    return out


def load_scene(root: Path, name: str) -> CrowdReplay:
    """Scene ``name`` of ``SCENES`` from its ``obsmat.txt`` and ``groups.txt`` under ``root`` (the
    dataset's ``original/`` folder, as OpenTraj ships it); raises ``OSError`` for a missing file
    and ``ValueError`` for a bad one."""
    seq = SCENES[name]
    folder = Path(root) / seq.folder
    table = parse_obsmat((folder / "obsmat.txt").read_text())
    groups = parse_groups((folder / "groups.txt").read_text())
    return CrowdReplay.from_obsmat(table, seq.frame_period, groups, name)
