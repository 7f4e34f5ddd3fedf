"""Group-joining laws (6.10)-(6.15) in true geometry: the print's failures and the default.

The runs here integrate the exact unicycle under level 0 with the features recomputed from the
actual pose and people each tick (qpctl.features.group.group_features), so no law is checked
against its own model. The 12- and 100-start tables are in scripts/group_joining.py; the tests
run a few starts of each.
"""

from __future__ import annotations

import numpy as np
import pytest

from qpctl.controller import ControllerConfig, Observation, SharedController
from qpctl.fformation import fformation, meeting_point
from qpctl.clearance import disc_clearance
from qpctl.features.group import group_features, to_robot_frame
from qpctl.frames import Mount
from qpctl.hqp import solve_hqp
from qpctl.inverse import continuous_pinv_projected, damped_pinv
from qpctl.laws import (
    PRINTED_STACK,
    GroupJoiningParams,
    GroupOrbitParams,
    GroupStackParams,
    group_activations,
    group_joining_stack,
    group_orbit,
)
from qpctl.robots import Unicycle
from qpctl.terms.group import group_levels, intimate_rows, o_space_rows
from sim.humans import footprint_distance, join_clearance, starts_around

LASER = Mount(l=0.8, w=0.0, h=0.35, theta=0.0, fov=np.deg2rad(240.0))
ROBOT = Unicycle()
PAIR = np.array([[-0.5, 0.0, np.pi / 2], [0.5, 0.0, np.pi / 2]])  # side by side, facing +y
DT = 0.05


def formation(members=PAIR):
    f = fformation(members)
    return f, meeting_point(f, clearance=join_clearance(ROBOT.footprint), mount=LASER)


def drive(start, law, duration=100.0, members=PAIR, velocity=(0.0, 0.0)):
    """Closed loop: true features -> law -> level 0 -> exact integration. Returns the final
    pose, the final features, the smallest footprint clearance to the O-space disc and whether
    the whole group stayed in the field of view after it was first in it."""
    f0, _ = formation(members)
    pose, u, z_max = np.array(start, float), np.zeros(2), None
    clear, seen_once, kept = np.inf, False, True
    for k in range(int(duration / DT)):
        f_now = f0.shifted(np.asarray(velocity) * k * DT)
        mp = meeting_point(f_now, robot_pose=pose, clearance=join_clearance(ROBOT.footprint), mount=LASER)
        feat = group_features(pose, LASER, f_now, mp, velocity)
        rel = f_now.members[:, :2] - LASER.world_pose(pose)[:2]
        bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - pose[2]))))
        in_view = bool(np.all(bearing <= LASER.fov / 2))
        seen_once |= in_view
        kept &= in_view or not seen_once
        if z_max is None and feat.z_h > 0:
            z_max = float(np.hypot(feat.x_h, feat.z_h))
        out = law(feat, z_max)
        u = ROBOT.limits.clamp(out.u, u, DT)
        pose = ROBOT.integrate(pose, u, DT)
        d = float(footprint_distance(pose, ROBOT.footprint, f_now.o_center[None, :])[0])
        clear = min(clear, d - f_now.o_radius if d > 0 else -f_now.o_radius)
    return pose, feat, mp, clear, kept


def orbit(lam=0.1):
    return lambda f, z_max: group_orbit(f, LASER, GroupOrbitParams(lam=lam))


def stack(params):
    return lambda f, z_max: group_joining_stack(f, LASER, z_max, params)


def joined(pose, feat, mp) -> bool:
    return bool(np.hypot(*(pose[:2] - mp.pose[:2])) <= 0.1 and np.degrees(abs(np.arctan2(feat.x_h, feat.z_h))) <= 5.0)


def table_starts(n):
    f, mp = formation()
    return starts_around(f, mp, np.random.default_rng(61), 12)[:n]


