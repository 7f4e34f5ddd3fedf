"""The order of chapter 8's guidelines as the levels of one prioritised QP (the ``qp`` mode of
every task): the robot's limits, then safety, then the task's constraints, then (7.7)."""

from __future__ import annotations

from numpy.typing import NDArray
import numpy as np

from ..hqp import DEFAULT_SOLVER, HQPResult, solve_hqp
from ..task import Task
from .linear import blend_tasks

Array = NDArray[np.float64]


def qp_guideline(safety: list[Task], task: list[Task], v_op: Array, v_r: Array, A: Array, lo: Array, hi: Array,
                 metric: Array | None = None, solver: str = DEFAULT_SOLVER, warm=(), coupled=None) -> HQPResult:
    """The order of chapter 8's guidelines as levels: (0) the robot's limits lo <= u <= hi;
    (1) ``safety``, the distance constraints to obstacles and social spaces; (2) ``task``, the
    task's own constraints (feature intervals); (3) the sharing (7.7) of :func:`blend_tasks`,
    v_r weighted by A (already scaled by the confidence P_g) and v_op by I - A. An empty
    level is skipped, so with nothing active the user's command is met within level 0.
    ``coupled``: the robot's level-0 rows (G, h) beside the box. Nothing here depends on the
    robot: the rows of every level are already in its command u."""
    levels = [lv for lv in (safety, task) if lv] + [blend_tasks(v_op, v_r, A, metric)]
    return solve_hqp(levels, lo, hi, solver, warm=warm, coupled=coupled)
