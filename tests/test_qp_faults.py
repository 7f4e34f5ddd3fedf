"""A QP level no solver solves reaches the controller as the safe command and a fault that
names the level (the cascade used to return such a result marked optimal)."""

from __future__ import annotations

import numpy as np

import qpctl.hqp as hqp_module
from qpctl.controller import ControllerConfig, Observation, SharedController
from qpctl.features.corridor import CorridorFeatures


def _step(ctrl, t):
    # a chair near the right wall turning into it: the interval level must solve, then the user's
    return ctrl.step(Observation(t=t, v_op=np.array([0.4, -0.6]), joystick_t=t,
                                 corridor=CorridorFeatures(x_f=-0.7, theta_m=-0.5)))


def test_a_truncated_cascade_is_a_named_fault_and_the_safe_command(monkeypatch):
    ctrl = SharedController(ControllerConfig(task="corridor_following", mode="qp_interval"))
    first = _step(ctrl, 0.0)
    assert not any(f.startswith("qp_") for f in first.faults)
    assert first.diagnostics["residual_1"] < 1e-9  # the interval level is met as it comes: held, no call

    def refuse(P, q, G, h, solver, initvals):
        raise hqp_module.SolverError(f"{solver} refused on purpose")

    monkeypatch.setattr(hqp_module, "_solve", refuse)  # every solver refuses the user's level
    cmd = _step(ctrl, 0.05)
    assert "qp_truncated_level_2" in cmd.faults
    lim = ctrl.robot.limits
    np.testing.assert_allclose(cmd.u, lim.decelerate(first.u, 0.05), atol=1e-12)