@pytest.mark.parametrize("start", table_starts(12)[[0, 1, 9]])  # 9: the group at the edge of view
def test_orbit_joins_without_entering_the_o_space(start):
    pose, feat, mp, clear, kept = drive(start, orbit())
    assert joined(pose, feat, mp)
    e = np.abs(feat.error())
    assert np.all(e <= np.array([0.091, 0.066, 0.089]) / 2)  # half of Table 6.1's mean errors
    assert clear > 0.0
    assert kept


def test_printed_law_does_not_join():
    """(6.13) as printed (minus sign, image-segment row, eigenbasis inverse): no start joins;
    where its ramps exist it runs away from the group or stalls beside it."""
    f, _ = formation()
    for start in table_starts(3):
        try:
            pose, feat, mp, _, _ = drive(start, stack(PRINTED_STACK), duration=40.0)
        except ValueError:  # Z_max <= 4 Z_h*: (6.14)'s ramps do not exist
            continue
        assert not joined(pose, feat, mp)


def test_corrected_stack_settles_beside_the_pair():
    """With every correction the law is stable but still ends beside the pair, not at the
    meeting point: forward speed moves only Z_h (6.4.3)."""
    start = table_starts(1)[0]
    f, _ = formation()
    pose, feat, mp, clear, _ = drive(start, stack(GroupStackParams()), duration=100.0)
    assert not joined(pose, feat, mp)
    assert abs(feat.x_h) > 0.3 and clear > 0.0
    assert np.hypot(*(pose[:2] - f.o_center)) < np.hypot(*(start[:2] - f.o_center))  # did not diverge


def _features_with_task2_only():
    """A pose far beyond Z_max (h_Zh = 0) facing V_i (h_Xh = 0): only task 2 acts."""
    f, mp = formation()
    xy = np.array([3.5, 5.5])
    to_v = f.focus - xy
    feat = group_features(np.array([*xy, np.arctan2(to_v[1], to_v[0])]), LASER, f, mp)
    assert abs(feat.x_h) < 1e-9
    return feat


def test_minus_sign_makes_task_two_unstable():
    """With only task 2 active, e2 must decrease: the print's minus before J2^(P+) makes e2
    e2_dot > 0, the plus of [MC07] makes it negative (rates from the true L_h Jacobian)."""
    from qpctl.features.group import group_jacobian

    feat = _features_with_task2_only()
    z_max = 0.9 * feat.z_h  # the group is beyond Z_max: h_Zh = 0
    e2 = feat.l_h - feat.l_star
    J2 = group_jacobian(feat, LASER)[2]
    plus = group_joining_stack(feat, LASER, z_max, GroupStackParams(open_loop=False))
    minus = group_joining_stack(feat, LASER, z_max, GroupStackParams(open_loop=False, plus_sign=False))
    assert np.allclose(plus.h, 0.0, atol=0.05) and e2 < -0.05
    assert e2 * (J2 @ plus.u) < 0 < e2 * (J2 @ minus.u)


def test_printed_length_row_has_v_term():
    """Row 3 of (6.6) makes the stack drive forward to change L_h, which the metric L_h does not
    allow: the printed row predicts an L_h rate from v alone, the true one predicts none."""
    from qpctl.features.group import group_jacobian, group_jacobian_printed

    feat = _features_with_task2_only()
    assert abs(group_jacobian_printed(feat, LASER)[2, 0]) > 1e-3
    assert group_jacobian(feat, LASER)[2, 0] == 0.0


def test_eigenbasis_inverse_unbounded_damped_bounded():
    """J2^(P+) through P's eigenbasis grows like 1/|J2 u_k| for a fractional eigenvector u_k;
    P damped_pinv(J2 P) stays below |P| / (2 damping)."""
    U = np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    P = U @ np.diag([0.5, 1.0]) @ U.T
    norms = []
    for eps in (1e-2, 1e-4, 1e-6):
        J2 = (eps * U[:, 1] + U[:, 0] * 0.0)[None, :]
        norms.append((np.linalg.norm(continuous_pinv_projected(J2, P)), np.linalg.norm(P @ damped_pinv(J2 @ P, 0.05))))
    eig, damp = np.array(norms).T
    assert eig[2] > 1e5 and eig[2] > 100 * eig[0]
    assert np.all(damp <= np.linalg.norm(P, 2) / (2 * 0.05) + 1e-9)


