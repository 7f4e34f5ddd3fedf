"""Corridor features (3.6)-(3.13) against the true geometry of sim.sensors.

Jacobians are checked against (a) central finite differences of the exact features along the
exact unicycle flow and (b) casadi's symbolic derivative of the same projection, times G(q).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from qpctl.features import (
    CorridorFeatures,
    corridor_interaction_matrix,
    corridor_interaction_matrix_printed,
    corridor_jacobian,
    corridor_jacobian_closed_form,
    corridor_jacobian_printed,
    corridor_width,
    desired_theta_m,
    desired_x_f,
    not_seen,
    theta_m_from_boundaries,
)
from fd import close, fd_jacobian
from qpctl.frames import Mount
from sim.sensors import boundary_angles, camera_coordinates, corridor_features


def true_s(mount: Mount, width: float):
    def s(pose):
        f = corridor_features(pose, mount, width)
        assert f.valid
        return f.as_array()

    return s


def random_case(rng: np.random.Generator):
    """A mount with non-zero l, w, theta, a corridor, and a pose from which it is well seen."""
    mount = Mount(
        l=rng.uniform(-0.6, 0.8),
        w=rng.uniform(-0.5, 0.5),
        h=rng.uniform(0.3, 1.5),
        theta=rng.uniform(-0.5, 0.5),
    )
    width = rng.uniform(1.2, 3.0)
    psi = rng.uniform(-0.7, 0.7)  # inside fov/2 = 0.87 with margin
    th = psi - mount.theta
    cy = rng.uniform(-0.8, 0.8) * width / 2
    y = cy - mount.l * np.sin(th) - mount.w * np.cos(th)
    return mount, width, np.array([rng.uniform(-5, 5), y, th])


CASES = [random_case(np.random.default_rng(seed)) for seed in range(300)]


# --- true-geometry projections, independent of sim.sensors: they go through (3.1) ------------


def project_np(pose, mount: Mount, P) -> np.ndarray:
    """Image point of the world floor point P via the robot frame and cRr of (3.1)."""
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    d = np.asarray(P, float) - np.array([x, y])
    p_r = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], 0.0])
    X, Y, Z = mount.rotation @ (p_r - np.array([mount.l, mount.w, mount.h]))
    return np.array([X / Z, Y / Z])


def fit_line(points: np.ndarray) -> tuple[float, float]:
    """Normal form (theta in (-pi/2, pi/2], rho) of the image line through ``points``."""
    centre = points.mean(axis=0)
    n = np.linalg.svd(points - centre)[2][-1]
    if n[0] < 0:
        n = -n
    t = np.arctan2(n[1], n[0])
    return float(t), float(centre @ np.array([np.cos(t), np.sin(t)]))


def floor_line_image(pose, mount: Mount, y_line: float) -> tuple[float, float]:
    """Fit the image of the world floor line y = y_line from projected points ahead of the camera."""
    cx = mount.world_pose(pose)[0]
    pts = np.array([project_np(pose, mount, (cx + d, y_line)) for d in (4.0, 6.0, 9.0, 15.0)])
    return fit_line(pts)


# --- data and consistency ----------------------------------------------------------------------


def test_dataclass_and_not_seen():
    f = CorridorFeatures(x_f=0.3, theta_m=-0.2)
    assert f.valid and f.confidence == 1.0 and f.y_f == 0.0
    assert f.rho_m == pytest.approx(0.3 * np.cos(-0.2))
    np.testing.assert_array_equal(f.as_array(), [0.3, -0.2])
    with pytest.raises(AttributeError):
        f.x_f = 1.0  # frozen
    for g in (not_seen(), CorridorFeatures.not_seen()):
        assert not g.valid
        assert np.all(np.isfinite(g.as_array())) and np.isfinite(g.rho_m)
        m = Mount(l=0.5, w=0.5)
        for J in (corridor_jacobian(g, m), corridor_jacobian_closed_form(g, m)):
            assert np.all(J == 0.0)
        assert np.all(corridor_interaction_matrix(g, m.h) == 0.0)


def test_camera_coordinates_match_rotation_3_1():
    """sim.sensors' camera coordinates agree with cRr of (3.1); the floor is Y = h."""
    for mount, width, pose in CASES[:50]:
        P = np.array([pose[0] + 3.0, 0.3])
        cam = camera_coordinates(pose, mount, P)
        assert cam[1] == pytest.approx(mount.h)
        np.testing.assert_allclose(cam[[0, 1]] / cam[2], project_np(pose, mount, P), atol=1e-12)


