"""The controller as parts: references and their age, P_g in one place, the mode registry, the
input checks of the pipeline. Each test named ``*_fix_*`` fails on the code before the parts."""

from __future__ import annotations

import numpy as np
import pytest

from qpctl.controller import TASK_MODES, ControllerConfig, Observation, SharedController
from qpctl.features.corridor import CorridorFeatures
from qpctl.features.doorpost import DoorpostFeature
from qpctl.modes import MODES
from qpctl.references import FromCallable, Reference, TimedPlan, TrackedPlan, trusted

DT = 0.05
ACTIVE = CorridorFeatures(x_f=0.6, theta_m=-0.1)  # x_f beyond its safe interval: the task is active
POST = (DoorpostFeature(phi_d=0.3, r=0.5, ident=1),)


def obs(t, v_op=(0.4, 0.1), **kw):
    kw.setdefault("joystick_t", t)
    return Observation(t=t, v_op=np.asarray(v_op, dtype=float), **kw)


def nav(mode="analytic", **kw):
    return SharedController(ControllerConfig(task="navigation", mode=mode), **kw)


# -- the registry --------------------------------------------------------------------------------
def test_every_task_mode_pair_is_a_registered_recipe_and_the_error_lists_the_modes():
    assert set(MODES) == {(t, m) for t, ms in TASK_MODES.items() for m in ms}
    assert all(MODES[k].describe().startswith(k[1]) for k in MODES)
    with pytest.raises(ValueError, match="its modes: none, autonomous, analytic, qp, qp_projection"):
        ControllerConfig(task="corridor_following", mode="qp_linear")


# -- references ----------------------------------------------------------------------------------
def test_a_reference_older_than_its_max_age_is_not_trusted():
    ref = Reference(np.array([0.5, 0.0]), t=1.0, source="planner", max_age=0.2)
    assert trusted(ref, 1.0) is None and trusted(ref, 1.2) is None
    assert trusted(ref, 1.21) == "stale_reference:planner"
    assert trusted(ref, 0.9) == "stale_reference:planner"  # stamped in the future
    assert trusted(Reference(np.array([np.nan, 0.0]), 1.0, source="x"), 1.0) == "non_finite_reference:x"


@pytest.mark.parametrize("mode", ["analytic", "qp_linear", "qp", "qp_mpc"])
def test_with_a_stale_reference_the_user_drives_alone_with_a_fault(mode):
    """A bare v_r stamped more than ``reference_max_age`` ago is not used: A = 0, the user's
    command (under the barriers in the QP forms), and the fault names the source."""
    fresh, stale = nav(mode), nav(mode)
    v_r = np.array([0.0, -0.8])
    for k in range(10):
        t = k * DT
        a = fresh.step(obs(t, v_r=v_r, danger_distance=0.1))
        b = stale.step(obs(t, v_r=v_r, v_r_t=t - 0.6, danger_distance=0.1))
    assert a.assist[1] == 1.0 and not a.faults
    assert np.array_equal(b.assist, np.zeros(2)) and b.faults == ("stale_reference:observation",)
    np.testing.assert_allclose(b.u, b.v_op, atol=1e-9)


def test_a_tracked_plan_goes_stale_one_slot_after_its_end():
    plan = TimedPlan(t0=0.0, dt=0.1, commands=np.array([[0.3, 0.2], [0.3, -0.2]]))
    ctrl = nav("autonomous", reference=TrackedPlan(plan))
    faults = [ctrl.step(obs(k * DT, danger_distance=1.0)).faults for k in range(7)]
    assert faults[:5] == [()] * 5 and faults[5:] == [("stale_reference:planner",)] * 2


def test_a_reference_source_that_raises_gives_a_fault_not_an_exception():
    ctrl = nav("qp", reference=FromCallable(lambda tick: 1 / 0, source="mine"))
    cmd = ctrl.step(obs(0.0, danger_distance=1.0))
    assert cmd.faults == ("reference_failed:ZeroDivisionError",)
    np.testing.assert_allclose(cmd.u, cmd.v_op)


