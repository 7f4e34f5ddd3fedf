"""Parameters built in code refuse NaN as configs do at load: ``x <= 0`` lets NaN through,
so every dataclass check goes through qpctl.checks, whose tests are these."""

from dataclasses import replace

import numpy as np
import pytest

from perception.camera import PinholeCamera
from qpctl.sharing import DoorwayAssistParams
from qpctl.checks import non_negative, positive
from qpctl.controller import ControllerConfig, CorridorAssist, Interval
from qpctl.haptics import ForceParams
from qpctl.laws import CorridorLawGains, DoorwayLawParams, GroupOrbitParams, GroupStackParams, SocialConstraintParams
from qpctl.mpc import MPCParams
from qpctl.robots import Limits
from sim.humans import Walker

NAN = float("nan")


def test_nan_and_sign_are_refused_in_any_order():
    assert positive(1.0, 2.0) and not positive(1.0, NAN) and not positive(NAN, 1.0) and not positive(0.0)
    assert non_negative(0.0, [0.0, 1.0]) and not non_negative([1.0, NAN]) and not non_negative(-1e-300)
    assert positive(np.array([1.0, 2.0])) and not positive(np.array([1.0, np.nan]))


@pytest.mark.parametrize("build", [
    lambda: ControllerConfig(dt=NAN),
    lambda: ControllerConfig(wall_gamma=NAN),
    lambda: ControllerConfig(obstacle_memory=NAN),
    lambda: ControllerConfig(corridor_assist=replace(CorridorAssist(), interval_gain=NAN)),
    lambda: ControllerConfig(corridor_assist=replace(CorridorAssist(), metric=(1.0, NAN))),
    lambda: ForceParams(f_max=NAN),
    lambda: DoorwayLawParams(k=NAN),
    lambda: GroupStackParams(damping=NAN),
    lambda: GroupOrbitParams(v_back=NAN),
    lambda: SocialConstraintParams(gamma=NAN),
    lambda: MPCParams(d_safe=NAN),
    lambda: MPCParams(track=(NAN, 1.0)),
    lambda: DoorwayAssistParams(g=NAN),
    lambda: Walker(np.array([[0.0, 0.0], [1.0, 0.0]]), decel=NAN),
    lambda: PinholeCamera(width=640, height=480, fx=NAN, fy=500.0, cx=320.0, cy=240.0),
    lambda: Limits(np.array([NAN, -1.0]), np.array([1.0, 1.0]), np.array([0.5, 1.0])),
    lambda: Limits(np.array([-1.0, -1.0]), np.array([1.0, 1.0]), np.array([0.5, NAN])),
    lambda: CorridorLawGains(lam=NAN),
    lambda: Interval(-0.9, NAN, 0.3, 0.9),
])
def test_a_nan_parameter_built_in_code_is_refused(build):
    with pytest.raises(ValueError):
        build()
