"""The `qp` mode of every task: chapter 8's guideline order as levels (limits, distance
constraints, the task's constraints, the sharing of (7.7)).

What must hold:
* with no constraint binding it is (7.7) exactly: (I - A) v_op + A v_r;
* it is continuous in A, in particular as A leaves 0 (a weighted track of v_r above the user's
  would be met exactly for any A > 0 and jump there);
* in closed loop, in true geometry, the distance constraints hold where the user drives into
  the danger: the footprint never touches a doorpost, and never enters a person's intimate zone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpctl.sharing import linear_blend
from qpctl.sharing import qp_guideline
from qpctl.controller import INTIMATE_ZONE, ControllerConfig, Observation, SharedController
from qpctl.features.corridor import CorridorFeatures
from qpctl.frames import Mount
from qpctl.robots import Unicycle
from qpctl.task import barrier_constraint
from sim.geometry import footprint_world, polygon_point_distance
from sim.sensors import corridor_features, doorpost_feature

N = 2000
WIDE = (np.array([-50.0, -50.0]), np.array([50.0, 50.0]))
vel = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.tuples(vel, vel).map(np.array)
unit = st.floats(0.0, 1.0)


@settings(deadline=None, max_examples=N)
@given(v_op=vec, v_r=vec, A=st.tuples(unit, unit).map(np.array), metric=st.sampled_from([None, np.array([10.0, 1.0])]))
def test_guideline_is_7_7_when_no_constraint_binds(v_op, v_r, A, metric):
    far = barrier_constraint("far", [5.0], [[1.0, 0.3]], 0.05, 2.0)  # 1 m/s of margin at least
    r = qp_guideline([far], [], v_op, v_r, A, *WIDE, metric)
    assert r.ok
    assert np.max(np.abs(r.u - linear_blend(v_op, v_r, A))) <= 1e-7


@settings(deadline=None, max_examples=N)
@given(v_op=vec, v_r=vec, a=unit, eps=st.floats(1e-9, 1e-3), row=st.tuples(vel, vel), bound=vel)
def test_guideline_is_continuous_as_the_assistance_leaves_zero(v_op, v_r, a, eps, row, bound):
    """Even with a binding constraint above it, the command at A = eps is within a constant
    times eps of the command at A = 0 (the sharing level's optimum is Lipschitz in A)."""
    wall = barrier_constraint("wall", [0.1 + bound], [row], 0.05, 2.0)
    A0 = np.array([0.0, a])
    u0 = qp_guideline([wall], [], v_op, v_r, A0, *WIDE).u
    u1 = qp_guideline([wall], [], v_op, v_r, A0 + np.array([eps, 0.0]), *WIDE).u
    assert np.linalg.norm(u1 - u0) <= 10.0 * eps * (1.0 + np.linalg.norm(v_r - v_op)) + 1e-7


def _closed_loop(config: ControllerConfig, pose, observe, v_user, steps: int):
    robot, ctrl = Unicycle(), SharedController(config)
    poses = [np.asarray(pose, dtype=float)]
    for k in range(steps):
        t = k * config.dt
        cmd = ctrl.step(observe(t, poses[-1], v_user))
        assert not cmd.faults or set(cmd.faults) <= {"doorpost_not_seen", "corridor_features_lost"}, cmd.faults
        poses.append(robot.integrate(poses[-1], cmd.u, config.dt))
    return np.array(poses)


@pytest.mark.parametrize("mode", ["qp", "qp_mpc"])
def test_doorway_qp_keeps_the_footprint_off_a_doorpost_the_user_drives_at(mode):
    """A user who drives straight with the doorpost just inside the footprint's path: with
    `none` the chair hits it; with `qp` (the barrier d_dot >= -gamma (d - d_safe)) and `qp_mpc`
    (its distance rows) it does not, although the post leaves the door camera's view as the
    chair comes alongside it: both keep it in memory."""
    mount = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88, fov=np.deg2rad(100.0))
    post = np.array([2.5, -0.34])  # the footprint spans y in [-0.35, 0.35]; the camera sits at y = -0.32
    footprint = Unicycle().footprint

    def observe(t, pose, v_user):
        f = doorpost_feature(pose, mount, post)
        return Observation(t=t, v_op=np.array(v_user), joystick_t=t, doorposts=(f,))

    clearances = {}
    for m in ("none", mode):
        cfg = ControllerConfig(task="doorway_passing", mode=m, door_mount=mount)
        poses = _closed_loop(cfg, [0.0, 0.0, 0.0], observe, [0.6, 0.0], 120)
        clearances[m] = min(polygon_point_distance(footprint_world(p, footprint.corners()), post) for p in poses)
    assert clearances["none"] == 0.0  # the post is inside the footprint at some tick (0: unsigned)
    assert clearances[mode] >= cfg.wall_safe - 0.01


