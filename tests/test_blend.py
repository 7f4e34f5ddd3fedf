"""Tests for the analytic blends of qpctl.sharing: the thesis's analytic blends.

* (7.7) linear sharing u = (I - A) v_op + A v_r, with A from the distance to danger (7.8)-(7.9),
  the uniform variant (alpha_v = alpha_omega) and the confidence-scaled P_g A of 7.2.3;
* (4.13) the doorway blend and its assistance factor alpha = alpha_I alpha_L (4.14)-(4.16),
  including the hold of alpha_L once r <= m;
* (4.7) the projection blend at its two extremes: h = 0 leaves the user in full control, h = 1
  with an invertible J_s gives the task full control, u = -lambda J_s^-1 e.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qpctl.sharing import (
    DoorwayAssistParams,
    danger_assistance,
    doorway_alpha,
    doorway_blend,
    linear_blend,
    projection_blend,
)
from qpctl.inverse import continuous_pinv

ALPHA_V_MAX = (1.0 - math.exp(-1.0)) / 2.0  # (7.9) at alpha_omega = 1

vel = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
vec2 = st.tuples(vel, vel).map(np.array)
unit = st.floats(0.0, 1.0, allow_nan=False)
diag2 = st.tuples(unit, unit).map(np.array)
dist = st.floats(-10.0, 50.0, allow_nan=False, allow_infinity=False)


@st.composite
def danger_limits(draw):
    d_min = draw(st.floats(0.0, 5.0))
    d_max = d_min + draw(st.floats(0.05, 10.0))
    return d_min, d_max


# -- (7.7) ---------------------------------------------------------------------------------------
@settings(deadline=None, max_examples=200)
@given(vec2, vec2, diag2)
def test_linear_blend_is_7_7(v_op, v_r, a):
    A = np.diag(a)
    expected = (np.eye(2) - A) @ v_op + A @ v_r
    np.testing.assert_allclose(linear_blend(v_op, v_r, a), expected, rtol=0, atol=1e-12)


@settings(deadline=None, max_examples=100)
@given(vec2, vec2)
def test_linear_blend_extremes_are_exact(v_op, v_r):
    # A = 0: the user alone; A = I: the robot alone (no round-off allowed: 1 * x + 0 * y = x)
    assert np.array_equal(linear_blend(v_op, v_r, np.zeros(2)), v_op)
    assert np.array_equal(linear_blend(v_op, v_r, np.ones(2)), v_r)


@settings(deadline=None, max_examples=100)
@given(vec2, vec2, diag2)
def test_linear_blend_lies_between_user_and_robot(v_op, v_r, a):
    # each component is a convex combination of the user's and the robot's component
    u = linear_blend(v_op, v_r, a)
    lo, hi = np.minimum(v_op, v_r), np.maximum(v_op, v_r)
    assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12)


@settings(deadline=None, max_examples=200)
@given(danger_limits(), dist, st.booleans())
def test_danger_assistance_range(limits, d, uniform):
    d_min, d_max = limits
    a_v, a_w = danger_assistance(d, d_min, d_max, uniform)
    assert 0.0 <= a_w <= 1.0
    if uniform:
        assert a_v == a_w
    else:
        # (7.9): the robot never takes more than (1 - e^-1)/2 of the translation
        assert 0.0 <= a_v <= ALPHA_V_MAX + 1e-15
        assert a_v == pytest.approx((1.0 - math.exp(-a_w)) / 2.0, abs=1e-15)


@settings(deadline=None, max_examples=200)
@given(danger_limits(), dist, dist, st.booleans())
def test_danger_assistance_non_increasing_in_distance(limits, d1, d2, uniform):
    d_min, d_max = limits
    near, far = min(d1, d2), max(d1, d2)
    a_near = danger_assistance(near, d_min, d_max, uniform)
    a_far = danger_assistance(far, d_min, d_max, uniform)
    assert np.all(a_far <= a_near + 1e-15)


@settings(deadline=None, max_examples=100)
@given(danger_limits(), st.floats(0.0, 100.0))
def test_danger_assistance_ends(limits, beyond):
    d_min, d_max = limits
    # (7.8): no assistance beyond d_max, full rotational assistance below d_min
    assert np.array_equal(danger_assistance(d_max + beyond + 1e-9, d_min, d_max), np.zeros(2))
    a_v, a_w = danger_assistance(d_min - beyond - 1e-9, d_min, d_max)
    assert a_w == 1.0
    assert a_v == pytest.approx(ALPHA_V_MAX, abs=1e-15)
    # and continuous at both ends (the printed (7.8) jumps from 1 to 0 at d_max)
    assert np.array_equal(danger_assistance(d_max, d_min, d_max), np.zeros(2))
    assert danger_assistance(d_min, d_min, d_max)[1] == 1.0


@settings(deadline=None, max_examples=50)
@given(danger_limits())
def test_danger_assistance_monotone_across_the_ramp(limits):
    d_min, d_max = limits
    ds = np.linspace(d_min - 1.0, d_max + 1.0, 400)
    a = np.array([danger_assistance(d, d_min, d_max) for d in ds])
    assert np.all(np.diff(a[:, 0]) <= 1e-15) and np.all(np.diff(a[:, 1]) <= 1e-15)
    # strictly falling inside the ramp: the assistance really depends on the distance there
    inside = (ds > d_min) & (ds < d_max)
    assert np.all(np.diff(a[inside, 1]) < 0)


@settings(deadline=None, max_examples=200)
@given(danger_limits(), dist, unit, st.booleans())
def test_confidence_scales_assistance(limits, d, p_g, uniform):
    # 7.2.3: v = (I - P_g A) v_op + P_g A v_r
    d_min, d_max = limits
    full = danger_assistance(d, d_min, d_max, uniform, 1.0)
    scaled = danger_assistance(d, d_min, d_max, uniform, p_g)
    np.testing.assert_allclose(scaled, p_g * full, rtol=0, atol=1e-15)


def test_zero_confidence_gives_no_assistance():
    assert np.array_equal(danger_assistance(0.0, 0.5, 3.0, confidence=0.0), np.zeros(2))


# -- (4.13)-(4.16) -------------------------------------------------------------------------------
@settings(deadline=None, max_examples=200)
@given(vec2, vel, unit)
def test_doorway_blend_is_4_13(v_op, omega_r, alpha):
    v, omega = doorway_blend(v_op, omega_r, alpha)
    assert v == pytest.approx(math.exp(-alpha) * v_op[0], abs=1e-14)
    assert omega == pytest.approx((1.0 - alpha) * v_op[1] + alpha * omega_r, abs=1e-14)


@settings(deadline=None, max_examples=100)
@given(vec2, vel)
def test_doorway_blend_extremes(v_op, omega_r):
    # alpha = 0: the user keeps full control; alpha = 1: omega is the robot's, v is slowed by 1/e
    assert np.array_equal(doorway_blend(v_op, omega_r, 0.0), v_op)
    v, omega = doorway_blend(v_op, omega_r, 1.0)
    assert omega == omega_r
    assert v == pytest.approx(v_op[0] / math.e, abs=1e-15)
    # (4.13a) only ever restricts the user's speed, never reverses it
    assert abs(v) <= abs(v_op[0]) and v * v_op[0] >= 0


@st.composite
def doorway_params(draw):
    r_u = draw(st.floats(0.01, 1.0))
    r_s = r_u + draw(st.floats(0.05, 2.0))
    g = draw(st.floats(0.0, 10.0))
    return DoorwayAssistParams(r_s=r_s, r_u=r_u, g=g)


def alpha_i_thesis(r: float, p: DoorwayAssistParams) -> float:
    """(4.15), with the middle interval read as r_u <= r <= r_s."""
    if r > p.r_s:
        return 0.0
    if r < p.r_u:
        return 1.0
    return (1.0 - math.cos(math.pi * (r - p.r_s) / (p.r_u - p.r_s))) / 2.0


@settings(deadline=None, max_examples=300)
@given(doorway_params(), st.floats(0.0, 5.0), st.floats(-4.0, 4.0))
def test_doorway_alpha_is_4_14_to_4_16(p, r, error):
    alpha, a_i, a_l = doorway_alpha(r, error, None, p)
    assert a_i == pytest.approx(alpha_i_thesis(r, p), abs=1e-12)
    assert a_l == pytest.approx(1.0 - math.exp(-p.g * abs(error)), abs=1e-12)
    assert alpha == pytest.approx(a_i * a_l, abs=1e-15)  # (4.14)
    assert 0.0 <= alpha <= 1.0 and 0.0 <= a_i <= 1.0 and 0.0 <= a_l < 1.0 + 1e-15


@settings(deadline=None, max_examples=200)
@given(doorway_params(), st.floats(0.0, 5.0), st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), unit)
def test_doorway_alpha_hold(p, r, error, other_error, hold):
    # (4.16) second branch: once r <= m, alpha_L keeps the value it had at r = m, whatever the
    # feature error does afterwards
    a1, i1, l1 = doorway_alpha(r, error, hold, p)
    a2, i2, l2 = doorway_alpha(r, other_error, hold, p)
    assert l1 == l2 == hold
    assert a1 == a2 == pytest.approx(i1 * hold, abs=1e-15)
    assert i1 == i2 == pytest.approx(alpha_i_thesis(r, p), abs=1e-12)


@settings(deadline=None, max_examples=100)
@given(doorway_params(), st.floats(-4.0, 4.0))
def test_doorway_alpha_far_and_near(p, error):
    # no confidence in the user's intention far from the doorpost: no assistance at all
    assert doorway_alpha(p.r_s + 0.01, error, None, p)[0] == 0.0
    # full confidence close to it: alpha is the required assistance alone
    alpha, a_i, a_l = doorway_alpha(p.r_u / 2, error, None, p)
    assert a_i == 1.0 and alpha == a_l


def test_doorway_alpha_zero_error_needs_no_assistance():
    p = DoorwayAssistParams()
    assert doorway_alpha(0.05, 0.0, None, p)[0] == 0.0


# -- (4.7) ---------------------------------------------------------------------------------------
# Jacobian entries of a physical size: 0, or at least 1e-6 in magnitude (a subnormal row such as
# [0, 2e-313] is inverted by the row pseudo-inverse into infinities, see qpctl/inverse.py RCOND)
mat_entry = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False, allow_subnormal=False).filter(
    lambda x: x == 0.0 or abs(x) >= 1e-6)
mat2 = st.tuples(mat_entry, mat_entry, mat_entry, mat_entry).map(lambda t: np.array(t).reshape(2, 2))
lams = st.floats(0.01, 5.0)


@settings(deadline=None, max_examples=200)
@given(vec2, mat2, vec2, lams, st.booleans())
def test_projection_h0_leaves_the_user_in_full_control(v_op, J, e, lam, plain):
    b = projection_blend(v_op, J, e, np.zeros(2), lam, plain=plain)
    assert np.array_equal(b.u, v_op)
    assert np.array_equal(b.JpJ, np.zeros((2, 2)))
    assert np.all(b.v_r == 0.0)


@settings(deadline=None, max_examples=100)
@given(vec2, vec2, mat2, vec2, lams)
def test_projection_h0_passive_form_subtracts_v_f(v_op, v_f, J, e, lam):
    # (4.10) with no task active: u = v_op - v_f
    b = projection_blend(v_op, J, e, np.zeros(2), lam, v_f=v_f)
    assert np.array_equal(b.u, v_op - v_f)


@settings(deadline=None, max_examples=200)
@given(vec2, mat2, vec2, lams, st.booleans())
def test_projection_h1_gives_the_task_full_control(v_op, J, e, lam, plain):
    s = np.linalg.svd(J, compute_uv=False)
    assume(s[1] > 1e-2 * max(s[0], 1e-300) and s[1] > 1e-3)  # invertible, reasonably conditioned
    b = projection_blend(v_op, J, e, np.ones(2), lam, plain=plain)
    expected = -lam * np.linalg.solve(J, e)
    cond = s[0] / s[1]
    tol = 1e-12 * cond * (1.0 + np.linalg.norm(expected) + np.linalg.norm(v_op))
    np.testing.assert_allclose(b.u, expected, rtol=0, atol=tol)
    np.testing.assert_allclose(b.JpJ, np.eye(2), rtol=0, atol=1e-12 * cond)
    # the user's command plays no part: P = I - J^-1 J = 0
    other = projection_blend(-v_op + 1.0, J, e, np.ones(2), lam, plain=plain)
    np.testing.assert_allclose(other.u, b.u, rtol=0, atol=tol)


@settings(deadline=None, max_examples=100)
@given(vec2, mat2, vec2, lams, diag2)
def test_projection_is_4_7(v_op, J, e, lam, h):
    # (4.7): u = (I - J^(+H) J) v_op - lambda J^(+H) e, with the continuous inverse (4.4)
    Jp = continuous_pinv(J, h)
    b = projection_blend(v_op, J, e, h, lam)
    expected = (np.eye(2) - Jp @ J) @ v_op - lam * Jp @ e
    np.testing.assert_allclose(b.u, expected, rtol=0, atol=1e-10 * (1 + np.abs(expected).max()))
