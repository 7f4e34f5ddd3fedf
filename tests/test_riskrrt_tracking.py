"""planners.riskrrt.tracking: the Kanayama et al. 1991 law converges onto closed-form references
(a straight line, a circle) from offset starts, the printed law diverges backwards where the
corrected one does not, and no command ever leaves the velocity box or the rate bound."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.riskrrt.tracking import KanayamaGains, KanayamaTracker, kanayama, reference_at
from qpctl.frames import wrap_angle
from qpctl.references import TimedPlan, trusted
from qpctl.robots import Unicycle

DT = 0.05  # the control period
ROBOT = Unicycle()
LIM = ROBOT.limits


def line(v: float, duration: float, dt: float = 0.1) -> TimedPlan:
    """x = v t, y = 0, theta = 0 from the origin."""
    t = dt * np.arange(int(round(duration / dt)) + 1)
    poses = np.column_stack([v * t, np.zeros_like(t), np.zeros_like(t)])
    return TimedPlan(0.0, dt, np.tile([v, 0.0], (t.size - 1, 1)), poses=poses)


def circle(radius: float, v: float, duration: float, dt: float = 0.1) -> TimedPlan:
    """Counter-clockwise from the origin heading +x: (R sin wt, R (1 - cos wt), wt), w = v / R."""
    w = v / radius
    t = dt * np.arange(int(round(duration / dt)) + 1)
    poses = np.column_stack([radius * np.sin(w * t), radius * (1 - np.cos(w * t)), wrap_angle(w * t)])
    return TimedPlan(0.0, dt, np.tile([v, w], (t.size - 1, 1)), poses=poses)


def closed_form_line(v, t):
    return np.array([v * t, 0.0, 0.0])


def closed_form_circle(radius, v, t):
    w = v / radius
    return np.array([radius * math.sin(w * t), radius * (1 - math.cos(w * t)), w * t])


def track(plan: TimedPlan, start, duration: float, printed: bool = False):
    """Simulate the unicycle under the tracker; return the poses and the commands per tick."""
    tracker = KanayamaTracker(plan, LIM, KanayamaGains(), printed)
    pose, u_prev = np.asarray(start, dtype=float), np.zeros(2)
    poses, commands = [pose], []
    for k in range(int(round(duration / DT))):
        u, _ = tracker.command(pose, k * DT, u_prev, DT)
        pose = ROBOT.integrate(pose, u, DT)
        poses.append(pose)
        commands.append(u)
        u_prev = u
    return np.array(poses), np.array(commands)


def assert_within_bounds(commands):
    assert np.all(commands >= LIM.u_min - 1e-12) and np.all(commands <= LIM.u_max + 1e-12)
    steps = np.abs(np.diff(np.vstack([np.zeros(2), commands]), axis=0))
    assert np.all(steps <= LIM.du_max * DT + 1e-12)


def pose_error(pose, ref):
    return math.hypot(pose[0] - ref[0], pose[1] - ref[1]), abs(math.remainder(pose[2] - ref[2], 2 * math.pi))


@pytest.mark.parametrize("start", [(0.0, -0.5, 0.3), (-0.4, 0.6, -0.5), (0.3, 0.0, 0.8)])
def test_converges_onto_a_straight_line_from_an_offset_start(start):
    v, duration = 0.6, 25.0
    poses, commands = track(line(v, duration + 1.0), start, duration)
    assert_within_bounds(commands)
    dist, dth = pose_error(poses[-1], closed_form_line(v, duration))
    assert dist < 0.01 and dth < 0.01, (dist, dth)
    # and it stays converged: the last 5 s hold the line within the same 1 cm
    tail = [pose_error(p, closed_form_line(v, k * DT))[0] for k, p in enumerate(poses) if k * DT >= duration - 5.0]
    assert max(tail) < 0.02


@pytest.mark.parametrize("start", [(0.0, -0.4, 0.0), (0.5, 0.3, 0.6)])
def test_converges_onto_a_circle_from_an_offset_start(start):
    radius, v, duration = 2.0, 0.5, 30.0
    poses, commands = track(circle(radius, v, duration + 1.0), start, duration)
    assert_within_bounds(commands)
    dist, dth = pose_error(poses[-1], closed_form_circle(radius, v, duration))
    assert dist < 0.01 and dth < 0.01, (dist, dth)


def test_the_printed_law_diverges_backwards_and_the_corrected_one_converges():
    """v_r < 0: the damping v_r k_theta of the printed law is negative (module docstring)."""
    v, duration, start = -0.25, 25.0, (0.0, 0.15, 0.1)
    plan = line(v, duration + 1.0)
    corrected, c_cmd = track(plan, start, duration)
    printed, p_cmd = track(plan, start, duration, printed=True)
    assert_within_bounds(c_cmd)
    assert_within_bounds(p_cmd)
    assert pose_error(corrected[-1], closed_form_line(v, duration))[0] < 0.01
    lateral = np.abs(printed[:, 1])
    assert lateral.max() > 4 * lateral[0]  # the printed law moves away from the line


def test_on_the_reference_the_law_returns_the_reference_velocity():
    u = kanayama((1.0, 2.0, 0.4), (1.0, 2.0, 0.4), (0.7, -0.2), KanayamaGains())
    np.testing.assert_allclose(u, [0.7, -0.2], atol=1e-15)


def test_the_reference_pose_is_the_plans_exact_arc_between_slots():
    plan = circle(2.0, 0.5, 5.0)
    for t in np.linspace(0.0, 4.95, 37):
        pose, u, stamp = reference_at(plan, t)
        np.testing.assert_allclose(pose[:2], closed_form_circle(2.0, 0.5, t)[:2], atol=1e-12)
        assert stamp <= t < stamp + plan.dt + 1e-12 and u[0] == 0.5


class _Tick:
    def __init__(self, t, state, u_prev):
        self.t, self.dt, self.state, self.u_prev = t, DT, state, u_prev


def test_as_a_reference_source_it_ages_out_past_the_plan_and_needs_a_pose():
    plan = line(0.5, 1.0)
    tracker = KanayamaTracker(plan)
    fresh = tracker(_Tick(0.55, np.zeros(3), np.zeros(2)))
    assert trusted(fresh, 0.55, 2) is None and fresh.source == "planner_tracked"
    late = tracker(_Tick(1.3, np.zeros(3), np.zeros(2)))
    assert trusted(late, 1.3, 2) == "stale_reference:planner_tracked"
    assert tracker(_Tick(0.5, None, np.zeros(2))) is None
    assert KanayamaTracker()(_Tick(0.5, np.zeros(3), np.zeros(2))) is None


@settings(max_examples=200)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), th=st.floats(-4, 4), v0=st.floats(-0.3, 1.0), w0=st.floats(-1, 1),
       vr=st.floats(-0.3, 1.0), wr=st.floats(-1, 1), t=st.floats(0, 3))
def test_commands_never_leave_the_velocity_box_nor_the_rate_bound(x, y, th, v0, w0, vr, wr, t):
    plan = line(0.6, 3.0)
    plan = TimedPlan(plan.t0, plan.dt, np.tile([vr, wr], (len(plan.commands), 1)), poses=plan.poses)
    u, _ = KanayamaTracker(plan).command((x, y, th), t, (v0, w0), DT)
    assert np.all(np.isfinite(u))
    assert np.all(u >= LIM.u_min - 1e-12) and np.all(u <= LIM.u_max + 1e-12)
    assert np.all(np.abs(u - (v0, w0)) <= LIM.du_max * DT + 1e-12)


def test_a_blend_that_sends_a_third_of_the_reference_does_not_throttle_it():
    """The user's stick at rest and the blend's weight A_v = (1 - e^-1) / 2 of (7.9) on v: the
    command sent is A_v v_r. Bounded around the command sent, v_r could never exceed
    A_v v_r + dv dt, and the chair would creep at A_v dv dt / (1 - A_v) (0.014 m/s) whatever the
    plan; bounded around its own last output, v_r reaches the plan's 0.5 m/s within its rate bound
    (0.5 / (dv dt) ticks) and the chair moves at A_v times it."""
    a_v = (1 - math.exp(-1.0)) / 2
    creep = a_v * LIM.du_max[0] * DT / (1 - a_v)
    assert creep == pytest.approx(0.0139, abs=1e-4)
    tracker = KanayamaTracker(line(0.5, 20.0), LIM)
    pose, sent, refs = np.zeros(3), np.zeros(2), []
    for k in range(60):  # 3 s
        u_r, _ = tracker.command(pose, k * DT, sent, DT)
        refs.append(u_r)
        sent = np.array([a_v * u_r[0], u_r[1]])  # (7.7): (1 - A) v_op + A v_r with v_op = 0
        pose = ROBOT.integrate(pose, sent, DT)
    refs = np.array(refs)
    steps = np.abs(np.diff(np.vstack([np.zeros(2), refs]), axis=0))
    assert np.all(steps <= LIM.du_max * DT + 1e-12)  # the reference keeps its own rate bound
    k_full = int(math.ceil(0.5 / (LIM.du_max[0] * DT)))
    assert refs[k_full, 0] >= 0.5 - 1e-9
    assert sent[0] > 10 * creep


def test_after_a_tick_without_a_plan_the_bound_is_around_the_command_sent_again():
    tracker = KanayamaTracker(line(0.5, 20.0), LIM)
    u, _ = tracker.command(np.zeros(3), 0.0, (0.0, 0.0), DT)
    assert u[0] == pytest.approx(LIM.du_max[0] * DT)
    plan, tracker.plan = tracker.plan, None
    assert tracker.command(np.zeros(3), DT, u, DT) is None
    tracker.plan = plan
    u, _ = tracker.command(np.zeros(3), 2 * DT, (0.3, 0.0), DT)  # the chair drives at 0.3 m/s by then
    assert u[0] == pytest.approx(0.3 + LIM.du_max[0] * DT)
