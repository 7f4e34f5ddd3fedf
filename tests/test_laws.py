"""Servo laws (3.14) and (3.30): structure, singular cases, corrections."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpctl.features.corridor import CorridorFeatures, desired_theta_m
from qpctl.features.doorpost import DoorpostFeature
from qpctl.frames import Mount
from qpctl.laws import (
    CorridorLawGains,
    DoorwayLawParams,
    corridor_following,
    corridor_following_printed,
    desired_vanishing_point,
    doorway_passing,
    doorway_passing_printed,
    to_axle_point,
)

IDEAL = Mount(l=0.0, w=0.0, h=0.5, theta=0.0)
OFFSET = Mount(l=0.5, w=0.5, h=0.5, theta=0.0)
finite = st.floats(-1e6, 1e6, allow_nan=False)


@pytest.mark.parametrize("theta_m", [-0.9, -0.3, 0.2, 0.55, 1.0])
def test_printed_corridor_law_has_a_line_of_equilibria(theta_m):
    """With l = 0 the theta_m row of J_omega vanishes at x_f = 0: any theta_m is at rest."""
    assert corridor_following_printed(CorridorFeatures(0.0, theta_m), IDEAL, 0.2, 1.0) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("theta_m", [-0.9, -0.3, 0.2, 0.55, 1.0])
def test_corrected_corridor_law_turns_toward_the_centre_line_off_it(theta_m):
    """At x_f = 0 the corrected law rests only at theta_m*; a camera right of the line
    (theta_m > theta_m*) turns left (omega > 0), one left of it turns right."""
    w = corridor_following(CorridorFeatures(0.0, theta_m), IDEAL, 0.2, 0.0)
    assert np.sign(w) == np.sign(theta_m)
    assert corridor_following(CorridorFeatures(0.0, 0.0), IDEAL, 0.2, 0.0) == 0.0


def test_desired_vanishing_point_is_bounded_and_its_slope_is_exact():
    g = CorridorLawGains()
    for tm in np.linspace(-1.5, 1.5, 31):
        x, slope = desired_vanishing_point(tm, 0.1, g)
        assert abs(x) < g.x_f_max
        eps = 1e-6
        fd = (desired_vanishing_point(tm + eps, 0.1, g)[0] - desired_vanishing_point(tm - eps, 0.1, g)[0]) / (2 * eps)
        assert slope == pytest.approx(fd, rel=1e-6, abs=1e-9)


@settings(deadline=None, max_examples=300)
@given(x_f=finite, theta_m=st.floats(-1.5, 1.5), v=st.floats(0, 1))
def test_corridor_laws_stay_finite_even_for_a_vanishing_point_far_out(x_f, theta_m, v):
    """x_f -> infinity (the chair perpendicular to the corridor) is a singular case of (3.14)."""
    f = CorridorFeatures(x_f, theta_m)
    for mount in (IDEAL, OFFSET):
        assert np.isfinite(corridor_following_printed(f, mount, v, 1.0, desired_theta_m(mount)))
        assert np.isfinite(corridor_following(f, mount, v, desired_theta_m(mount)))


def test_printed_doorway_law_gives_the_thesis_circle_radius_when_l_is_zero():
    """On the circular branch at phi_d = theta + pi/2, (3.29)-(3.30) give omega = -v/(r - w)."""
    mount = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88)
    f = DoorpostFeature(phi_d=mount.theta + np.pi / 2, r=0.2)
    out = doorway_passing_printed(f, mount, DoorwayLawParams(), circular=True)
    assert out.omega_at(0.1) == pytest.approx(-0.1 / (0.2 - mount.w))


def test_printed_doorway_law_is_zero_on_the_tangent():
    mount = Mount(l=0.0, w=-0.5, h=0.5, theta=-0.8)
    r = 1.2
    f = DoorpostFeature(phi_d=mount.theta + np.arcsin(0.2 / r), r=r)
    out = doorway_passing_printed(f, mount, DoorwayLawParams(), circular=False)
    assert out.omega_at(0.1) == pytest.approx(0.0, abs=1e-12)
    assert not out.circular


def test_printed_doorway_switch_at_m_plus_one_centimetre_and_latch():
    mount = Mount(l=0.0, w=0.0, h=0.5, theta=0.0)
    p = DoorwayLawParams()
    assert not doorway_passing_printed(DoorpostFeature(0.3, 0.211), mount, p, False).circular
    assert doorway_passing_printed(DoorpostFeature(0.3, 0.209), mount, p, False).circular
    assert doorway_passing_printed(DoorpostFeature(0.3, 0.5), mount, p, True).circular  # latched


def test_axle_point_conversion_is_exact_geometry():
    mount = Mount(l=0.5, w=-0.5, h=0.5, theta=-0.8)
    rng = np.random.default_rng(3)
    for _ in range(50):
        p = rng.uniform(-2, 2, 2)  # doorpost in the robot frame
        cam = np.array([mount.l, mount.w])
        r = np.hypot(*(p - cam))
        phi = mount.theta - np.arctan2(p[1] - cam[1], p[0] - cam[0])
        g, virtual = to_axle_point(DoorpostFeature(phi, r), mount)
        assert virtual.l == 0.0 and virtual.w == mount.w
        q = np.array([0.0, mount.w])
        assert g.r == pytest.approx(np.hypot(*(p - q)))
        bearing = np.arctan2(p[1] - q[1], p[0] - q[0])
        assert np.cos(mount.theta - g.phi_d - bearing) == pytest.approx(1.0)


@settings(deadline=None, max_examples=400)
@given(phi=st.floats(-np.pi, np.pi), r=st.floats(0.0, 10.0), circular=st.booleans(),
       l=st.floats(-1, 1), w=st.floats(-1, 1), theta=st.floats(-1.5, 1.5), v=st.floats(-1, 1))
def test_doorway_laws_never_give_nan(phi, r, circular, l, w, theta, v):
    """r -> m, r = 0 and a vanishing 1 + B are singular cases of (3.28)-(3.30)."""
    mount = Mount(l=l, w=w, h=0.5, theta=theta)
    f = DoorpostFeature(phi, r)
    for law in (doorway_passing, doorway_passing_printed):
        out = law(f, mount, DoorwayLawParams(), circular)
        assert np.isfinite(out.omega_at(v)) and np.isfinite(out.phi_star) and np.isfinite(out.error)
    assert abs(doorway_passing(f, mount, DoorwayLawParams(), circular).omega_at(v)) <= 1.0


@settings(deadline=None, max_examples=200)
@given(phi=st.floats(-1.5, 1.5), r=st.floats(0.05, 3.0), circular=st.booleans(),
       l=st.floats(-0.5, 0.5), w=st.floats(0.0, 0.6), theta=st.floats(0.05, 1.2), v=st.floats(0, 0.5))
def test_corrected_doorway_law_for_a_left_door_mirrors_the_right_one(phi, r, circular, l, w, theta, v):
    params = DoorwayLawParams(min_radius=0.45)
    left = doorway_passing(DoorpostFeature(phi, r), Mount(l=l, w=w, h=0.5, theta=theta), params, circular)
    right = doorway_passing(DoorpostFeature(-phi, r), Mount(l=l, w=-w, h=0.5, theta=-theta), params, circular)
    assert left.omega_at(v) == pytest.approx(-right.omega_at(v), abs=1e-12)
    assert left.circular == right.circular


def test_corrected_doorway_law_keeps_the_footprint_radius():
    """With the camera on the axle (3.3.4 case I) the circle must clear half the chair's width."""
    p = DoorwayLawParams(m=0.2, min_radius=0.45)
    mount = Mount(l=0.0, w=0.0, h=0.5, theta=0.0)
    assert not doorway_passing(DoorpostFeature(0.5, 0.47), mount, p, False).circular
    assert doorway_passing(DoorpostFeature(0.5, 0.455), mount, p, False).circular
    assert not doorway_passing_printed(DoorpostFeature(0.5, 0.3), mount, p, False).circular
