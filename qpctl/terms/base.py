"""What a task term gives for one tick."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..task import Task

SAFETY, TASK = 1, 2  # the levels of chapter 8's order above the sharing (level 0 is the robot's limits)


@dataclass(frozen=True)
class Rows:
    """One term's rows this tick: ``task`` at priority ``level`` (None: no rows this tick),
    ``clearance`` the smallest distance it sees [m] (inf: none), ``lost`` the fault when its
    input is missing (None: present)."""

    task: Task | None
    level: int
    clearance: float = math.inf
    lost: str | None = None


def levels(rows: list[Rows]) -> tuple[list[Task], list[Task]]:
    """The safety and task levels of :func:`qpctl.sharing.guideline.qp_guideline`."""
    return ([r.task for r in rows if r.task is not None and r.level == SAFETY],
            [r.task for r in rows if r.task is not None and r.level == TASK])
