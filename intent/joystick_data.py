"""Real joystick traces of a powered wheelchair: parsing and the quantities the user model is fitted
to (``scripts/fit_joystick.py``).

The data: a WHILL powered wheelchair driven with its joystick by 6 drivers (``user1`` ..
``user6``) at two speed settings (``s1``: about 0.3 m/s and 0.6 rad/s at full deflection,
``s3``: about 1.15 m/s and 1.2 rad/s) along set circuits, 10 Hz, about 56 minutes in all (ETH
Zurich SCAI Lab, repository tchernin/posture-control, folder ``data/csv_files``, GPL-3.0; the
project reads them from ``../shared/data/wheelchair_joystick`` and never ships them). One file
per driver and setting, ``userN_sK.csv``:

* no header; the first row may be incomplete (fewer than 32 fields) and is skipped, as any row
  without 32 fields is;
* 32 comma-separated fields per row, 0.1 s apart (no time stamps): 0-23 seat and backrest
  pressure cells; 24 ``odom_linear_x`` v [m/s]; 25 ``odom_angular_z`` omega [rad/s] (wheel
  odometry); 26-28 IMU; 29 ``joy_ax1``, the turn axis in [-1, 1], positive = turn left;
  30 ``joy_ax2``, the forward axis in [-1, 1]; 31 the circuit: ``huit`` (figure eight),
  ``mov_stop`` (forward and brake), ``rect_cc`` / ``rect_cl`` (rectangle, both ways), ``rot``
  (rotation on the spot).

Consecutive rows of one circuit are one recording; a change of circuit starts a new
:class:`Segment`. Nothing here reads a file (the ``intent`` layer reads none): the caller passes
the text. Poses are dead-reckoned from the odometry with the unicycle's exact arc
(:meth:`qpctl.robots.Unicycle.integrate`), in each segment's own frame (start at the origin,
facing +x): there is no map, so only relative motion over a few seconds is meaningful.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from qpctl.frames import wrap_angle
from qpctl.robots import Unicycle

Array = NDArray[np.float64]

DT = 0.1  # s between rows
N_FIELDS = 32
V, OMEGA, TURN, FORWARD, CIRCUIT = 24, 25, 29, 30, 31
CIRCUITS = ("huit", "mov_stop", "rect_cc", "rect_cl", "rot")
_NAME = re.compile(r"(user\d+)_(s\d+)\.csv$")


@dataclass(frozen=True, eq=False)
class Segment:
    """One recording: ``axes`` (N, 2) the stick (forward, turn) in [-1, 1]; ``odom`` (N, 2) the
    chair's measured (v [m/s], omega [rad/s]), row k of both at time k * dt."""

    driver: str
    level: str
    circuit: str
    axes: Array
    odom: Array
    dt: float = DT

    @property
    def size(self) -> int:
        return int(self.axes.shape[0])

    @cached_property
    def poses(self) -> Array:
        """(N, 3) dead-reckoned poses, pose k + 1 = pose k after odom k held for dt."""
        robot, out = Unicycle(), np.zeros((self.size, 3))
        for k in range(self.size - 1):
            out[k + 1] = robot.integrate(out[k], self.odom[k], self.dt)
        return out


def trace_name(filename: str) -> tuple[str, str]:
    """(driver, level) of a file name ``userN_sK.csv``; ValueError otherwise."""
    m = _NAME.search(filename)
    if m is None:
        raise ValueError(f"joystick data: {filename!r} is not named userN_sK.csv")
    return m.group(1), m.group(2)


def parse_trace(text: str, driver: str, level: str) -> tuple[Segment, ...]:
    """The segments of one file's text (module docstring for the format). Rows without 32
    fields are skipped; a row of 32 fields that does not parse is an error naming its line."""
    rows, labels = [], []
    for n, line in enumerate(text.splitlines(), start=1):
        fields = line.strip().split(",")
        if len(fields) != N_FIELDS:
            continue
        try:
            rows.append([float(fields[i]) for i in (V, OMEGA, FORWARD, TURN)])
        except ValueError as exc:
            raise ValueError(f"joystick data: line {n} of {driver}_{level}: {exc}") from None
        labels.append(fields[CIRCUIT].strip())
    data = np.array(rows, dtype=float).reshape(-1, 4)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"joystick data: non-finite values in {driver}_{level}")
    cuts = [0] + [k for k in range(1, len(labels)) if labels[k] != labels[k - 1]] + [len(labels)]
    return tuple(
        Segment(driver, level, labels[s], data[s:e, 2:4].copy(), data[s:e, 0:2].copy())
        for s, e in zip(cuts[:-1], cuts[1:])
        if e > s
    )


def travel_directions(poses: Array, horizon: int, min_travel: float) -> tuple[Array, NDArray[np.bool_]]:
    """Bearing of the displacement from pose k to pose k + horizon, relative to heading k
    (N - horizon,), and whether the chair moved at least ``min_travel`` metres (else NaN)."""
    d = poses[horizon:, :2] - poses[:-horizon, :2]
    moved = np.hypot(d[:, 0], d[:, 1]) >= min_travel
    rel = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - poses[:-horizon, 2])
    return np.where(moved, rel, np.nan), moved
