"""The group-joining task's rows (6.4-6.5, the ``qp`` mode of chapter 6): barriers on people's
intimate zones and on the group's O-space, each a term at the safety level, and the orbit law's
command tracked below them (the laser's obstacle points are :func:`qpctl.terms.walls.walls_scanned`).

Each barrier keeps d_dot >= -gamma (d - d_safe) for a disc moving in the robot frame
(:func:`social_constraint`): a person walking toward the chair, or a group drifting, tightens it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..clearance import DiscClearance
from ..laws.group import SocialConstraintParams
from ..task import Task, interval, track
from .base import SAFETY, Rows

Array = NDArray[np.float64]


def social_constraint(name: str, c: DiscClearance, velocities: Array, d_safe: float, gamma: float) -> Task:
    """Barrier rows grad . u >= -gamma (d - d_safe) - n . c_dot for discs moving at
    ``velocities`` (n, 2) in the robot frame (a person walking toward the chair tightens it)."""
    drift = np.einsum("ij,ij->i", c.normal, np.atleast_2d(velocities))
    return interval(name, c.grad, -gamma * (c.d - d_safe) - drift, np.inf, gain=gamma)


def _disc_rows(name: str, c: DiscClearance | None, velocities: Array | None, d_safe: float, gamma: float) -> Rows:
    if c is None or not c.d.size:
        return Rows(None, SAFETY)
    vel = np.zeros((c.d.size, 2)) if velocities is None else np.reshape(velocities, (c.d.size, 2))
    return Rows(social_constraint(name, c, vel, d_safe, gamma), SAFETY, float(np.min(c.d)))


def intimate_rows(people: DiscClearance | None, velocities: Array | None, params: SocialConstraintParams) -> Rows:
    """People's intimate zones plus ``params.margin`` (Hall, 5.3.1), at their velocities."""
    return _disc_rows("people", people, velocities, params.intimate + params.margin, params.gamma)


def o_space_rows(o_space: DiscClearance | None, velocity: Array | None, params: SocialConstraintParams) -> Rows:
    """The group's O-space disc, ``params.margin`` out, at the group's velocity (6.3)."""
    return _disc_rows("o_space", o_space, velocity, params.margin, params.gamma)


def group_levels(u_r: Array, rows: list[Rows], weights: tuple[float, float] = (1.0, 0.1)) -> list[list[Task]]:
    """The group-joining stack as a prioritised QP: level 1 the terms' barrier rows, level 2 the
    law's command ``u_r`` tracked with ``weights`` on (v, omega). With no constraint active the
    QP returns ``u_r`` (inside level 0)."""
    return [[r.task for r in rows if r.task is not None], [track("group", u_r, np.array(weights))]]

