"""Tests for qpctl.controller.SharedController: one step() per tick.

What must hold (ARCHITECTURE.md "The QP form" and "Conventions"; thesis 4.1, 4.2, 7.2.3):

* level 0 is never left: every command lies in the velocity box intersected with the rate box
  around the previous command, is finite, and step() never raises, whatever the inputs;
* untrusted inputs (NaN, infinity, a stale joystick) give a recorded fault and a command that
  decelerates toward rest at the rate limit;
* a corridor that is no longer seen fades the task out over ``fade_time`` with a fault, without
  stopping the chair;
* the user is in full control when the features are in their safe intervals (4.1.3);
* navigation shares by (7.7) with A from (7.8)-(7.9), uniform or scaled by P_g (7.2.3).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpctl.controller import TASK_MODES, ControllerConfig, Observation, SharedController
from qpctl.features.corridor import CorridorFeatures
from qpctl.features.doorpost import DoorpostFeature
from qpctl.haptics import ForceParams

NAN, INF = float("nan"), float("inf")
ALPHA_V_MAX = (1.0 - math.exp(-1.0)) / 2.0  # (7.9) at alpha_omega = 1
TASK_MODE_PAIRS = [(task, mode) for task, modes in TASK_MODES.items() for mode in modes]
TOL = 1e-9


def level0_ok(ctrl: SharedController, u_prev: np.ndarray, u: np.ndarray, dt: float) -> None:
    lo, hi = ctrl.robot.limits.level0_box(u_prev, dt)
    assert np.all(np.isfinite(u)), u
    assert np.all(u >= lo - TOL) and np.all(u <= hi + TOL), (u, lo, hi, u_prev)


def obs(t: float, v_op, **kw) -> Observation:
    kw.setdefault("joystick_t", t)
    return Observation(t=t, v_op=np.asarray(v_op, dtype=float), **kw)


# -- strategies ----------------------------------------------------------------------------------
bad = st.sampled_from([NAN, INF, -INF, 1e300, -1e300, 1e6, -1e6, 1e-300])
scalar = st.one_of(st.floats(-3.0, 3.0, allow_nan=False), bad)
vec = st.tuples(scalar, scalar).map(np.array)
opt_vec = st.one_of(st.none(), vec)
huge = st.sampled_from([1e150, -1e150, 1e200, -1e308, 1e308, 1e20])

corridors = st.one_of(
    st.none(),
    st.just(CorridorFeatures.not_seen()),
    st.builds(
        CorridorFeatures,
        x_f=st.one_of(st.floats(-3.0, 3.0, allow_nan=False), huge, bad),
        theta_m=st.one_of(st.floats(-1.5, 1.5, allow_nan=False), bad),
        y_f=st.one_of(st.just(0.0), st.floats(-1.0, 1.0), bad),
        valid=st.booleans(),
        confidence=st.floats(0.0, 1.0),
    ),
)
doorposts = st.lists(
    st.builds(
        DoorpostFeature,
        phi_d=st.one_of(st.floats(-4.0, 4.0, allow_nan=False), bad),
        r=st.one_of(st.floats(-0.5, 5.0, allow_nan=False), st.sampled_from([0.0, 0.2, 0.21, 1e-12]), bad),
        valid=st.booleans(),
        confidence=st.floats(0.0, 1.0),
        ident=st.integers(0, 2),
    ),
    max_size=3,
).map(tuple)
danger = st.one_of(st.none(), st.floats(-1.0, 10.0, allow_nan=False), bad)
confidence = st.one_of(st.floats(-0.5, 1.5, allow_nan=False), bad)
# age of the joystick sample: fresh, stale (timeout 0.5 s), from the future, or not a number
ages = st.one_of(st.floats(0.0, 0.45), st.floats(0.5, 5.0), st.floats(-1.0, 0.0), st.just(NAN), st.just(INF))


@st.composite
def observations(draw):
    return dict(
        v_op=draw(vec),
        age=draw(ages),
        nan_t=draw(st.integers(0, 9)) == 0,  # the tick's own time stamp not a number
        corridor=draw(corridors),
        doorposts=draw(doorposts),
        v_f=draw(opt_vec),
        v_r=draw(opt_vec),
        danger_distance=draw(danger),
        confidence=draw(confidence),
    )


in_box_v = st.tuples(st.floats(-0.3, 1.0), st.floats(-1.0, 1.0)).map(np.array)


@st.composite
def configs(draw):
    task, mode = draw(st.sampled_from(TASK_MODE_PAIRS))
    return ControllerConfig(task=task, mode=mode, printed_laws=draw(st.booleans()))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # overflow on the huge inputs is expected
@settings(deadline=None, max_examples=400)
@given(
    configs(),
    st.one_of(st.none(), st.tuples(st.floats(-0.6, 1.4), st.floats(-1.5, 1.5)).map(np.array)),
    st.lists(st.tuples(in_box_v, corridors, doorposts), max_size=8),
    st.lists(observations(), min_size=1, max_size=20),
)
def test_level0_is_never_left(cfg, u0, warmup, steps):
    """Whatever the inputs, every Command.u lies in level0_box(u_prev, dt), finite, no raise.

    The control clock ticks regularly (period dt); a tick's stamp may be NaN (see also
    test_rate_limit_holds_after_a_nan_time_stamp)."""
    ctrl = SharedController(cfg)
    ctrl.reset(u0)  # a random previous command, possibly outside the velocity box
    u_prev = ctrl.u_prev.copy()
    dt = cfg.dt
    k = 0
    # a few trusted ticks first, so that the chair is moving when the bad inputs come
    for v, corridor, posts in warmup:
        t = k * dt
        cmd = ctrl.step(obs(t, v, corridor=corridor, doorposts=posts, v_r=v[::-1], danger_distance=1.0))
        level0_ok(ctrl, u_prev, cmd.u, dt)
        u_prev, k = cmd.u, k + 1
    for s in steps:
        t = k * dt
        cmd = ctrl.step(
            Observation(
                t=NAN if s["nan_t"] else t,
                v_op=s["v_op"],
                joystick_t=t - s["age"],
                corridor=s["corridor"],
                doorposts=s["doorposts"],
                v_f=s["v_f"],
                v_r=s["v_r"],
                danger_distance=s["danger_distance"],
                confidence=s["confidence"],
            )
        )
        level0_ok(ctrl, u_prev, cmd.u, dt)
        assert np.all(np.isfinite(cmd.force)) and np.all(np.isfinite(cmd.assist))
        assert np.linalg.norm(cmd.force) <= cfg.force.cap * (1 + 1e-12)
        # a failure of the controller's own code would also give a safe command: it must not
        assert not any(f.startswith("internal_error") for f in cmd.faults), cmd.faults
        u_prev, k = cmd.u, k + 1


# Regression: at e08386d, SharedController._tick left _t_prev at the last finite stamp after a tick
# stamped NaN, so the next tick took dt = two periods and its rate box was twice du_max * dt
# around the command sent at the NaN tick (u = (0.06, 0.2) against a box of +-(0.03, 0.1)).
@pytest.mark.parametrize("task, mode", [("corridor_following", "none"), ("navigation", "none")])
def test_rate_limit_holds_after_a_nan_time_stamp(task, mode):
    """Ticks at t = 0, (NaN), 0.10 s, one period (0.05 s) apart: the command after the NaN tick
    must move at most du_max * dt from the command sent at the NaN tick."""
    cfg = ControllerConfig(task=task, mode=mode)
    ctrl = SharedController(cfg)
    dt = cfg.dt
    u_prev = ctrl.step(obs(0.0, [0.0, 0.0])).u
    cmd = ctrl.step(Observation(t=NAN, v_op=np.zeros(2), joystick_t=dt))
    assert cmd.faults == ("non_finite_input",)
    level0_ok(ctrl, u_prev, cmd.u, dt)
    u_prev = cmd.u
    cmd = ctrl.step(obs(2 * dt, [1.0, 1.0]))
    level0_ok(ctrl, u_prev, cmd.u, dt)  # the bug gave u = (0.06, 0.2), box +-(0.03, 0.1)


# -- faults: untrusted inputs stop the chair at the rate limit -----------------------------------
def _fault_obs(kind: str, t: float, v_op: np.ndarray) -> Observation:
    if kind == "nan_v_op":
        return obs(t, [NAN, v_op[1]])
    if kind == "inf_v_op":
        return obs(t, [v_op[0], INF])
    if kind == "nan_t":
        return Observation(t=NAN, v_op=v_op, joystick_t=t)
    if kind == "stale":
        return obs(t, v_op, joystick_t=t - 0.6)  # older than the default 0.5 s timeout
    raise AssertionError(kind)


FAULTS = {"nan_v_op": "non_finite_input", "inf_v_op": "non_finite_input", "nan_t": "non_finite_input",
          "stale": "stale_joystick"}


def _safe_features():
    return CorridorFeatures(x_f=0.0, theta_m=-0.4)  # inside both default safe intervals


@pytest.mark.parametrize("kind", sorted(FAULTS))
@pytest.mark.parametrize("task, mode", TASK_MODE_PAIRS)
def test_untrusted_input_decelerates_at_the_rate_limit(kind, task, mode):
    cfg = ControllerConfig(task=task, mode=mode)
    ctrl = SharedController(cfg)
    # moving forward and turning right; |u0| / (du_max dt) = 26.7 and 6.5 ticks (not integers, so
    # that "at rest after ceil(...) ticks" does not hinge on the rounding of repeated steps)
    u0 = np.array([0.8, -0.65])
    ctrl.reset(u0)
    step = ctrl.robot.limits.du_max * cfg.dt
    n_max = np.ceil(np.abs(u0) / step).astype(int)  # ticks each component needs to reach 0
    u_prev = u0
    v_op = u0.copy()
    for k in range(int(n_max.max()) + 3):
        t = 10.0 + k * cfg.dt
        cmd = ctrl.step(_fault_obs(kind, t, v_op))
        assert FAULTS[kind] in cmd.faults
        level0_ok(ctrl, u_prev, cmd.u, cfg.dt)
        # toward rest, never past it, by exactly the rate bound until 0
        assert np.all(np.abs(cmd.u) <= np.abs(u_prev))
        assert np.all(cmd.u * u_prev >= 0.0)
        expected_drop = np.minimum(step, np.abs(u_prev))
        np.testing.assert_allclose(np.abs(u_prev) - np.abs(cmd.u), expected_drop, rtol=0, atol=1e-12)
        for i in range(2):
            if k + 1 >= n_max[i]:
                assert cmd.u[i] == 0.0, (k, i, cmd.u)
        # no force on the stick for an untrusted command
        assert np.array_equal(cmd.force, np.zeros(2))
        u_prev = cmd.u
    assert np.array_equal(u_prev, np.zeros(2))


@pytest.mark.parametrize("kind", sorted(FAULTS))
def test_untrusted_input_after_real_driving(kind):
    """The same from a moving state reached by driving (not by reset)."""
    cfg = ControllerConfig()
    ctrl = SharedController(cfg)
    v_op = np.array([0.62, 0.33])
    f = _safe_features()
    for k in range(40):
        cmd = ctrl.step(obs(k * cfg.dt, v_op, corridor=f))
    np.testing.assert_array_equal(cmd.u, v_op)
    u_prev = cmd.u
    step = ctrl.robot.limits.du_max * cfg.dt
    n = int(np.ceil(np.max(np.abs(u_prev) / step)))
    for j in range(n):
        cmd = ctrl.step(_fault_obs(kind, (40 + j) * cfg.dt, v_op))
        assert cmd.faults == (FAULTS[kind],)
        np.testing.assert_allclose(np.abs(u_prev) - np.abs(cmd.u), np.minimum(step, np.abs(u_prev)),
                                   rtol=0, atol=1e-12)
        u_prev = cmd.u
    assert np.array_equal(u_prev, np.zeros(2))


def test_fresh_joystick_is_trusted():
    cfg = ControllerConfig(mode="none")
    ctrl = SharedController(cfg)
    cmd = ctrl.step(obs(10.0, [0.02, 0.05], joystick_t=10.0 - 0.4))  # younger than the timeout
    assert "stale_joystick" not in cmd.faults
    np.testing.assert_array_equal(cmd.u, [0.02, 0.05])


def test_controller_recovers_after_a_fault():
    cfg = ControllerConfig(mode="none")
    ctrl = SharedController(cfg)
    ctrl.step(obs(0.0, [NAN, 0.0]))
    cmd = ctrl.step(obs(cfg.dt, [0.01, 0.0]))
    assert cmd.faults == ()
    np.testing.assert_array_equal(cmd.u, [0.01, 0.0])


# -- a corridor that is not seen fades its task out ----------------------------------------------
LOST = {
    "not_seen": lambda: CorridorFeatures.not_seen(),
    "none": lambda: None,
    "nan_values": lambda: CorridorFeatures(x_f=NAN, theta_m=-0.4),
}
ACTIVE = CorridorFeatures(x_f=0.6, theta_m=-0.7)  # both outside their default safe intervals


@pytest.mark.parametrize("lost", sorted(LOST))
def test_lost_corridor_fades_the_assisted_task(lost):
    cfg = ControllerConfig(task="corridor_following", mode="analytic")
    ctrl = SharedController(cfg)
    v_op = np.array([0.5, 0.0])
    for k in range(40):
        cmd = ctrl.step(obs(k * cfg.dt, v_op, corridor=ACTIVE))
    h0 = np.array([cmd.diagnostics["h_xf"], cmd.diagnostics["h_theta_m"]])
    assert np.all(h0 > 0.1), h0  # the last seen features activate both rows
    n_fade = int(round(cfg.fade_time / cfg.dt))
    prev = h0
    u_prev = cmd.u
    zero_at = None
    for j in range(1, n_fade + 20):
        cmd = ctrl.step(obs((39 + j) * cfg.dt, v_op, corridor=LOST[lost]()))
        assert "corridor_features_lost" in cmd.faults
        assert "stale_joystick" not in cmd.faults and "non_finite_input" not in cmd.faults
        level0_ok(ctrl, u_prev, cmd.u, cfg.dt)
        h = np.array([cmd.diagnostics.get("h_xf", 0.0), cmd.diagnostics.get("h_theta_m", 0.0)])
        assert np.all(h <= prev + 1e-15), (j, h, prev)  # monotone fade
        if j * cfg.dt < cfg.fade_time - cfg.dt / 2:
            assert np.all(h > 0.0), (j, h)  # not switched off at once
        if zero_at is None and np.all(h == 0.0):
            zero_at = j
        # the chair is not stopped: it keeps going forward and speeds up toward the user's v
        assert cmd.u[0] > 0.0
        assert cmd.u[0] >= u_prev[0] - 1e-12
        prev, u_prev = h, cmd.u
    assert zero_at is not None and zero_at <= n_fade + 1, zero_at
    # faded out: the user's command passes unchanged
    np.testing.assert_array_equal(cmd.u, v_op)
    np.testing.assert_array_equal(cmd.u, cmd.v_op)


@pytest.mark.parametrize("lost", sorted(LOST))
def test_lost_corridor_fades_the_autonomous_turn(lost):
    cfg = ControllerConfig(task="corridor_following", mode="autonomous")
    ctrl = SharedController(cfg)
    seen = CorridorFeatures(x_f=0.2, theta_m=-0.6)  # omega_r = -0.37 rad/s
    for k in range(40):
        cmd = ctrl.step(obs(k * cfg.dt, [0.0, 0.0], corridor=seen))
    assert cmd.u[0] == cfg.v_star
    omega0 = cmd.u[1]
    assert 0.05 < abs(omega0) < 1.0 and not cmd.clamped
    n_fade = int(round(cfg.fade_time / cfg.dt))
    prev = abs(omega0)
    zero_at = None
    for j in range(1, n_fade + 5):
        cmd = ctrl.step(obs((39 + j) * cfg.dt, [0.0, 0.0], corridor=LOST[lost]()))
        assert "corridor_features_lost" in cmd.faults
        assert cmd.u[0] == cfg.v_star  # v stays v*
        assert abs(cmd.u[1]) <= prev + 1e-15 and cmd.u[1] * omega0 >= 0.0
        if j * cfg.dt < cfg.fade_time - cfg.dt / 2:
            assert abs(cmd.u[1]) > 0.0, j
        if zero_at is None and cmd.u[1] == 0.0:
            zero_at = j
        prev = abs(cmd.u[1])
    assert zero_at is not None and zero_at <= n_fade + 1, zero_at


def test_corridor_task_fades_back_in():
    cfg = ControllerConfig()
    ctrl = SharedController(cfg)
    v_op = np.array([0.5, 0.0])
    for k in range(40):
        ctrl.step(obs(k * cfg.dt, v_op, corridor=CorridorFeatures.not_seen()))
    h = []
    for j in range(12):
        cmd = ctrl.step(obs((40 + j) * cfg.dt, v_op, corridor=ACTIVE))
        assert cmd.faults == ()
        h.append(cmd.diagnostics["h_xf"])
    assert np.all(np.diff(h) >= 0.0) and h[0] < h[-1]


# -- the user in full control when safe (4.1.3) --------------------------------------------------
def _sim_config() -> ControllerConfig:
    from sim.config import CONFIGS, load_scenario
    from sim.runner import prepare

    scn, base = load_scenario(CONFIGS / "scenarios" / "assisted_corridor_drift.yaml")
    return prepare(scn, base).controller


SIM_CONFIG = _sim_config()


@st.composite
def safe_features(draw, cfg: ControllerConfig):
    a = cfg.corridor_assist
    fx = draw(st.floats(0.01, 0.99))
    ft = draw(st.floats(0.01, 0.99))
    x_f = a.x_f.lower_safe + fx * (a.x_f.upper_safe - a.x_f.lower_safe)
    theta_m = a.theta_m.lower_safe + ft * (a.theta_m.upper_safe - a.theta_m.lower_safe)
    return CorridorFeatures(x_f=x_f, theta_m=theta_m)


@st.composite
def safe_drive(draw, fast: bool):
    cfg = draw(st.sampled_from([ControllerConfig(), SIM_CONFIG]))
    n = draw(st.integers(1, 40))
    lim = SharedController(cfg).robot.limits
    step = lim.du_max * cfg.dt
    raw = []
    v = np.zeros(2)
    for _ in range(n):
        if fast:  # anything, in or out of the box, at any rate
            v = np.array([draw(st.floats(-3.0, 3.0)), draw(st.floats(-3.0, 3.0))])
        else:  # inside the box, changing by less than the rate bound per tick
            d = np.array([draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0))]) * 0.99 * step
            v = np.clip(v + d, lim.u_min, lim.u_max)
        raw.append(v)
    feats = [draw(safe_features(cfg)) for _ in range(n)]
    return cfg, raw, feats


@settings(deadline=None, max_examples=80)
@given(safe_drive(fast=False))
def test_user_in_full_control_when_safe(case):
    cfg, raw, feats = case
    ctrl = SharedController(cfg)
    for k, (v, f) in enumerate(zip(raw, feats)):
        cmd = ctrl.step(obs(k * cfg.dt, v, corridor=f))
        assert cmd.faults == ()
        assert np.array_equal(cmd.v_op, v)  # the raw command passes the user limiter untouched
        assert np.array_equal(cmd.u, cmd.v_op)  # and the blend leaves it untouched
        assert not cmd.clamped
        assert np.array_equal(cmd.assist, np.zeros(2))
        assert np.array_equal(cmd.force, np.zeros(2))  # no correction, no force
        assert cmd.diagnostics["h_xf"] == 0.0 and cmd.diagnostics["h_theta_m"] == 0.0


@settings(deadline=None, max_examples=60)
@given(safe_drive(fast=True))
def test_user_in_full_control_when_safe_any_command(case):
    cfg, raw, feats = case
    ctrl = SharedController(cfg)
    u_prev = ctrl.u_prev
    for k, (v, f) in enumerate(zip(raw, feats)):
        cmd = ctrl.step(obs(k * cfg.dt, v, corridor=f))
        level0_ok(ctrl, u_prev, cmd.u, cfg.dt)
        assert np.array_equal(cmd.u, cmd.v_op)
        u_prev = cmd.u


# -- navigation (7.7)-(7.9), 7.2.3 --------------------------------------------------------------
def _nav(mode: str = "analytic", **kw) -> tuple[ControllerConfig, SharedController]:
    cfg = ControllerConfig(task="navigation", mode=mode, **kw)
    return cfg, SharedController(cfg)


nav_v = st.tuples(st.floats(-0.3, 1.0), st.floats(-1.0, 1.0)).map(np.array)


@settings(deadline=None, max_examples=100)
@given(st.lists(st.tuples(nav_v, nav_v, st.floats(3.0 + 1e-9, 1e6)), min_size=1, max_size=15),
       st.sampled_from(["analytic", "analytic_uniform"]))
def test_navigation_no_danger_user_in_control(ticks, mode):
    cfg, ctrl = _nav(mode)
    for k, (v_op, v_r, d) in enumerate(ticks):
        cmd = ctrl.step(obs(k * cfg.dt, v_op, v_r=v_r, danger_distance=d))
        assert np.array_equal(cmd.assist, np.zeros(2))
        assert np.array_equal(cmd.u_blend, cmd.v_op)
        assert np.array_equal(cmd.u, cmd.v_op)  # the (limited) user command


@settings(deadline=None, max_examples=100)
@given(nav_v, nav_v, st.floats(0.0, 0.5 - 1e-9))
def test_navigation_close_danger_assists_7_9(v_op, v_r, d):
    cfg, ctrl = _nav()
    cmd = ctrl.step(obs(0.0, v_op, v_r=v_r, danger_distance=d))
    a_v, a_w = cmd.assist
    assert a_w == 1.0
    assert a_v == pytest.approx(ALPHA_V_MAX, abs=1e-15)
    assert cmd.diagnostics["alpha_omega"] == 1.0
    # (7.7) with the user's command as the blend receives it
    A = np.diag(cmd.assist)
    np.testing.assert_allclose(cmd.u_blend, (np.eye(2) - A) @ cmd.v_op + A @ v_r, rtol=0, atol=1e-12)
    assert cmd.u_blend[1] == pytest.approx(v_r[1], abs=1e-15)  # the robot has the rotation


@settings(deadline=None, max_examples=150)
@given(nav_v, nav_v, st.floats(0.0, 5.0))
def test_navigation_uniform_mode(v_op, v_r, d):
    cfg, ctrl = _nav("analytic_uniform")
    cmd = ctrl.step(obs(0.0, v_op, v_r=v_r, danger_distance=d))
    assert cmd.assist[0] == cmd.assist[1]
    assert 0.0 <= cmd.assist[1] <= 1.0
    A = np.diag(cmd.assist)
    np.testing.assert_allclose(cmd.u_blend, (np.eye(2) - A) @ cmd.v_op + A @ v_r, rtol=0, atol=1e-12)


@settings(deadline=None, max_examples=150)
@given(nav_v, nav_v, st.floats(0.0, 5.0), st.floats(0.0, 1.0), st.sampled_from(["analytic", "analytic_uniform"]))
def test_navigation_confidence_scales_A(v_op, v_r, d, p_g, mode):
    _, full = _nav(mode)
    cfg, scaled = _nav(mode)
    c1 = full.step(obs(0.0, v_op, v_r=v_r, danger_distance=d, confidence=1.0))
    c2 = scaled.step(obs(0.0, v_op, v_r=v_r, danger_distance=d, confidence=p_g))
    np.testing.assert_allclose(c2.assist, p_g * c1.assist, rtol=0, atol=1e-15)
    # v = (I - P_g A) v_op + P_g A v_r
    PA = p_g * np.diag(c1.assist)
    np.testing.assert_allclose(c2.u_blend, (np.eye(2) - PA) @ c2.v_op + PA @ v_r, rtol=0, atol=1e-12)


def test_navigation_zero_confidence_leaves_the_user_in_control():
    cfg, ctrl = _nav()
    cmd = ctrl.step(obs(0.0, [0.02, 0.05], v_r=np.array([0.0, -0.05]), danger_distance=0.1, confidence=0.0))
    assert np.array_equal(cmd.assist, np.zeros(2))
    np.testing.assert_array_equal(cmd.u, [0.02, 0.05])


def test_navigation_assistance_grows_as_danger_nears():
    cfg, _ = _nav()
    prev = np.zeros(2)
    for d in np.linspace(4.0, 0.0, 41):
        ctrl = SharedController(cfg)
        a = ctrl.step(obs(0.0, [0.0, 0.0], v_r=np.zeros(2), danger_distance=float(d))).assist
        assert np.all(a >= prev - 1e-15)
        prev = a
    assert prev[1] == 1.0


def test_navigation_without_robot_command_records_a_fault():
    cfg, ctrl = _nav()
    cmd = ctrl.step(obs(0.0, [0.02, 0.05]))
    assert "no_robot_command" in cmd.faults
    np.testing.assert_array_equal(cmd.u, [0.02, 0.05])  # the chair is not stopped


def test_config_rejects_a_mode_of_another_task():
    with pytest.raises(ValueError):
        ControllerConfig(task="corridor_following", mode="analytic_uniform")
    with pytest.raises(ValueError):
        ControllerConfig(task="no_such_task")
    with pytest.raises(ValueError):
        replace(ControllerConfig(), dt=0.0)


@pytest.mark.parametrize("mode", ["analytic", "qp_interval", "qp", "qp_mpc"])
def test_force_is_reported_along_the_applied_correction(mode):
    # under assistance the reported force is non-zero, capped, and along u - v_op
    cfg = ControllerConfig(mode=mode, force=ForceParams())
    ctrl = SharedController(cfg)
    for k in range(40):
        cmd = ctrl.step(obs(k * cfg.dt, [0.5, 0.3], corridor=ACTIVE))
    assert np.any(cmd.force != 0.0)
    assert np.linalg.norm(cmd.force) <= cfg.force.cap * (1 + 1e-12)
    assert float(cmd.force @ (cmd.u - cmd.v_op)) > 0.0


def test_after_a_fault_while_moving_a_zero_command_brings_no_acceleration():
    """The user's limited command restarts from the safe command: once the joystick is fresh
    again and asks for 0, the chair must not speed up toward the user's old command."""
    cfg = ControllerConfig(mode="none")
    ctrl = SharedController(cfg)
    t = 0.0
    for _ in range(40):
        ctrl.step(Observation(t=t, v_op=np.array([0.8, 0.0]), joystick_t=t))
        t += cfg.dt
    for _ in range(40):  # stale joystick: the chair decelerates to rest
        ctrl.step(Observation(t=t, v_op=np.array([0.8, 0.0]), joystick_t=0.0))
        t += cfg.dt
    prev = ctrl.u_prev.copy()
    for _ in range(20):
        cmd = ctrl.step(Observation(t=t, v_op=np.zeros(2), joystick_t=t))
        assert np.all(np.abs(cmd.u) <= np.abs(prev) + 1e-12)
        prev = cmd.u
        t += cfg.dt


