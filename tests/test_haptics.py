"""Tests for qpctl.haptics: joystick force feedback (4.8)-(4.9) and the passive form (4.10).

Physics checked here:

* no force when the task takes no control (share 0) or when the robot applies the user's own
  command (4.1.4: "when J^(+H) is null, no force is applied");
* the force never exceeds the cap (2.2 N, [NAS95]) and always pushes the stick along the
  correction the robot applies, u - v_op in stick units;
* (4.8)-(4.9) as printed: F = alpha_F J^(+H) J F_max with the sign table of (4.9);
* the spring joystick: with no force the stick sends the intended command; the passive form
  (4.10), fed the stick command and v_f, gives the same u as (4.7) fed the hand-only command
  (it cancels the force's own contribution); the active force moves the stick toward u.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from qpctl.sharing import projection_blend
from qpctl.controller import ControllerConfig, Observation, SharedController
from qpctl.features.corridor import CorridorFeatures
from qpctl.haptics import (
    ForceParams,
    SpringJoystick,
    force_feedback,
    force_feedback_printed,
    force_signs_printed,
)

EPS = np.finfo(float).eps

vel = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
vec2 = st.tuples(vel, vel).map(np.array)
unit = st.floats(0.0, 1.0, allow_nan=False)
scale = st.floats(0.1, 3.0)


def _size(lo, hi):
    # zero, or a physically sized value (no subnormal newtons)
    return st.one_of(st.just(0.0), st.floats(lo, hi))


@st.composite
def force_params(draw):
    return ForceParams(
        alpha_F=draw(_size(0.01, 2.0)),
        f_max=draw(_size(0.01, 10.0)),
        cap=draw(_size(0.01, 5.0)),
        u_scale=(draw(scale), draw(scale)),
    )


@st.composite
def joysticks(draw):
    return SpringJoystick(k_hand=draw(st.floats(1.0, 100.0)), k_stick=draw(st.floats(0.5, 50.0)),
                          u_scale=(draw(scale), draw(scale)))


# Jacobian entries of a physical size: 0, or at least 1e-6 in magnitude (a subnormal row such as
# [0, 2e-313] is inverted by the row pseudo-inverse into infinities, see qpctl/inverse.py RCOND)
mat_entry = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False, allow_subnormal=False).filter(
    lambda x: x == 0.0 or abs(x) >= 1e-6)
mat2 = st.tuples(mat_entry, mat_entry, mat_entry, mat_entry).map(lambda t: np.array(t).reshape(2, 2))
hs = st.tuples(unit, unit).map(np.array)
lams = st.floats(0.01, 2.0)


# -- force_feedback (corrected 4.8) --------------------------------------------------------------
@settings(deadline=None, max_examples=200)
@given(vec2, vec2, force_params())
def test_no_force_when_the_task_takes_no_control(u, v_op, params):
    assert np.array_equal(force_feedback(u, v_op, 0.0, params), np.zeros(2))


@settings(deadline=None, max_examples=200)
@given(vec2, unit, force_params())
def test_no_force_when_the_robot_applies_the_users_command(v_op, share, params):
    assert np.array_equal(force_feedback(v_op.copy(), v_op, share, params), np.zeros(2))


@settings(deadline=None, max_examples=300)
@given(vec2, vec2, unit, force_params())
def test_force_never_exceeds_the_cap(u, v_op, share, params):
    F = force_feedback(u, v_op, share, params)
    assert np.all(np.isfinite(F))
    assert np.linalg.norm(F) <= params.cap * (1 + 4 * EPS)
    # nor alpha_F f_max times the share of control the task takes (4.8)
    assert np.linalg.norm(F) <= params.alpha_F * params.f_max * share * (1 + 4 * EPS) + 1e-300


@settings(deadline=None, max_examples=300)
@given(vec2, vec2, unit, force_params())
def test_force_pushes_along_the_correction(u, v_op, share, params):
    F = force_feedback(u, v_op, share, params)
    correction = (u - v_op) / np.asarray(params.u_scale)  # in stick units
    if np.any(F != 0.0):
        assert float(F @ correction) > 0.0
        # and along it, not merely on its side: F is parallel to the correction
        a, b = F / np.linalg.norm(F), correction / np.linalg.norm(correction)
        assert abs(a[0] * b[1] - a[1] * b[0]) <= 1e-12


def test_force_saturates_at_the_cap_under_full_control():
    p = ForceParams()  # alpha_F f_max = 2.31 N > cap 2.2 N
    F = force_feedback(np.array([0.2, 0.5]), np.array([0.2, -0.5]), 1.0, p)
    assert np.linalg.norm(F) == pytest.approx(p.cap, rel=1e-12)
    assert F[0] == 0.0 and F[1] > 0.0  # more omega wanted: push the stick to the left


# -- (4.8)-(4.9) as printed ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "x_f, theta_m, signs",
    [
        (-0.5, 0.4, (-1.0, -1.0)),  # x_f <= x_f* and theta_m > theta_m*
        (-0.5, -0.4, (-1.0, 1.0)),  # x_f <= x_f* and theta_m <= theta_m*
        (0.5, 0.4, (1.0, -1.0)),  # x_f > x_f* and theta_m > theta_m*
        (0.5, -0.4, (1.0, 1.0)),  # x_f > x_f* and theta_m <= theta_m*
        (0.0, 0.4, (-1.0, -1.0)),  # x_f = x_f* belongs to the "<=" rows
        (0.5, 0.0, (1.0, 1.0)),  # theta_m = theta_m* belongs to the "<=" rows
        (0.0, 0.0, (-1.0, 1.0)),
    ],
)
def test_printed_sign_table_4_9(x_f, theta_m, signs):
    assert np.array_equal(force_signs_printed(x_f, theta_m), np.array(signs))
    f_max, alpha_F = 3.3, 0.7
    # full control (J^(+H) J = I): the force reaches alpha_F F_max
    F = force_feedback_printed(np.eye(2), x_f, theta_m, alpha_F, f_max)
    np.testing.assert_allclose(F, alpha_F * f_max * np.array(signs), rtol=0, atol=1e-15)
    # no control (J^(+H) null): no force
    assert np.array_equal(force_feedback_printed(np.zeros((2, 2)), x_f, theta_m, alpha_F, f_max), np.zeros(2))


def test_printed_sign_table_uses_theta_m_star():
    # theta_m* = -0.3: theta_m = -0.2 is above it, theta_m = -0.4 below
    assert force_signs_printed(0.5, -0.2, 0.0, -0.3)[1] == -1.0
    assert force_signs_printed(0.5, -0.4, 0.0, -0.3)[1] == 1.0
    F = force_feedback_printed(np.eye(2), 0.5, -0.2, 1.0, 1.0, theta_m_star=-0.3)
    assert np.array_equal(F, np.array([1.0, -1.0]))


@settings(deadline=None, max_examples=200)
@given(mat2, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), unit, st.floats(0.0, 10.0))
def test_printed_force_is_4_8(JpJ, x_f, theta_m, alpha_F, f_max):
    s = np.array([-1.0 if x_f <= 0.0 else 1.0, -1.0 if theta_m > 0.0 else 1.0])
    expected = alpha_F * JpJ @ (f_max * s)
    np.testing.assert_allclose(force_feedback_printed(JpJ, x_f, theta_m, alpha_F, f_max), expected,
                               rtol=0, atol=1e-12)


# -- the spring joystick and the passive form (4.10) ---------------------------------------------
@settings(deadline=None, max_examples=200)
@given(joysticks(), st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)))
def test_no_force_stick_sends_the_intended_command(js, frac):
    v = np.array(frac) * np.asarray(js.u_scale)  # anything the stick can send
    d = js.intended_for(v)
    v_stick, v_f = js.command(d, np.zeros(2))
    np.testing.assert_allclose(v_stick, v, rtol=1e-12, atol=1e-15)
    assert np.array_equal(v_f, np.zeros(2))


@settings(deadline=None, max_examples=200)
@given(joysticks(), st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)).map(np.array),
       st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)).map(np.array))
def test_stick_stays_in_its_range(js, intended, force):
    v_stick, _ = js.command(intended, force)
    assert np.all(np.abs(v_stick) <= np.asarray(js.u_scale) * (1 + 4 * EPS))


@settings(deadline=None, max_examples=300)
@given(joysticks(), mat2, st.tuples(vel, vel).map(np.array), hs, lams,
       st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)).map(np.array),
       st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)).map(np.array))
def test_passive_form_cancels_the_force(js, J, e, h, lam, intended, force):
    """(4.10) fed the stick command and v_f gives the u of (4.7) fed the hand-only command.

    Mathematically the two are identical (v_stick - v_f = v_hand); the only difference allowed is
    round-off: the subtraction v_stick - v_f (an ulp of the stick command), carried through
    P = I - J^(+H) J (spectral norm <= 1 for activations in [0, 1]), and the last ulp of u."""
    v_stick, v_f = js.command(intended, force)
    v_hand, _ = js.command(intended, np.zeros(2))
    passive = projection_blend(v_stick, J, e, h, lam, v_f=v_f)
    hand = projection_blend(v_hand, J, e, h, lam)
    tol = 8 * EPS * (np.abs(v_stick).max() + np.abs(v_f).max() + np.abs(hand.u).max() + np.abs(hand.v_r).max())
    np.testing.assert_allclose(passive.u, hand.u, rtol=0, atol=tol)
    np.testing.assert_array_equal(passive.JpJ, hand.JpJ)


def _active_case(js, J, e, h, lam, v_int, params):
    s = np.linalg.svd(J, compute_uv=False)
    assume(s[1] > 1e-2 * max(s[0], 1e-300))  # J_s of a real corridor is well conditioned
    d = js.intended_for(v_int)
    v_hand, _ = js.command(d, np.zeros(2))
    b = projection_blend(v_hand, J, e, h, lam)
    F = force_feedback(b.u, v_hand, float(np.linalg.norm(b.JpJ, 2)), params)
    v_stick, _ = js.command(d, F)
    return v_hand, b.u, F, v_stick


active_args = (mat2, st.tuples(vel, vel).map(np.array), hs, lams,
               st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)).map(np.array))


@settings(deadline=None, max_examples=200)
@given(*active_args)
def test_active_force_moves_the_stick_along_the_correction(J, e, h, lam, v_int):
    # the stick moves in the direction of the corrective command u - v_hand
    js, params = SpringJoystick(), ForceParams()
    v_hand, u, F, v_stick = _active_case(js, J, e, h, lam, v_int, params)
    if np.any(F != 0.0):
        assert float((v_stick - v_hand) @ (u - v_hand)) > 0.0


# Regression: at e08386d, force_feedback's size alpha_F f_max share (capped) did not shrink with
# the correction u - v_op, so a small correction pushed the stick past u (and the force flipped
# direction at full size as v_op crossed u). These tests failed there.
@settings(deadline=None, max_examples=300)
@given(*active_args)
# the smallest failing case: the task takes full control of omega (share 1, |F| = cap 2.2 N) for
# a correction of 0.031 rad/s; the stick moves 2.2 / 25 = 0.088 rad/s, to 0.057 rad/s past u
@example(J=np.diag([1.0, 2.0]), e=np.array([0.0, 0.25]), h=np.array([0.0, 1.0]), lam=0.25,
         v_int=np.zeros(2))
def test_active_force_brings_the_stick_closer_to_u(J, e, h, lam, v_int):
    js, params = SpringJoystick(), ForceParams()
    v_hand, u, F, v_stick = _active_case(js, J, e, h, lam, v_int, params)
    if np.any(F != 0.0):
        assert np.linalg.norm(v_stick - u) < np.linalg.norm(v_hand - u)


@settings(deadline=None, max_examples=200)
@given(joysticks(), *active_args)
def test_active_force_never_overshoots_a_matched_stick(js, J, e, h, lam, frac):
    # any spring stick, with the force sized for its stiffness and scaled to its axes
    params = ForceParams(stick_stiffness=js.k_hand + js.k_stick, u_scale=js.u_scale)
    v_int = frac * np.asarray(js.u_scale)  # inside the stick's range
    v_hand, u, F, v_stick = _active_case(js, J, e, h, lam, v_int, params)
    if np.any(F != 0.0):
        assert np.linalg.norm(v_stick - u) < np.linalg.norm(v_hand - u)
        # never past u along the correction, up to the rounding of the stick's arithmetic
        c = u - v_hand
        ulp = 16 * EPS * (1.0 + np.abs(v_stick).max() + np.abs(v_hand).max())
        assert float((v_stick - v_hand) @ c) <= float(c @ c) + ulp * np.linalg.norm(c)


def test_active_force_brings_the_stick_closer_to_u_large_correction():
    # a user driving into the wall (x_f = 0.6, h_xf = 0.5) with no correction of his own: the
    # force moves the stick toward the command the robot applies
    cfg = ControllerConfig()
    js = SpringJoystick()
    v_int = np.array([0.5, 0.3])
    F, u = _steady_command(cfg, v_int)
    v_stick, _ = js.command(js.intended_for(v_int), F)
    assert np.any(F != 0.0)
    assert np.linalg.norm(v_stick - u) < np.linalg.norm(v_int - u)


def _steady_command(cfg, v_int, ticks=80):
    ctrl = SharedController(cfg)
    f = CorridorFeatures(x_f=0.6, theta_m=-0.4)  # x_f outside its safe interval, theta_m inside
    for k in range(ticks):
        cmd = ctrl.step(Observation(t=k * cfg.dt, v_op=v_int, joystick_t=k * cfg.dt, corridor=f))
    assert not cmd.clamped  # settled: u is the blend's output
    return cmd.force, cmd.u


def test_active_force_brings_the_stick_closer_to_u_small_correction():
    """Reproduction through the controller: the user already turns away from the wall almost as
    much as the blend would. h_xf = 0.5, so the share is 0.5 and |F| = 0.7 * 3.3 * 0.5 = 1.155 N
    for a correction of only ~0.006 rad/s; the spring stick (k_hand 20, k_stick 5 N per unit
    deflection) then moved 1.155 / 25 = 0.046 rad/s, overshooting u by ~0.040 rad/s (e08386d)."""
    cfg = ControllerConfig()
    js = SpringJoystick()
    v_int = np.array([0.5, -0.12])
    F, u = _steady_command(cfg, v_int)
    v_stick, _ = js.command(js.intended_for(v_int), F)
    assert np.any(F != 0.0)
    assert np.linalg.norm(v_stick - u) < np.linalg.norm(v_int - u)
