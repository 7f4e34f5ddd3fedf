"""Group features (6.4)-(6.9) against finite differences of the true geometry.

Z_h, X_h and L_h are recomputed from the actual robot pose and the actual people at each
finite-difference step (along the exact unicycle flow, tests/fd.py), so a wrong row of (6.6)
cannot agree with them by construction.
"""

from __future__ import annotations

import numpy as np
import pytest

from fd import close, fd_jacobian
from qpctl.fformation import fformation, meeting_point
from qpctl.clearance import disc_clearance
from qpctl.features.group import (
    group_features,
    group_jacobian,
    group_jacobian_printed,
    sensor_coordinates,
    to_robot_frame,
)
from qpctl.frames import Mount
from qpctl.robots import Footprint


def random_case(rng: np.random.Generator):
    """A mount (offsets and yaw in general), a group of 2-4 people in front of the sensor, a pose."""
    mount = Mount(l=rng.uniform(-0.2, 0.9), w=rng.uniform(-0.3, 0.3), h=0.4, theta=rng.uniform(-0.5, 0.5),
                  fov=np.deg2rad(240))
    pose = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    n = int(rng.integers(2, 5))
    cx, cy, psi = mount.world_pose(pose)
    centre = np.array([cx, cy]) + rng.uniform(2.0, 5.0) * np.array([np.cos(psi), np.sin(psi)])
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    members = np.column_stack([centre[0] + 0.8 * np.cos(ang), centre[1] + 0.8 * np.sin(ang), ang + np.pi])
    ff = fformation(members)
    return mount, pose, ff, meeting_point(ff, clearance=0.9, mount=mount)


CASES = [random_case(np.random.default_rng(400 + k)) for k in range(200)]


def truth(mount, ff, mp):
    return lambda pose: group_features(pose, mount, ff, mp).as_array()


@pytest.mark.parametrize("case", CASES)
def test_jacobian_matches_true_geometry(case):
    mount, pose, ff, mp = case
    f = group_features(pose, mount, ff, mp)
    if abs(f.pair_x[0] - f.pair_x[1]) < 1e-3:  # |X_1 - X_2| is not differentiable at L_h = 0
        pytest.skip("L_h = 0")
    assert close(fd_jacobian(truth(mount, ff, mp), pose), group_jacobian(f, mount))


def test_forward_laser_closed_form():
    """J_Zh = [-1, -X_h], J_Xh = [0, l + Z_h], J_Lh = [0, s (Z_1 - Z_2)]: L_h has no v term."""
    mount, pose, ff, mp = CASES[0]
    laser = Mount(l=0.8, w=0.0, h=0.4, theta=0.0, fov=np.deg2rad(240))
    f = group_features(pose, laser, ff, mp)
    s = np.sign(f.pair_x[0] - f.pair_x[1])
    expected = [[-1, -f.x_h], [0, 0.8 + f.z_h], [0, s * (f.pair_z[0] - f.pair_z[1])]]
    np.testing.assert_allclose(group_jacobian(f, laser), expected, atol=1e-12)


def test_printed_rows_disagree_with_true_geometry():
    """(6.8)'s labels are swapped and (6.6)'s row 3 (an image segment's length) has a v term the
    metric L_h does not have: both fail the finite-difference check on generic poses."""
    bad_labels = bad_row3 = 0
    for mount, pose, ff, mp in CASES[:50]:
        f = group_features(pose, mount, ff, mp)
        fd = fd_jacobian(truth(mount, ff, mp), pose)
        P = group_jacobian_printed(f, mount)
        bad_labels += not close(fd[:2], P[:2])
        bad_row3 += not close(fd[2], P[2])
        assert abs(fd[2, 0]) < 1e-6  # the true L_h does not change with forward speed
    assert bad_labels == 50 and bad_row3 == 50


def test_targets_hold_at_meeting_point():
    """At the meeting pose: X_h = 0, Z_h = Z_h*, L_h = L_h*, and V_i is straight ahead."""
    for mount, _, ff, mp in CASES[:40]:
        f = group_features(mp.pose, mount, ff, mp)
        np.testing.assert_allclose(f.error(), 0.0, atol=1e-9)
        np.testing.assert_allclose(to_robot_frame(mount, f.meeting), 0.0, atol=1e-9)


def test_pair_l_star_is_d_h():
    """For two people L_h* = D_H: the pair is seen square-on from the meeting point."""
    members = np.array([[-0.5, 0.0, np.pi / 2], [0.5, 0.0, np.pi / 2]])  # side by side, facing +y
    ff = fformation(members)
    mp = meeting_point(ff, clearance=0.95, mount=Mount(l=0.8, fov=np.deg2rad(240)))
    assert mp.l_star == pytest.approx(ff.d_h)


def test_robot_frame_round_trip():
    rng = np.random.default_rng(3)
    for mount, pose, *_ in CASES[:20]:
        pts = rng.uniform(-4, 4, (5, 2))
        xz = sensor_coordinates(pose, mount, pts)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        local = (pts - pose[:2]) @ np.array([[c, -s], [s, c]])
        np.testing.assert_allclose(to_robot_frame(mount, xz), local, atol=1e-12)


def test_disc_clearance_rate_matches_flow():
    """d and grad of the footprint-to-disc clearance against finite differences of the true
    distance to a world-fixed disc, along the exact flow."""
    fp = Footprint()
    rng = np.random.default_rng(5)
    for _ in range(60):
        pose = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-np.pi, np.pi)])
        centre = pose[:2] + rng.uniform(-3, 3, 2)

        def d(p):
            c, s = np.cos(p[2]), np.sin(p[2])
            local = (centre - p[:2]) @ np.array([[c, -s], [s, c]])
            return disc_clearance(fp, local, 0.45).d

        c, s = np.cos(pose[2]), np.sin(pose[2])
        local = (centre - pose[:2]) @ np.array([[c, -s], [s, c]])
        out = disc_clearance(fp, local, 0.45)
        if -0.4 < local[0] < 0.9 and abs(local[1]) < 0.4:
            continue  # inside, the distance to the boundary is not smooth on the medial axis
        assert close(fd_jacobian(d, pose), out.grad)
    inside = disc_clearance(fp, np.array([[0.1, 0.0]]), 0.0)
    assert inside.d[0] < 0