@pytest.mark.parametrize("t", [None, "soon", np.array([0.0, 1.0])])
def test_a_time_stamp_that_is_not_a_number_gives_the_safe_command(t):
    ctrl = SharedController(ControllerConfig())
    cmd = ctrl.step(Observation(t=t, v_op=np.array([0.4, 0.0]), joystick_t=0.0))  # type: ignore[arg-type]
    assert cmd.faults and np.all(np.isfinite(cmd.u))


@pytest.mark.parametrize("people", [np.array([[1.0, 0.0], [5.0, 5.0]]), np.array([[1.0, 0.0, np.nan, 0.0]])])
def test_people_that_are_not_rows_of_position_and_velocity_give_the_safe_command(people):
    """(n, 2) rows would be read as phantom people, NaN as anything at all."""
    ctrl = SharedController(ControllerConfig(task="navigation", mode="qp"))
    cmd = ctrl.step(Observation(t=0.0, v_op=np.array([0.4, 0.0]), joystick_t=0.0, v_r=np.array([0.4, 0.0]),
                                danger_distance=1.0, people=people))
    assert cmd.faults and cmd.faults[-1] in ("bad_people_input", "non_finite_input")


@pytest.mark.parametrize("obstacles", [np.array([[1.0, 0.0, 0.5]]), np.array([[1.0, np.nan]]), np.array([np.inf, 0.0])])
def test_obstacles_that_are_not_rows_of_finite_points_give_the_safe_command(obstacles):
    ctrl = SharedController(ControllerConfig(task="group_joining", mode="qp"))
    cmd = ctrl.step(Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, obstacles=obstacles))
    assert cmd.faults and cmd.faults[-1] in ("bad_obstacles_input", "non_finite_input")
    assert np.array_equal(cmd.u, np.zeros(2))