def test_ramps_need_z_max_above_four_z_star():
    feat = _features_with_task2_only()
    z = feat.z_star
    with pytest.raises(ValueError):
        group_activations(feat, 3.5 * z, GroupStackParams(ramp_floor=False))
    h = group_activations(feat, 3.5 * z, GroupStackParams())
    assert np.all((0 <= h) & (h <= 1))
    assert group_activations(feat, None, PRINTED_STACK)[0] == 0.0  # before the first sighting


def test_open_loop_turns_toward_a_group_behind():
    """The group behind the sensor (Z_h < 0): the corrected stack turns toward it; without the
    open-loop move the X_h task settles with X_h = 0 and the group behind (the wrong solution)."""
    start = np.array([0.0, 4.0, np.pi / 2 + 0.4])  # V_i behind-right of the chair
    law = GroupStackParams()
    pose, feat, *_ = drive(start, stack(law), duration=8.0)
    assert feat.z_h > 0
    pose, feat, *_ = drive(start, stack(GroupStackParams(open_loop=False)), duration=40.0)
    assert feat.z_h < 0


@pytest.mark.parametrize("lam", [0.1, 1.0])
def test_gain_robustness(lam):
    """6.5.2: orders of magnitude in lambda change the time, not the result (0.01 runs in the
    script: it needs some 400 s)."""
    start = np.array([3.0, 5.0, -2.5])
    pose, feat, mp, clear, _ = drive(start, orbit(lam), duration=100.0 if lam < 1 else 40.0)
    assert joined(pose, feat, mp) and clear > 0


def test_moving_group_is_followed():
    """6.5.3: the pair walks at 0.1 m/s at -135 degrees; the chair ends within 0.3 m of the
    moving meeting point."""
    v = 0.1 * np.array([np.cos(np.deg2rad(-135)), np.sin(np.deg2rad(-135))])
    pose, feat, mp, clear, _ = drive(np.array([3.0, 5.0, -2.5]), orbit(), duration=80.0, velocity=v)
    assert np.hypot(*(pose[:2] - mp.pose[:2])) < 0.3 and clear > 0


@pytest.mark.parametrize("n", [3, 4])
def test_circular_groups(n):
    ang = np.deg2rad({3: [200, 270, 340], 4: [180, 240, 300, 0]}[n])
    members = np.column_stack([0.8 * np.cos(ang), 0.8 * np.sin(ang), ang + np.pi])
    f, mp = formation(members)
    start = starts_around(f, mp, np.random.default_rng(100 + n), 1)[0]
    pose, feat, mp, clear, kept = drive(start, orbit(), members=members)
    assert joined(pose, feat, mp) and clear > 0 and kept


def group_qp_levels(u_r, people, people_velocity, o_space):
    """The qp mode's stack from its terms (qpctl.modes.group, without the laser's walls)."""
    params = GroupJoiningParams().social
    return group_levels(u_r, [intimate_rows(people, people_velocity, params), o_space_rows(o_space, None, params)])


def test_qp_returns_the_law_when_nothing_binds():
    f, mp = formation()
    feat = group_features(np.array([3.0, 5.0, -2.5]), LASER, f, mp)
    u_r = group_orbit(feat, LASER).u
    far = disc_clearance(ROBOT.footprint, np.array([[8.0, 8.0]]), 0.0)
    o = disc_clearance(ROBOT.footprint, to_robot_frame(LASER, feat.o_center), feat.o_radius)
    res = solve_hqp(group_qp_levels(u_r, far, np.zeros((1, 2)), o), [-1, -1], [1, 1])
    np.testing.assert_allclose(res.u, u_r, atol=1e-8)