def test_a_callable_reference_drives_the_controller():
    ctrl = nav("autonomous", reference=FromCallable(lambda tick: tick.v_op[::-1]))
    cmd = ctrl.step(obs(0.0, v_op=(0.0, 0.3), danger_distance=1.0))
    np.testing.assert_allclose(cmd.u_blend, cmd.v_op[::-1])  # the limited command, reversed


# -- P_g in one place ----------------------------------------------------------------------------
@pytest.mark.parametrize("task, mode, features", [
    ("corridor_following", "analytic", {"corridor": ACTIVE}),
    ("corridor_following", "qp_projection", {"corridor": ACTIVE}),
    ("doorway_passing", "analytic", {"doorposts": POST}),
    ("doorway_passing", "qp_doorway", {"doorposts": POST}),
    ("doorway_passing", "qp_mpc", {"doorposts": POST}),
])
def test_fix_p_g_reaches_every_mode_that_shares_with_a_reference(task, mode, features):
    """P_g = 0: the robot does not trust the goal, the user keeps control. Before the parts these
    five pairs ignored P_g (the assistance stayed that of P_g = 1)."""
    ctrl = SharedController(ControllerConfig(task=task, mode=mode))
    for k in range(5):
        cmd = ctrl.step(obs(k * DT, confidence=0.0, **features))
    assert np.array_equal(cmd.assist, np.zeros(2))
    np.testing.assert_allclose(cmd.u, cmd.v_op, atol=1e-9)


def test_fix_navigation_qp_without_a_reference_keeps_its_barriers():
    """No v_r: the user drives alone, but a person in the way still bounds the command (before,
    the qp mode returned the user's command unconstrained)."""
    person = np.array([[0.6, 0.0, 0.0, 0.0]])  # ahead of the front edge, inside the intimate zone
    ctrl = nav("qp")
    cmd = ctrl.step(obs(0.0, v_op=(0.05, 0.0), people=person))
    assert "no_robot_command" in cmd.faults
    assert cmd.u[0] < cmd.v_op[0] - 1e-6  # the barrier slows the approach


# -- input checks --------------------------------------------------------------------------------
def _moving(mode="analytic", task="corridor_following"):
    ctrl = SharedController(ControllerConfig(task=task, mode=mode))
    for k in range(10):
        ctrl.step(obs(k * DT, corridor=ACTIVE))
    return ctrl, 10 * DT


@pytest.mark.parametrize("t, fault", [(9 * DT, "time_stamp_repeated"), (5 * DT, "time_stamp_backward")])
def test_fix_a_time_stamp_that_repeats_or_goes_backward_gives_the_safe_command(t, fault):
    ctrl, _ = _moving()
    prev = ctrl.u_prev.copy()
    cmd = ctrl.step(obs(t, corridor=ACTIVE))
    assert cmd.faults == (fault,)
    np.testing.assert_allclose(cmd.u, ctrl.robot.limits.decelerate(prev, DT))
    assert ctrl.step(obs(10 * DT, corridor=ACTIVE)).faults == ()  # the next good stamp is trusted


def test_fix_a_joystick_sample_from_the_future_gives_the_safe_command():
    ctrl, t = _moving()
    assert ctrl.step(obs(t, joystick_t=t + 0.2, corridor=ACTIVE)).faults == ("joystick_from_future",)


@pytest.mark.parametrize("t", [None, "soon", np.array([0.0, 1.0])])
def test_fix_a_time_stamp_that_is_not_a_number_is_named(t):
    cmd = SharedController(ControllerConfig()).step(Observation(t=t, v_op=np.array([0.4, 0.0]), joystick_t=0.0))
    assert cmd.faults == ("bad_time_stamp",)


def test_fix_a_missing_user_command_is_named():
    cmd = SharedController(ControllerConfig()).step(Observation(t=0.0, v_op=None, joystick_t=0.0))
    assert cmd.faults == ("missing_user_command",)


@pytest.mark.parametrize("d", [-0.1, -np.inf, np.nan])
def test_fix_a_negative_or_nan_distance_to_danger_gives_the_safe_command(d):
    cmd = nav().step(obs(0.0, v_r=np.zeros(2), danger_distance=d))
    assert cmd.faults == ("bad_danger_distance",) and np.array_equal(cmd.u, np.zeros(2))


