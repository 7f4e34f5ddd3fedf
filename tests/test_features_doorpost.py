"""Doorpost feature (3.15)-(3.29) against the true geometry of sim.sensors.

Jacobians are checked against (a) central finite differences of the exact feature along the
exact unicycle flow and (b) casadi's symbolic derivative of the same projection, times G(q).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from qpctl.features import (
    DoorpostFeature,
    desired_bearing,
    desired_bearing_rate_row,
    doorpost_from_image,
    doorpost_jacobian,
)
from fd import close, fd_jacobian
from qpctl.frames import Mount
from sim.sensors import camera_coordinates, doorpost_feature


def random_case(rng: np.random.Generator):
    """A mount (l, w, theta all non-zero in general; right- and left-looking), a pose, and a
    doorpost placed at a known (phi_d, r) from the camera."""
    mount = Mount(
        l=rng.uniform(-0.5, 0.8),
        w=rng.uniform(-0.5, 0.5),
        h=rng.uniform(0.3, 1.5),
        theta=rng.uniform(-1.2, 1.2),
    )
    pose = np.array([rng.uniform(-5, 5), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
    phi, r = rng.uniform(-0.8, 0.8), rng.uniform(0.5, 5.0)  # fov/2 = 0.87
    cx, cy, psi = mount.world_pose(pose)
    # phi_d is positive to the right, i.e. clockwise from the optical axis seen from above
    point = np.array([cx + r * np.cos(psi - phi), cy + r * np.sin(psi - phi)])
    return mount, pose, point, phi, r


CASES = [random_case(np.random.default_rng(1000 + seed)) for seed in range(300)]


def true_feature(mount: Mount, point):
    def s(pose):
        f = doorpost_feature(pose, mount, point)
        assert f.valid
        return f.as_array()

    return s


def test_dataclass_and_not_seen():
    f = DoorpostFeature(phi_d=0.2, r=1.5, ident=3)
    assert f.valid and f.confidence == 1.0 and f.ident == 3
    np.testing.assert_array_equal(f.as_array(), [0.2, 1.5])
    with pytest.raises(AttributeError):
        f.r = 1.0
    g = DoorpostFeature.not_seen(ident=4)
    assert not g.valid and g.ident == 4 and np.all(np.isfinite(g.as_array()))
    m = Mount(l=0.3, w=-0.3, theta=-0.6)
    assert np.all(doorpost_jacobian(g, m) == 0.0)
    assert np.all(desired_bearing_rate_row(g, m, 0.5) == 0.0)


def test_feature_is_true_polar_geometry_3_15():
    for mount, pose, point, phi, r in CASES:
        f = doorpost_feature(pose, mount, point, ident=2)
        assert f.valid and f.ident == 2
        assert f.phi_d == pytest.approx(phi, abs=1e-12) and f.r == pytest.approx(r, rel=1e-12)
        # bearing in the robot frame is theta - phi_d
        x, y, th = pose
        d = point - pose[:2]
        p_r = np.array([np.cos(th) * d[0] + np.sin(th) * d[1], -np.sin(th) * d[0] + np.cos(th) * d[1]])
        bearing = np.arctan2(p_r[1] - mount.w, p_r[0] - mount.l)
        assert np.cos(bearing - (mount.theta - f.phi_d)) == pytest.approx(1.0, abs=1e-12)


def test_from_image_3_16_3_17():
    """Project D through cRr of (3.1) and recover (phi_d, r) with (3.16)-(3.17)."""
    for mount, pose, point, phi, r in CASES:
        x, y, th = pose
        d = point - pose[:2]
        p_r = np.array([np.cos(th) * d[0] + np.sin(th) * d[1], -np.sin(th) * d[0] + np.cos(th) * d[1], 0.0])
        X, Y, Z = mount.rotation @ (p_r - np.array([mount.l, mount.w, mount.h]))
        assert Y == pytest.approx(mount.h)
        np.testing.assert_allclose([X, Y, Z], camera_coordinates(pose, mount, point), atol=1e-12)
        g = doorpost_from_image(X / Z, Y / Z, mount.h, ident=5)
        assert g.valid and g.ident == 5
        assert g.phi_d == pytest.approx(phi, abs=1e-12) and g.r == pytest.approx(r, rel=1e-12)
    assert not doorpost_from_image(0.1, 0.0, 0.5).valid
    assert not doorpost_from_image(0.1, -0.2, 0.5).valid


def test_not_seen_cases():
    mount = Mount(l=0.4, w=-0.3, theta=-0.6)
    pose = np.zeros(3)
    cx, cy, psi = mount.world_pose(pose)
    behind = np.array([cx - 2 * np.cos(psi), cy - 2 * np.sin(psi)])
    assert not doorpost_feature(pose, mount, behind).valid
    for phi, seen in ((0.8, True), (-0.8, True), (0.9, False), (-0.9, False)):  # fov/2 = 0.873
        P = np.array([cx + 2 * np.cos(psi - phi), cy + 2 * np.sin(psi - phi)])
        assert doorpost_feature(pose, mount, P, ident=1).valid is seen
    f = doorpost_feature(pose, mount, behind, ident=9)
    assert f.ident == 9 and np.all(np.isfinite(f.as_array()))


def test_jacobian_3_23_and_r_dot_against_finite_differences():
    for mount, pose, point, _, _ in CASES:
        f = doorpost_feature(pose, mount, point)
        J = doorpost_jacobian(f, mount)
        J_fd = fd_jacobian(true_feature(mount, point), pose)
        assert close(J_fd, J), (mount, pose, J, J_fd)


def test_jacobian_equals_point_kinematics_with_twist_3_5():
    """(3.23) and (A.11) from x_dot = -v - omega x x (A.2) with the twist of Mount.jacobian."""
    for mount, pose, point, _, _ in CASES[:100]:
        f = doorpost_feature(pose, mount, point)
        P = camera_coordinates(pose, mount, point)
        x, _, z = P
        cols = []
        for tw in mount.jacobian().T:
            Pdot = -tw[:3] - np.cross(tw[3:], P)
            phi_dot = (z * Pdot[0] - x * Pdot[2]) / (x * x + z * z)  # (A.1)
            r_dot = (x * Pdot[0] + z * Pdot[2]) / np.hypot(x, z)  # (A.8)
            cols.append([phi_dot, r_dot])
        np.testing.assert_allclose(np.array(cols).T, doorpost_jacobian(f, mount), atol=1e-12)


def _casadi_feature(mount: Mount, point):
    """casadi Function pose -> (phi_d, r) via cRr of (3.1), and its Jacobian times G(q)."""
    q = ca.SX.sym("q", 3)
    x, y, th = q[0], q[1], q[2]
    c, s = ca.cos(th), ca.sin(th)
    dx, dy = point[0] - x, point[1] - y
    p_r = ca.vertcat(c * dx + s * dy - mount.l, -s * dx + c * dy - mount.w, -mount.h)
    P = ca.mtimes(ca.DM(mount.rotation), p_r)
    feat = ca.vertcat(ca.atan2(P[0], P[2]), ca.sqrt(P[0] ** 2 + P[2] ** 2))
    G = ca.vertcat(ca.horzcat(c, 0), ca.horzcat(s, 0), ca.horzcat(0, 1))
    return ca.Function("d", [q], [feat, ca.mtimes(ca.jacobian(feat, q), G)])


def test_jacobian_against_casadi():
    for mount, pose, point, _, _ in CASES[:100]:
        feat, J_sym = (np.array(a) for a in _casadi_feature(mount, point)(pose))
        f = doorpost_feature(pose, mount, point)
        np.testing.assert_allclose(feat.ravel(), f.as_array(), atol=1e-12)
        np.testing.assert_allclose(J_sym, doorpost_jacobian(f, mount), rtol=1e-9, atol=1e-12)


def test_desired_bearing_3_18_3_19():
    assert desired_bearing(2.0, 1.0, -0.4) == pytest.approx(-0.4 + np.pi / 6)
    assert desired_bearing(1.0, 1.0, -0.4) == pytest.approx(-0.4 + np.pi / 2)
    assert desired_bearing(0.3, 1.0, -0.4) == pytest.approx(-0.4 + np.pi / 2)
    # continuous at r = m, and no NaN from rounding just above it
    assert desired_bearing(1.0 + 1e-15, 1.0, 0.0) == pytest.approx(np.pi / 2, abs=1e-6)
    assert np.isfinite(desired_bearing(np.nextafter(0.7, 1.0), 0.7, 0.0))


def test_desired_bearing_rate_3_24_3_25_against_finite_differences():
    """d phi_d*/du: the (3.24) form equals the printed (3.25) and finite differences of
    phi_d*(r(q)) along the true geometry."""
    for i, (mount, pose, point, phi, r) in enumerate(CASES):
        m = r * (0.2 + 0.6 * (i % 7) / 6)  # m in [0.2 r, 0.8 r]: away from the r -> m+ singularity
        f = doorpost_feature(pose, mount, point)
        row = desired_bearing_rate_row(f, mount, m)
        assert row.shape == (1, 2)

        def star(q):
            return np.array([desired_bearing(doorpost_feature(q, mount, point).r, m, mount.theta)])

        assert close(fd_jacobian(star, pose), row)
        # printed (3.25)
        a, b = f.phi_d - mount.theta, desired_bearing(f.r, m, mount.theta) - mount.theta
        bracket = np.array([np.cos(a), -(mount.l * np.sin(a) + mount.w * np.cos(a))])
        printed = np.sin(b) * bracket / (f.r * np.cos(b))
        np.testing.assert_allclose(row.ravel(), printed, rtol=1e-10, atol=1e-12)
    # (3.26): zero inside the circle
    f = DoorpostFeature(phi_d=0.3, r=0.5)
    assert np.all(desired_bearing_rate_row(f, Mount(theta=-0.5), 0.5) == 0.0)
    assert np.all(desired_bearing_rate_row(f, Mount(theta=-0.5), 0.8) == 0.0)


def test_lyapunov_terms_3_27_to_3_29():
    """d(phi_d - phi_d*)/du = (A, 1 + B) with A, B as printed in (3.28) and (3.29)."""
    for mount, pose, point, _, _ in CASES[:100]:
        f = doorpost_feature(pose, mount, point)
        l, w, t2 = mount.l, mount.w, mount.theta
        for m in (0.5 * f.r, 1.5 * f.r):
            star = desired_bearing(f.r, m, t2)
            row = doorpost_jacobian(f, mount)[0] - desired_bearing_rate_row(f, mount, m).ravel()
            if f.r > m:  # (3.28)
                den = f.r * np.cos(star - t2)
                e = f.phi_d - star
                A, B = np.sin(e) / den, (l * np.cos(e) - w * np.sin(e)) / den
            else:  # (3.29)
                a = f.phi_d - t2
                A, B = np.sin(a) / f.r, (l * np.cos(a) - w * np.sin(a)) / f.r
            np.testing.assert_allclose(row, [A, 1 + B], rtol=1e-10, atol=1e-12)
