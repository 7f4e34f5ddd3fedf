"""Receding-horizon sharing (the ``qp_mpc`` mode of every task): the (7.7) target
t = (I - A) v_op + A v_r tracked over a horizon under linearised distance rows, one QP per tick
(:mod:`qpctl.mpc`). It keeps last tick's plan, the linearisation point of the next."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..faults import Unsafe
from ..mpc import RecedingHorizon, Surroundings
from .linear import linear_blend
from .result import Shared

Array = NDArray[np.float64]


class Receding:
    def __init__(self, config, robot) -> None:
        # the casadi model is built once, here, never in the loop
        self.mpc = RecedingHorizon(config.mpc, robot.limits, robot.footprint)
        self.plan: Array | None = None

    def __call__(self, tick, x0: Array, env: Surroundings, v_r: Array, A: Array, diag: dict) -> Shared:
        """A failed solve is unsafe (the safe command), and the next tick starts afresh."""
        result = self.mpc.solve(x0, linear_blend(tick.v_op, v_r, A), tick.u_prev, tick.dt, env, self.plan)
        if not result.ok:
            self.plan = None
            raise Unsafe(f"qp_mpc_{result.status}")
        self.plan = result.plan
        diag.update({"alpha_v": A[0], "alpha_omega": A[1], "mpc_rows": float(result.rows), "mpc_slack": result.slack,
                     "solve_us": result.solve_time * 1e6})
        # the stick feels the correction the plan applies, as in the other modes
        return Shared(result.u, A, float(np.max(A)), (), diag)