def test_vanishing_point_and_median_3_6():
    """x_f = tan psi is where the floor lines meet; the median line fitted from projected floor
    points has angle theta_m and passes through the vanishing point (3.6)."""
    for mount, width, pose in CASES[:100]:
        f = corridor_features(pose, mount, width)
        psi = mount.world_pose(pose)[2]
        # the point at infinity of the corridor direction, as a limit of far floor points
        cx, cy, _ = mount.world_pose(pose)
        far = project_np(pose, mount, (cx + 1e7, cy))
        assert f.x_f == pytest.approx(np.tan(psi)) and f.x_f == pytest.approx(far[0], abs=1e-6)
        assert f.y_f == pytest.approx(far[1], abs=1e-6)
        t, rho = floor_line_image(pose, mount, 0.0)
        assert f.theta_m == pytest.approx(t, abs=1e-9)
        assert f.rho_m == pytest.approx(rho, abs=1e-9)


def test_boundaries_3_7_and_width():
    for mount, width, pose in CASES[:100]:
        f = corridor_features(pose, mount, width)
        th_l, th_r = boundary_angles(pose, mount, width)
        for y_line, th in ((width / 2, th_l), (-width / 2, th_r)):
            t, rho = floor_line_image(pose, mount, y_line)
            assert th == pytest.approx(t, abs=1e-9)
            # every corridor line passes through the vanishing point
            assert f.x_f * np.cos(th) + f.y_f * np.sin(th) == pytest.approx(rho, abs=1e-9)
        assert theta_m_from_boundaries(th_l, th_r) == pytest.approx(f.theta_m, abs=1e-12)  # (3.7)
        assert corridor_width(th_l, th_r, mount.h, f.x_f) == pytest.approx(width, rel=1e-12)


def test_width_form_of_4_1_5():
    """W_cor ~ h (tan theta_l + tan theta_r) of 4.1.5 is ours with theta_r measured the other
    way (towards its own wall), and exact only for x_f = 0 (psi = 0)."""
    mount, width = Mount(l=0.4, w=0.3, h=0.8), 1.8
    for y, th, exact in ((0.2, 0.0, True), (0.2, 0.4, False)):
        th_l, th_r = boundary_angles((0.0, y, th), mount, width)
        thesis = mount.h * (np.tan(th_l) + np.tan(-th_r))
        assert bool(thesis == pytest.approx(width, rel=1e-12)) is exact
        f = corridor_features((0.0, y, th), mount, width)
        assert corridor_width(th_l, th_r, mount.h, f.x_f) == pytest.approx(width, rel=1e-12)


def test_not_seen_cases():
    mount, width = Mount(l=0.5, w=0.3, theta=0.1), 2.0
    # vanishing point behind the camera
    assert not corridor_features((0.0, 0.0, np.pi), mount, width).valid
    # outside the field of view (|psi| >= fov/2 = 50 deg) though in front
    assert not corridor_features((0.0, 0.0, np.deg2rad(55.0)), mount, width).valid
    assert corridor_features((0.0, 0.0, np.deg2rad(40.0) - 0.1), mount, width).valid
    # camera outside the corridor (y_cam = 0.9 + 0.3 > 1)
    assert not corridor_features((0.0, 0.9, 0.0), mount, width).valid
    f = corridor_features((0.0, 0.9, 0.0), mount, width)
    assert np.all(np.isfinite(f.as_array()))


def test_desired_theta_m_centres_the_robot():
    rng = np.random.default_rng(7)
    for _ in range(50):
        mount, _, _ = random_case(rng)
        f = corridor_features((rng.uniform(-3, 3), 0.0, 0.0), mount, 2.0)
        assert f.theta_m == pytest.approx(desired_theta_m(mount), abs=1e-12)
        assert f.x_f == pytest.approx(desired_x_f(mount), abs=1e-12)
    assert desired_theta_m(Mount(w=0.5, h=0.5)) == pytest.approx(-np.pi / 4)


# --- Jacobians -------------------------------------------------------------------------------


def test_closed_form_equals_interaction_matrix_times_twist():
    for mount, width, pose in CASES:
        f = corridor_features(pose, mount, width)
        J = corridor_jacobian(f, mount)
        np.testing.assert_allclose(corridor_jacobian_closed_form(f, mount), J, atol=1e-12)
        # the printed (3.12)-(3.13) are exactly the printed (3.10) times the twist (3.5):
        # the misprint is one, in (3.10)
        Lp = corridor_interaction_matrix_printed(f, mount.h) @ mount.jacobian()
        np.testing.assert_allclose(corridor_jacobian_printed(f, mount), Lp, atol=1e-12)


def test_jacobian_against_finite_differences():
    for mount, width, pose in CASES:
        f = corridor_features(pose, mount, width)
        J = corridor_jacobian(f, mount)
        J_fd = fd_jacobian(true_s(mount, width), pose)
        assert close(J_fd, J), (mount, pose, J, J_fd)