# -- group joining in qp mode: whatever the laser returns, level 0 holds -------------------------
points = st.lists(st.tuples(st.one_of(st.floats(-3.0, 3.0), bad), st.one_of(st.floats(-3.0, 3.0), bad)),
                  max_size=40).map(lambda p: np.array(p, dtype=float).reshape(-1, 2))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # overflow on the huge inputs is expected
@settings(deadline=None, max_examples=150)
@given(start=st.tuples(st.floats(14.0, 26.0), st.floats(-6.0, 6.0), st.floats(-np.pi, np.pi)),
       law=st.sampled_from(["orbit", "stack"]),
       scans=st.lists(st.tuples(points, st.booleans()), min_size=1, max_size=25))
def test_group_qp_stays_in_level0_whatever_the_laser_returns(start, law, scans):
    """The group QP with obstacle rows from arbitrary returns (points inside the footprint, on
    the axle, far away, not a number), the memory carried in between: every command lies in
    level 0 and is finite, and the controller's own code never fails."""
    from qpctl.features.group import group_features
    from qpctl.fformation import fformation, meeting_point

    cfg = ControllerConfig(task="group_joining", mode="qp")
    cfg = replace(cfg, group=replace(cfg.group, law=law))
    ctrl = SharedController(cfg)
    formation = fformation([[19.5, 0.0, np.pi / 2], [20.5, 0.0, np.pi / 2]])
    pose, u_prev = np.array(start), np.zeros(2)
    for k, (returns, finite_only) in enumerate(scans):
        t = k * cfg.dt
        meeting = meeting_point(formation, robot_pose=pose, clearance=0.9, mount=cfg.group.laser)
        group = group_features(pose, cfg.group.laser, formation, meeting)
        scan = returns[np.isfinite(returns).all(axis=1)] if finite_only else returns
        cmd = ctrl.step(obs(t, np.zeros(2), group=group, obstacles=scan))
        level0_ok(ctrl, u_prev, cmd.u, cfg.dt)
        assert not any(f.startswith("internal_error") for f in cmd.faults), cmd.faults
        if finite_only and np.all(np.abs(scan) < 1e6):
            assert "non_finite_input" not in cmd.faults
        pose = ctrl.robot.integrate(pose, cmd.u, cfg.dt)
        u_prev = cmd.u
