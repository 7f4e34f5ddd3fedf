"""The QP recasts against their analytic blends: equivalences away from the bounds, full user
control when nothing is active, and continuity measured along smooth state paths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qpctl.sharing import doorway_blend, linear_blend, projection_blend
from qpctl.sharing import qp_doorway, qp_interval, qp_linear, qp_projection
from qpctl.controller import CorridorAssist
from qpctl.features.corridor import CorridorFeatures, corridor_jacobian, desired_theta_m
from qpctl.frames import Mount

N = 2000
WIDE = (np.array([-50.0, -50.0]), np.array([50.0, 50.0]))
PHYSICAL = 5.0  # |u| beyond this would meet any wheelchair's velocity bounds (v <= 1 m/s)
vel = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.tuples(vel, vel).map(np.array)
unit = st.floats(0.0, 1.0)
MOUNT = Mount(l=0.4, w=0.32, h=0.8, theta=0.0)


@settings(deadline=None, max_examples=N)
@given(v_op=vec, v_r=vec, A=st.tuples(unit, unit).map(np.array))
def test_qp_linear_equals_7_7_with_no_bound_active(v_op, v_r, A):
    r = qp_linear(v_op, v_r, A, *WIDE)
    assert r.ok
    assert np.max(np.abs(r.u - linear_blend(v_op, v_r, A))) <= 1e-7


@settings(deadline=None, max_examples=N)
@given(v_op=vec, omega_r=vel, alpha=unit)
def test_qp_doorway_equals_4_13_with_no_bound_active(v_op, omega_r, alpha):
    r = qp_doorway(v_op, omega_r, alpha, *WIDE)
    assert np.max(np.abs(r.u - doorway_blend(v_op, omega_r, alpha))) <= 1e-7


features = st.tuples(st.floats(-0.9, 0.9), st.floats(-0.7, 0.1)).map(lambda t: CorridorFeatures(*t))
binary = st.tuples(st.sampled_from([0.0, 1.0]), st.sampled_from([0.0, 1.0])).map(np.array)
metrics = st.sampled_from([np.array([1.0, 1.0]), np.array([10.0, 1.0])])


@settings(deadline=None, max_examples=N)
@given(f=features, v_op=vec, h=st.tuples(unit, unit).map(np.array), lam=st.floats(0.1, 2.0), metric=metrics)
def test_qp_projection_equals_4_7_with_the_continuous_inverse_too(f, v_op, h, lam, metric):
    """Mixing the subsets' commands as (4.4) mixes their inverses gives (4.7) for any h."""
    J = corridor_jacobian(f, MOUNT)
    e = np.array([f.x_f, f.theta_m - desired_theta_m(MOUNT)])
    analytic = projection_blend(v_op, J, e, h, lam, metric=metric).u
    assume(np.linalg.svd(J, compute_uv=False)[-1] > 1e-4)  # away from the singular x_f = 0, theta_m = 0
    for hb in ([0, 0], [0, 1], [1, 0], [1, 1]):  # no bound active for any subset's command
        assume(np.all(np.abs(projection_blend(v_op, J, e, np.array(hb, float), lam, metric=metric).u) < PHYSICAL))
    assert np.max(np.abs(qp_projection(v_op, J, e, h, lam, *WIDE, metric=metric).u - analytic)) <= 1e-7


@settings(deadline=None, max_examples=N)
@given(f=features, v_op=vec, h=binary, lam=st.floats(0.1, 2.0), metric=metrics)
def test_qp_projection_equals_4_7_with_binary_activations(f, v_op, h, lam, metric):
    J = corridor_jacobian(f, MOUNT)
    e = np.array([f.x_f, f.theta_m - desired_theta_m(MOUNT)])
    analytic = projection_blend(v_op, J, e, h, lam, metric=metric).u
    assume(np.all(np.abs(analytic) < PHYSICAL))  # no bound of a wheelchair would be active
    r = qp_projection(v_op, J, e, h, lam, *WIDE, metric=metric)
    assert r.ok
    assert np.max(np.abs(r.u - analytic)) <= 1e-7