def test_qp_barrier_slows_for_a_person_ahead():
    """A person 0.3 m beyond the intimate zone straight ahead: the law asks for 0.5 m/s, the QP
    keeps d_dot >= -gamma (d - d_safe)."""
    people = disc_clearance(ROBOT.footprint, np.array([[0.85 + 0.8, 0.0]]), 0.0)
    u_r = np.array([0.5, 0.0])
    res = solve_hqp(group_qp_levels(u_r, people, np.zeros((1, 2)), None), [-1, -1], [1, 1])
    d_dot = people.grad[0] @ res.u
    assert d_dot >= -1.0 * (people.d[0] - 0.5) - 1e-9
    assert res.u[0] == pytest.approx(0.3, abs=1e-6)


def test_controller_turns_while_the_group_is_not_seen_and_faults_printed_ramps():
    ctrl = SharedController(ControllerConfig(task="group_joining", mode="autonomous", group=GroupJoiningParams()))
    cmd = ctrl.step(Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, group=None))
    assert "group_not_seen" in cmd.faults and cmd.u[0] == 0.0 and cmd.u[1] > 0.0
    printed = SharedController(ControllerConfig(task="group_joining", mode="autonomous",
                                                group=GroupJoiningParams(law="printed", laser=LASER)))
    f, mp = formation()
    feat = group_features(np.array([0.0, 2.9, -np.pi / 2]), LASER, f, mp)  # Z_max < 4 Z_h*
    cmd = printed.step(Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, group=feat))
    assert "group_ramps_undefined" in cmd.faults and np.allclose(cmd.u, 0.0)


def test_open_loop_moves_for_singular_and_behind_starts():
    """6.5.1: on the pair's line facing them (L_h = 0) the stack turns open loop; 6.4.3: with the
    meeting point behind the group it leaves (6.13) for the orbit until it is in front."""
    f, mp = formation()
    for pose in ([-3.0, 0.0, 0.0], [3.0, 0.0, np.pi]):  # on the line from either end
        singular = group_features(np.array(pose), LASER, f, mp)
        assert singular.l_h < 1e-9 and abs(singular.x_h) > 0.1
        out = group_joining_stack(singular, LASER, None, GroupStackParams())
        assert out.move == "singular" and out.u[0] == 0.0
        assert out.u[1] * singular.x_h < 0  # it turns toward the focus point's side, as toward the group
    behind = group_features(np.array([0.0, -3.0, np.pi / 2]), LASER, f, mp)
    out = group_joining_stack(behind, LASER, 3.0, GroupStackParams())
    assert out.move == "around_group"
    np.testing.assert_allclose(out.u, group_orbit(behind, LASER).u)
    front = group_features(np.array([0.0, 4.0, -np.pi / 2]), LASER, f, mp)
    assert group_joining_stack(front, LASER, 3.3, GroupStackParams()).move == "closed_loop"


def test_orbit_at_the_meeting_point_with_a_residual_bearing_turns_to_face_the_group():
    """Reached with a bearing beta of 1 mrad left over (a constraint of the QP form delayed the
    approach), the meeting point's heading target used to be tilted by atan(k_beta rho beta /
    nu), 4 degrees here, beyond the 5-degree join once the sensor's offset is added; the
    unicycle, unable to move sideways, stopped there. Within ``align`` of the meeting point the
    target is now V_i itself: driving on from there, the chair ends facing the group."""
    f, mp = formation()
    focus = mp.focus
    axis = mp.pose[:2] - focus
    rho_g, beta = np.hypot(*axis), 1e-3
    rot = np.array([[np.cos(beta), -np.sin(beta)], [np.sin(beta), np.cos(beta)]])
    position = focus + rot @ axis
    heading = np.arctan2(*(focus - position)[::-1])
    start = np.array([*position, heading])
    pose, feat, mp_end, *_ = drive(start, orbit(), duration=60.0)
    assert joined(pose, feat, mp_end)
    assert np.degrees(abs(np.arctan2(feat.x_h, feat.z_h))) < 1.0
    assert rho_g > 1.0  # (the amplification k_beta rho / nu is some 40 here)
