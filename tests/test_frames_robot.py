"""Frames (3.1)-(3.5), (6.1)-(6.3) and the unicycle with its level-0 box."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpctl.frames import Mount, ROBOT_JACOBIAN, mount_rotation, rot_z, skew, twist_transform, wrap_angle
from qpctl.robots import Footprint, Limits, Unicycle

angles = st.floats(-np.pi, np.pi)
small = st.floats(-1.0, 1.0)


def test_mount_rotation_is_3_1_and_6_3():
    R = mount_rotation(0.0)
    assert np.array_equal(R, np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], dtype=float))  # (6.3)
    for th in np.linspace(-1.5, 1.5, 7):
        R = mount_rotation(th)
        assert R @ R.T == pytest.approx(np.eye(3))
        assert np.linalg.det(R) == pytest.approx(1.0)
        # the optical axis z_c points along theta in the robot's xy plane, y_c down
        assert R[2] == pytest.approx([np.cos(th), np.sin(th), 0.0])
        assert R[1] == pytest.approx([0.0, 0.0, -1.0])


@settings(deadline=None, max_examples=200)
@given(l=small, w=small, th=angles, v=small, omega=small)
def test_twist_transform_gives_3_5(l, w, th, v, omega):
    m = Mount(l=l, w=w, h=0.5, theta=th)
    twist = m.jacobian() @ np.array([v, omega])
    vx, vz, wy = m.velocity(v, omega)
    assert twist == pytest.approx([vx, 0.0, vz, 0.0, wy, 0.0], abs=1e-12)  # (3.4)


@settings(deadline=None, max_examples=100)
@given(l=small, w=small, th=angles, heading=angles, v=small, omega=small)
def test_camera_twist_matches_finite_differences_of_its_world_pose(l, w, th, heading, v, omega):
    """The camera's velocity from (3.3) equals the motion of its true pose under the unicycle."""
    m = Mount(l=l, w=w, h=0.5, theta=th)
    robot = Unicycle()
    pose = np.array([0.3, -0.2, heading])
    dt = 1e-6
    a = m.world_pose(robot.integrate(pose, np.array([v, omega]), -dt))
    b = m.world_pose(robot.integrate(pose, np.array([v, omega]), dt))
    vel_world = (b[:2] - a[:2]) / (2 * dt)
    c = m.world_pose(pose)
    # express in the camera frame: x_c to the right of the optical axis, z_c along it
    psi = c[2]
    x_c = np.array([np.sin(psi), -np.cos(psi)])
    z_c = np.array([np.cos(psi), np.sin(psi)])
    vx, vz, wy = m.velocity(v, omega)
    assert vel_world @ x_c == pytest.approx(vx, abs=1e-6)
    assert vel_world @ z_c == pytest.approx(vz, abs=1e-6)
    assert wrap_angle(b[2] - a[2]) / (2 * dt) == pytest.approx(-wy, abs=1e-6)


def test_twist_transform_of_a_pure_translation_and_skew():
    t = np.array([0.1, -0.4, 0.7])
    u = np.array([0.3, 0.2, -0.5])
    assert skew(t) @ u == pytest.approx(np.cross(t, u))
    W = twist_transform(np.eye(3), t)
    twist = W @ np.r_[np.zeros(3), u]
    assert twist[:3] == pytest.approx(np.cross(t, u))
    assert rot_z(0.3) @ rot_z(-0.3) == pytest.approx(np.eye(3))
    assert ROBOT_JACOBIAN.shape == (6, 2)


@settings(deadline=None, max_examples=200)
@given(x=small, y=small, th=angles, v=st.floats(-1, 1), omega=st.floats(-2, 2), dt=st.floats(0.001, 0.5))
def test_unicycle_integration_is_exact(x, y, th, v, omega, dt):
    """The arc formula against a fine RK4 integration of (1.2)."""
    robot = Unicycle()
    q = np.array([x, y, th])
    exact = robot.integrate(q, np.array([v, omega]), dt)
    n = 200
    h = dt / n
    s = q.copy()
    for _ in range(n):
        f = lambda z: robot.state_derivative(z, np.array([v, omega]))  # noqa: E731
        k1 = f(s)
        k2 = f(s + h / 2 * k1)
        k3 = f(s + h / 2 * k2)
        k4 = f(s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert exact[:2] == pytest.approx(s[:2], abs=1e-9)
    assert wrap_angle(exact[2] - s[2]) == pytest.approx(0.0, abs=1e-9)


LIM = Limits(u_min=np.array([-0.3, -1.0]), u_max=np.array([1.0, 1.0]), du_max=np.array([0.6, 2.0]))


@settings(deadline=None, max_examples=500)
@given(v=st.floats(-3, 3), w=st.floats(-3, 3), pv=st.floats(-3, 3), pw=st.floats(-3, 3), dt=st.floats(0.01, 0.2))
def test_level0_box_is_never_empty_and_moves_toward_the_velocity_box(v, w, pv, pw, dt):
    u_prev = np.array([pv, pw])
    lo, hi = LIM.level0_box(u_prev, dt)
    assert np.all(lo <= hi)
    assert np.all(np.abs(lo - u_prev) <= LIM.du_max * dt + 1e-12)
    assert np.all(np.abs(hi - u_prev) <= LIM.du_max * dt + 1e-12)
    u = LIM.clamp(np.array([v, w]), u_prev, dt)
    assert np.all(u >= lo) and np.all(u <= hi)
    inside = np.all(u_prev >= LIM.u_min) and np.all(u_prev <= LIM.u_max)
    if inside:
        assert np.all(u >= LIM.u_min - 1e-12) and np.all(u <= LIM.u_max + 1e-12)
    # outside the box, each step brings the command closer to it
    gap = lambda z: np.linalg.norm(z - np.clip(z, LIM.u_min, LIM.u_max))  # noqa: E731
    assert gap(u) <= gap(u_prev) + 1e-12


def test_decelerate_reaches_rest_at_the_rate_limit():
    u = np.array([0.8, -0.9])
    steps = 0
    while np.any(u != 0):
        nxt = LIM.decelerate(u, 0.05)
        assert np.all(np.abs(nxt) <= np.abs(u))
        assert np.all(np.abs(nxt - u) <= LIM.du_max * 0.05 + 1e-12)
        u = nxt
        steps += 1
    assert steps == int(np.ceil(0.8 / (0.6 * 0.05) - 1e-9))


def test_limits_reject_bad_values():
    with pytest.raises(ValueError):
        Limits(u_min=np.array([1.0, 0]), u_max=np.array([0.0, 1]), du_max=np.array([1.0, 1]))
    with pytest.raises(ValueError):
        Limits(u_min=np.zeros(2), u_max=np.ones(2), du_max=np.array([0.0, 1]))


def test_footprint_corners():
    c = Footprint(1.2, 0.7, 0.35).corners()
    assert c[:, 0].max() == pytest.approx(0.85) and c[:, 0].min() == pytest.approx(-0.35)
    assert c[:, 1].max() == pytest.approx(0.35) and c[:, 1].min() == pytest.approx(-0.35)


def test_wrap_angle():
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