def _casadi_s(mount: Mount):
    """casadi Function pose -> (x_f, theta_m) from the projection of floor points via (3.1)."""
    q = ca.SX.sym("q", 3)
    x, y, th = q[0], q[1], q[2]
    c, s = ca.cos(th), ca.sin(th)
    R = ca.DM(mount.rotation)
    cx = x + mount.l * c - mount.w * s

    def project(P):
        dx, dy = P[0] - x, P[1] - y
        p_r = ca.vertcat(c * dx + s * dy - mount.l, -s * dx + c * dy - mount.w, -mount.h)
        X = ca.mtimes(R, p_r)
        return X[0] / X[2], X[1] / X[2]

    # vanishing point: camera coordinates of the direction (1, 0, 0), a point at infinity
    d_r = ca.vertcat(c, -s, 0)
    D = ca.mtimes(R, d_r)
    x_f = D[0] / D[2]
    # median line through the images of two of its points ahead of the camera
    (x1, y1), (x2, y2) = project((cx + 5.0, 0.0)), project((cx + 10.0, 0.0))
    theta_m = ca.atan(-(x2 - x1) / (y2 - y1))
    G = ca.vertcat(ca.horzcat(c, 0), ca.horzcat(s, 0), ca.horzcat(0, 1))
    s_ = ca.vertcat(x_f, theta_m)
    return ca.Function("s", [q], [s_, ca.mtimes(ca.jacobian(s_, q), G)])


def test_jacobian_against_casadi():
    for mount, width, pose in CASES[:100]:
        fun = _casadi_s(mount)
        s_sym, J_sym = (np.array(a) for a in fun(pose))
        f = corridor_features(pose, mount, width)
        np.testing.assert_allclose(s_sym.ravel(), f.as_array(), atol=1e-10)
        assert close(J_sym, corridor_jacobian(f, mount))
        np.testing.assert_allclose(J_sym, corridor_jacobian(f, mount), rtol=1e-9, atol=1e-10)


def test_printed_3_12_disagrees_corrected_agrees():
    """(3.12) as printed is wrong once l != 0 and theta_m != 0; the corrected form is exact.

    Thesis Case II: l = w = 0.5 m, h = 0.5 m, theta_1 = 0, camera off the median.
    """
    mount, width = Mount(l=0.5, w=0.5, h=0.5, theta=0.0), 2.0
    pose = np.array([0.0, -0.2, 0.15])
    f = corridor_features(pose, mount, width)
    assert abs(f.theta_m) > 0.3
    J_fd = fd_jacobian(true_s(mount, width), pose)
    J, Jp = corridor_jacobian(f, mount), corridor_jacobian_printed(f, mount)
    assert close(J_fd, J)
    assert not close(J_fd[1, 1], Jp[1, 1])
    # the error is exactly the missing cos(theta_m) on l: lambda l (1 - cos theta_m)
    lam = np.cos(f.theta_m) / mount.h
    assert Jp[1, 1] - J[1, 1] == pytest.approx(-lam * mount.l * (1 - np.cos(f.theta_m)))
    # with theta_1 = 0 the corrected row is (4.2)
    rho = f.rho_m
    j42 = [-lam * rho, -lam * mount.l * np.cos(f.theta_m) + lam * mount.w * rho + rho * np.sin(f.theta_m)]
    np.testing.assert_allclose(J[1], j42, atol=1e-12)
    # and the printed one is right when the camera is on the median (theta_m = 0)
    pose0 = np.array([0.0, -mount.l * np.sin(0.15) - mount.w * np.cos(0.15), 0.15])
    f0 = corridor_features(pose0, mount, width)
    assert f0.theta_m == pytest.approx(0.0, abs=1e-12)
    assert close(fd_jacobian(true_s(mount, width), pose0), corridor_jacobian_printed(f0, mount))


def test_printed_3_12_w_term_and_3_13_disagree_for_yawed_camera():
    """With theta_1 != 0 the printed (3.13) (v column) and the w sin(theta_1) term of (3.12)
    also miss cos(theta_m); shown with l = 0 so that only those terms can differ."""
    mount, width = Mount(l=0.0, w=0.4, h=0.6, theta=0.5), 2.0
    pose = np.array([0.0, 0.3, -0.3])
    f = corridor_features(pose, mount, width)
    assert abs(f.theta_m) > 0.3
    J_fd = fd_jacobian(true_s(mount, width), pose)
    J, Jp = corridor_jacobian(f, mount), corridor_jacobian_printed(f, mount)
    assert close(J_fd, J)
    assert not close(J_fd[1, 0], Jp[1, 0])  # (3.13)
    assert not close(J_fd[1, 1], Jp[1, 1])  # (3.12), w term
    lam, ct, s1 = np.cos(f.theta_m) / mount.h, np.cos(f.theta_m), np.sin(mount.theta)
    assert Jp[1, 0] - J[1, 0] == pytest.approx(lam * s1 * (1 - ct))
    assert Jp[1, 1] - J[1, 1] == pytest.approx(-lam * s1 * mount.w * (1 - ct))