def test_navigation_qp_never_enters_the_intimate_zone_of_a_person_ahead():
    """A person stands on the centre line; the user drives at them with the route follower's
    v_r also straight (nothing in (7.7) steers around people). The people barrier stops the
    chair outside the 0.45 m zone; the analytic blend drives into it."""
    person = np.array([4.0, 0.0])
    mount = ControllerConfig().corridor_mount
    footprint = Unicycle().footprint

    def observe(t, pose, v_user):
        c, s = np.cos(pose[2]), np.sin(pose[2])
        rel = person - pose[:2]
        local = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
        return Observation(t=t, v_op=np.array(v_user), joystick_t=t, v_r=np.array(v_user), danger_distance=np.inf,
                           corridor=corridor_features(pose, mount, 1.8), people=np.array([[*local, 0.0, 0.0]]))

    gaps = {}
    for mode in ("analytic", "qp"):
        cfg = replace(ControllerConfig(task="navigation", mode=mode), danger_min=0.05, danger_max=0.5)
        poses = _closed_loop(cfg, [0.0, 0.0, 0.0], observe, [0.5, 0.0], 200)
        gaps[mode] = min(polygon_point_distance(footprint_world(p, footprint.corners()), person) for p in poses)
    assert gaps["analytic"] < INTIMATE_ZONE
    assert gaps["qp"] >= INTIMATE_ZONE - 0.01


def test_a_remembered_doorpost_moves_with_the_chair_through_safe_stops():
    """The doorpost seen once is carried by odometry on every tick, also on ticks that end in
    the safe command (here a stale joystick while the chair brakes from 0.8 m/s): afterwards
    the remembered point is the true one in F_r, to rounding."""
    mount = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88, fov=np.deg2rad(100.0))
    post = np.array([2.5, -0.8])  # within obstacle_memory (3 m) from the start
    robot, ctrl = Unicycle(), SharedController(ControllerConfig(task="doorway_passing", mode="qp", door_mount=mount))
    pose = np.zeros(3)
    for k in range(40):
        t = k * 0.05
        seen = (doorpost_feature(pose, mount, post),) if k == 0 else ()
        sampled = min(t, 1.2)  # the joystick stops reporting at 1.2 s: safe stops 0.5 s later
        cmd = ctrl.step(Observation(t=t, v_op=np.array([0.8, 0.1]), joystick_t=sampled, doorposts=seen))
        assert ("stale_joystick" in cmd.faults) == (t - sampled > ctrl.config.joystick_timeout)
        pose, last = robot.integrate(pose, cmd.u, 0.05), pose
    pose = last  # the memory is carried at the start of each tick: it is at the last tick's pose
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rel = post - pose[:2]
    remembered = ctrl.recipe.posts.points()
    assert remembered[0] == pytest.approx([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]], abs=1e-9)


def test_navigation_qp_keeps_a_person_walking_at_the_chair_out_of_the_intimate_zone():
    """The person barrier accounts for the person's own approach speed (n . c_dot)."""
    mount = ControllerConfig().corridor_mount
    footprint = Unicycle().footprint
    start, vel = np.array([5.0, 0.0]), np.array([-0.3, 0.0])

    def observe(t, pose, v_user):
        person = start + vel * t
        c, s = np.cos(pose[2]), np.sin(pose[2])
        rel = person - pose[:2]
        local = [c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]]
        v_local = [c * vel[0] + s * vel[1], -s * vel[0] + c * vel[1]]
        return Observation(t=t, v_op=np.array(v_user), joystick_t=t, v_r=np.array(v_user), danger_distance=np.inf,
                           corridor=corridor_features(pose, mount, 1.8), people=np.array([[*local, *v_local]]))

    cfg = replace(ControllerConfig(task="navigation", mode="qp"), danger_min=0.05, danger_max=0.5)
    poses = _closed_loop(cfg, [0.0, 0.0, 0.0], observe, [0.3, 0.0], 100)
    gaps = [polygon_point_distance(footprint_world(p, footprint.corners()), start + vel * k * cfg.dt)
            for k, p in enumerate(poses[:-1])]
    assert min(gaps) >= INTIMATE_ZONE - 0.02


@pytest.mark.parametrize("mode", ["qp", "qp_mpc"])
def test_corridor_walls_hold_while_the_features_are_lost(mode):
    """The chair heads for the right wall and the camera loses the corridor after 0.5 s (it
    faces the wall): the wall rows stay, from the last pose the features gave, carried by
    odometry, while the user keeps driving at the wall."""
    cfg = ControllerConfig(task="corridor_following", mode=mode)
    mount, footprint, width = cfg.corridor_mount, Unicycle().footprint, cfg.corridor_assist.width

    def observe(t, pose, v_user):
        f = corridor_features(pose, mount, width) if t < 0.5 else CorridorFeatures.not_seen()
        return Observation(t=t, v_op=np.array(v_user), joystick_t=t, corridor=f)

    poses = _closed_loop(cfg, [0.0, 0.0, -0.4], observe, [0.6, -0.3], 100)  # 0.25 m from the wall
    corners = [footprint_world(p, footprint.corners()) for p in poses]
    assert min(width / 2 + c[:, 1].min() for c in corners) >= cfg.wall_safe - 0.01