@settings(deadline=None, max_examples=N)
@given(v_op=vec, f=features, lo=st.tuples(st.floats(-1, 0), st.floats(-1, 0)), span=st.tuples(st.floats(0.01, 1), st.floats(0.01, 1)))
def test_with_every_task_inactive_the_user_has_full_control(v_op, f, lo, span):
    """h = 0 in qp_projection, a feature interval that contains everything in qp_interval and
    A = 0 in qp_linear: u is v_op clipped to level 0."""
    lo = np.array(lo)
    hi = lo + np.array(span)
    J = corridor_jacobian(f, MOUNT)
    expected = np.clip(v_op, lo, hi)
    assert qp_projection(v_op, J, np.array([0.3, 0.2]), np.zeros(2), 0.3, lo, hi).u == pytest.approx(expected, abs=1e-7)
    far = np.array([1e4, 1e4])
    assert qp_interval(v_op, J, f.as_array(), -far, far, 0.3, lo, hi).u == pytest.approx(expected, abs=1e-7)
    assert qp_linear(v_op, np.array([0.5, 0.5]), np.zeros(2), lo, hi).u == pytest.approx(expected, abs=1e-7)


@settings(deadline=None, max_examples=N)
@given(f=features, v_op=vec, lam=st.floats(0.1, 2.0))
def test_qp_interval_keeps_each_feature_rate_inside_its_bound(f, v_op, lam):
    """lambda (s- - s) <= J u <= lambda (s+ - s) whenever level 0 allows it."""
    a = CorridorAssist()
    J = corridor_jacobian(f, MOUNT)
    s = f.as_array()
    lower = np.array([a.x_f.lower_safe, a.theta_m.lower_safe])
    upper = np.array([a.x_f.upper_safe, a.theta_m.upper_safe])
    lower, upper = np.minimum(lower, s), np.maximum(upper, s)
    r = qp_interval(v_op, J, s, lower, upper, lam, *WIDE)
    rate = J @ r.u
    assert np.all(rate >= lam * (lower - s) - 1e-8) and np.all(rate <= lam * (upper - s) + 1e-8)


def smooth_path(rng: np.random.Generator, n: int = 1500, dt: float = 0.01):
    """Features sweeping in and out of their safe intervals, and a moving user command."""
    t = np.arange(n) * dt
    w = rng.uniform(0.3, 1.5, 4)
    p = rng.uniform(0, 2 * np.pi, 4)
    x_f = 0.7 * np.sin(w[0] * t + p[0])
    theta_m = -0.37 + 0.3 * np.sin(w[1] * t + p[1])
    v_op = np.stack([0.4 + 0.2 * np.sin(w[2] * t + p[2]), 0.5 * np.sin(w[3] * t + p[3])], 1)
    return np.stack([x_f, theta_m], 1), v_op


def lipschitz(commands: np.ndarray, states: np.ndarray) -> float:
    du = np.linalg.norm(np.diff(commands, axis=0), axis=1)
    dz = np.linalg.norm(np.diff(states, axis=0), axis=1)
    return float(np.max(du / dz))


def path_lipschitz(metric, interval_gain: float | None = None, seeds=range(4)):
    """L of the analytic blend and of each QP mode along the same smooth paths."""
    a = CorridorAssist()
    gain = a.interval_gain if interval_gain is None else interval_gain
    tm_star = desired_theta_m(MOUNT)
    worst = {"analytic": 0.0, "qp_projection": 0.0, "qp_interval": 0.0}
    for seed in seeds:
        s_path, v_path = smooth_path(np.random.default_rng(seed))
        out = {k: [] for k in worst}
        for s, v_op in zip(s_path, v_path):
            f = CorridorFeatures(*s)
            J = corridor_jacobian(f, MOUNT)
            e = np.array([s[0], s[1] - tm_star])
            h = np.array([a.x_f.activation(s[0]), a.theta_m.activation(s[1])])
            out["analytic"].append(projection_blend(v_op, J, e, h, a.lam, metric=metric).u)
            out["qp_projection"].append(qp_projection(v_op, J, e, h, a.lam, *WIDE, metric=metric).u)
            lower = np.minimum([a.x_f.lower_safe, a.theta_m.lower_safe], s)
            upper = np.maximum([a.x_f.upper_safe, a.theta_m.upper_safe], s)
            out["qp_interval"].append(qp_interval(v_op, J, s, lower, upper, gain, *WIDE, metric=metric).u)
        states = np.hstack([s_path, v_path])
        for k in worst:
            worst[k] = max(worst[k], lipschitz(np.array(out[k]), states))
    return worst