def test_fix_a_reference_without_its_distance_to_danger_gives_the_safe_command():
    """A reference (7.8) cannot weigh is an integration error: the safe command (a deceleration
    within the rate bounds), whichever source gave it (the observation here, a plugged-in one
    below), not the user's command."""
    ctrl = nav()
    moving = ctrl.step(obs(0.0, v_r=np.array([0.2, 0.0]), danger_distance=5.0))
    cmd = ctrl.step(obs(0.05, v_r=np.array([0.2, 0.0])))
    assert cmd.faults == ("missing_danger_distance",)
    du = ctrl.robot.limits.du_max * 0.05
    assert moving.u[0] > 0 and 0 <= cmd.u[0] < moving.u[0]  # it slows down ...
    assert np.all(np.abs(cmd.u - moving.u) <= du + 1e-12)  # ... within the rate bounds


def test_fix_a_joystick_stamp_that_is_not_a_number_is_named():
    for stamp in (None, "x", [0.0]):
        cmd = nav().step(obs(0.0, v_r=np.zeros(2), danger_distance=1.0, joystick_t=stamp))
        assert cmd.faults == ("bad_joystick_stamp",) and np.array_equal(cmd.u, np.zeros(2))


def test_phi_d_star_has_one_definition():
    from qpctl import laws
    from qpctl.features import doorpost

    assert laws.desired_bearing is doorpost.desired_bearing


def test_a_plan_sampled_on_its_slot_boundaries_is_never_stale():
    """2.1 // 0.1 is 20.0: a 20 Hz loop under a 10 Hz plan used to get the previous slot, a
    full dt old plus an ulp, and one tick in ten lost its reference."""
    plan = TimedPlan(t0=0.0, dt=0.1, commands=np.tile([0.3, 0.0], (200, 1)))
    for k in range(300):
        t = 0.05 * k
        assert trusted(plan.sample(t), t, 2) is None, t


def test_a_slot_sampled_a_rounding_error_before_its_start_is_not_stamped_in_the_future():
    """A receding planner's plans start every 0.3 s with slots of 0.3 / 3 s, sampled by a 20 Hz
    loop: t - t0 lands a rounding error below a slot's start, the tick belongs to that slot, and
    its start stamped as it was lay after t, which the controller refuses (one tick in five
    lost its reference in the Risk-RRT runs)."""
    future = 0
    for i in range(0, 1200, 6):  # a plan from the snapshot of tick i, sampled over 18 ticks
        plan = TimedPlan(t0=0.05 * i, dt=0.3 / 3, commands=np.tile([0.3, 0.0], (9, 1)))
        for k in range(i, i + 18):
            t = 0.05 * k
            ref = plan.sample(t)
            future += ref.t > t
            assert trusted(ref, t, 2) is None, (i, k)
    assert future == 0


@pytest.mark.parametrize("mode", ["autonomous", "analytic", "qp_linear", "qp"])
def test_a_reference_of_the_wrong_length_is_refused_by_name(mode):
    """A (1,) v_r broadcast over (v, omega): omega silently took v_r[0]."""
    ctrl = SharedController(ControllerConfig(task="navigation", mode=mode))
    cmd = ctrl.step(obs(0.0, v_r=np.array([0.3]), danger_distance=0.1))
    assert any(f.startswith("bad_reference_shape:") for f in cmd.faults), cmd.faults
    assert not any(f.startswith("internal_error") for f in cmd.faults)


@pytest.mark.parametrize("mode", ["analytic", "qp", "qp_mpc"])
def test_a_plugged_in_source_without_its_distance_is_a_named_fault(mode):
    ctrl = SharedController(ControllerConfig(task="navigation", mode=mode),
                            reference=FromCallable(lambda tick: np.array([0.3, 0.0])))
    cmd = ctrl.step(obs(0.0))
    assert "missing_danger_distance" in cmd.faults
    assert not any(f.startswith("internal_error") for f in cmd.faults)