METRIC = np.array([10.0, 1.0])  # the default of configs/controllers/default.yaml


def test_qp_projection_is_as_continuous_as_the_continuous_inverse():
    """Along smooth paths that cross the activation thresholds the command changes by at most L
    times the state change; qp_projection's L is at most twice the analytic blend's."""
    worst = path_lipschitz(METRIC)
    print("Lipschitz constants along the paths:", worst)
    assert worst["qp_projection"] <= 2 * worst["analytic"]


def test_qp_interval_is_as_continuous_as_the_continuous_inverse():
    worst = path_lipschitz(METRIC)
    assert worst["qp_interval"] <= 2 * worst["analytic"]


def test_qp_interval_with_the_servo_gain_loses_continuity():
    """Why the intervals have their own gain: with lambda = 0.3 the x_f row binds in the middle
    of its interval (allowed rate 0.3 (0.3 - x_f)), where J is nearly singular, and its vertex
    with the theta_m row moves more than twice as fast as the analytic blend's command."""
    a = CorridorAssist()
    worst = path_lipschitz(METRIC, interval_gain=a.lam)
    assert worst["qp_interval"] > 2 * worst["analytic"]


def test_qp_forms_are_deterministic():
    f = CorridorFeatures(0.5, -0.1)
    J = corridor_jacobian(f, MOUNT)
    args = (np.array([0.4, -0.3]), J, np.array([0.5, 0.28]), np.array([0.4, 0.9]), 0.3, *WIDE)
    assert np.array_equal(qp_projection(*args).u, qp_projection(*args).u)


@settings(deadline=None, max_examples=N)
@given(f=features, v_op=vec, h=binary, lo=st.tuples(st.floats(-0.5, 0.0), st.floats(-0.5, 0.0)),
       span=st.tuples(st.floats(0.01, 0.5), st.floats(0.01, 0.5)))
def test_qp_projection_is_the_two_level_hierarchy_when_bounds_bind(f, v_op, h, lo, span):
    """With a tight box the unconstrained shortcut does not apply: the result is the strict
    hierarchy (features, then user) solved in level 0."""
    from qpctl.hqp import solve_hqp
    from qpctl.task import equality, track

    lo = np.array(lo)
    hi = lo + np.array(span)
    J = corridor_jacobian(f, MOUNT)
    e = np.array([f.x_f, f.theta_m - desired_theta_m(MOUNT)])
    rows = h > 0
    levels = ([[equality("features", J[rows], -0.3 * e[rows])]] if rows.any() else []) + [[track("user", v_op, METRIC)]]
    ref = solve_hqp(levels, lo, hi)
    r = qp_projection(v_op, J, e, h, 0.3, lo, hi, metric=METRIC)
    assert np.all(r.u >= lo - 1e-9) and np.all(r.u <= hi + 1e-9)
    assert r.u == pytest.approx(ref.u, abs=1e-7)


def test_qp_linear_takes_a_scalar_assistance_for_every_component():
    """A scalar A (or metric) stands for every component, as linear_blend reads it."""
    v_op, v_r = np.array([0.5, 0.2]), np.array([0.1, -0.3])
    for A in (0.4, 0.0, 1.0):
        r = qp_linear(v_op, v_r, A, -np.ones(2), np.ones(2))
        assert r.ok and np.allclose(r.u, linear_blend(v_op, v_r, A), atol=1e-9)
