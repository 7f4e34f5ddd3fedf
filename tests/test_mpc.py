"""Tests for qpctl.mpc, the qp_mpc mode (receding-horizon shared control).

What must hold (issue 3, ARCHITECTURE.md "The QP form"):

* the applied u_0 always lies in level 0 (velocity box and rate box around u_prev, or the
  fallback move toward the box), to 1e-9, and the whole plan keeps the horizon's hard bounds;
* with no danger (A = 0) and nothing near, the user has full control: u_0 = v_op clipped to
  level 0; with A and nothing near, u_0 is the (7.7) sharing (I - A) v_op + A v_r;
* the linearised distance rows keep the true footprint off the walls in closed loop, for a
  user who drifts into the wall, even with the robot's own task switched off (A = 0); off a
  post met head-on at v_max (a horizon of at least v_max / (2 dv_max) sees it in time); and
  out of a walking person's intimate zone, the person extrapolated at constant velocity;
* the model is the exact unicycle (1.1)-(1.2) of qpctl.robots, and every Jacobian (one step,
  condensed horizon, distance rows) matches finite differences of independent numpy code and
  casadi's own differentiation of the whole rollout;
* a failed solve gives the safe command and a fault, never an exception; same inputs, same output.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import qpctl.mpc as mpc
from qpctl.controller import ControllerConfig, Observation, SharedController
from qpctl.features.doorpost import doorpost_points
from qpctl.frames import Mount
from qpctl.robots import Footprint, Limits, Unicycle
from sim import sensors
from sim.config import ConfigError, load_scenario
from sim.geometry import footprint_world, polygon_point_distance
from sim.runner import prepare, simulate

from fd import close

REPO = Path(__file__).resolve().parents[1]
DRIFT = REPO / "configs" / "scenarios" / "assisted_corridor_drift.yaml"
TOL = 1e-9
DT = 0.05
PARAMS = mpc.MPCParams()
ROBOT = Unicycle()
LIMITS = (
    ROBOT.limits,
    Limits(np.array([-0.5, -0.8]), np.array([1.2, 0.8]), np.array([1.0, 3.0])),
    Limits(np.array([0.0, -1.5]), np.array([0.4, 1.5]), np.array([0.3, 1.0])),
)
# the casadi model is built once per limit set: building it is the slow part (tens of ms)
HORIZONS = tuple(mpc.RecedingHorizon(PARAMS, lim, ROBOT.footprint) for lim in LIMITS)
EPS = 1e-6  # central differences: truncation ~1e-12 |f'''|, rounding ~1e-10

finite = st.floats(-2.0, 2.0, allow_nan=False)


def corridor(width: float) -> mpc.Surroundings:
    return mpc.Surroundings(np.array([[0.0, -1.0, -width / 2], [0.0, 1.0, -width / 2]]), np.zeros((0, 2)))


def rollout(x0: np.ndarray, U: np.ndarray, dt: float) -> np.ndarray:
    """x_1..x_N with qpctl.robots' own exact integration (numpy, independent of casadi)."""
    xs, x = [], np.asarray(x0, float)
    for u in U:
        x = ROBOT.integrate(x, u, dt)
        xs.append(x)
    return np.array(xs)


def distances(X: np.ndarray, env: mpc.Surroundings, footprint: Footprint, discs: int, dt: float = DT) -> np.ndarray:
    """The distance rows of each state x_{k+1}, from sim.geometry's placement of the footprint,
    the points moved to where they are at (k + 1) dt."""
    centres, radius = mpc.footprint_discs(footprint, discs)
    vel = np.zeros_like(env.points) if env.velocities is None else env.velocities
    margins = np.zeros(len(env.points)) if env.margins is None else env.margins
    rows = []
    for k, x in enumerate(X):
        corners = footprint_world(x, footprint.corners())
        for n_x, n_y, c in env.walls:
            rows.extend(corners @ np.array([n_x, n_y]) - c)
        world = footprint_world(x, centres)
        for p, v, m in zip(env.points, vel, margins):
            rows.extend(np.hypot(*(p + (k + 1) * dt * v - world).T) - radius - m)
    return np.array(rows)


def unwrap(X: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Headings of X made continuous with reference (integrate wraps to (-pi, pi])."""
    X = X.copy()
    X[..., 2] = reference[..., 2] + np.arctan2(np.sin(X[..., 2] - reference[..., 2]), np.cos(X[..., 2] - reference[..., 2]))
    return X


# -- level 0 ------------------------------------------------------------------------------------
@st.composite
def tick(draw):
    which = draw(st.integers(0, len(LIMITS) - 1))
    lim = LIMITS[which]
    # u_prev inside, near and far outside the velocity box (the fallback move of level 0)
    u_prev = np.array([draw(st.floats(lim.u_min[i] - 1.5, lim.u_max[i] + 1.5)) for i in range(2)])
    width = draw(st.floats(1.0, 4.0))
    y = draw(st.floats(-width / 2, width / 2))
    x0 = np.array([0.0, y, draw(st.floats(-np.pi, np.pi))])
    walls = draw(st.booleans())
    n_pts = draw(st.integers(0, PARAMS.max_points))
    points = np.array([[draw(st.floats(-3, 3)), draw(st.floats(-3, 3))] for _ in range(n_pts)]).reshape(n_pts, 2)
    moving = draw(st.booleans())
    velocities = np.array([[draw(finite), draw(finite)] for _ in range(n_pts)]).reshape(n_pts, 2) if moving else None
    margins = np.array([draw(st.floats(0.0, 0.5)) for _ in range(n_pts)]) if moving else None
    env = mpc.Surroundings(corridor(width).walls if walls else np.zeros((0, 3)), points, velocities, margins)
    target = np.array([draw(finite), draw(finite)])
    previous = None
    if draw(st.booleans()):
        previous = np.array([[draw(finite), draw(finite)] for _ in range(PARAMS.horizon)])
    dt = draw(st.floats(0.01, 0.1))
    return which, x0, target, u_prev, dt, env, previous


@settings(max_examples=2000)
@given(tick())
def test_u0_in_level0_and_plan_in_the_horizon_bounds(case):
    which, x0, target, u_prev, dt, env, previous = case
    lim = LIMITS[which]
    r = HORIZONS[which].solve(x0, target, u_prev, dt, env, previous)
    assert r.ok, r.status
    lo, hi = lim.level0_box(u_prev, dt)
    assert np.all(r.u >= lo - TOL) and np.all(r.u <= hi + TOL), (r.u, lo, hi)
    assert r.bound_error <= TOL  # the solver's own u_0, before the exact clip
    blo, bhi = mpc.horizon_boxes(lim, u_prev, dt, PARAMS.horizon)
    assert np.all(r.plan >= blo - TOL) and np.all(r.plan <= bhi + TOL)
    assert np.all(np.abs(np.diff(r.plan, axis=0)) <= lim.du_max * dt + TOL)
    # every distance row, kept or dropped as unable to bind, holds at the plan up to its slack
    ubar = mpc.shifted_plan(previous, target, blo, bhi)
    _, _, D, JD = HORIZONS[which].linearise(x0, ubar, dt, env)
    assert np.all(D + JD @ (r.plan - ubar).ravel() >= PARAMS.d_safe - r.slack - TOL)


def test_fallback_when_u_prev_is_far_outside_the_box():
    """u_prev 1 m/s above v_max and 3 rad/s below omega_min: u_0 is the fallback point (one rate step toward the box), and
    the horizon's boxes keep approaching the box at the rate limit, so the QP stays feasible."""
    lim = ROBOT.limits
    u_prev = np.array([2.0, -4.0])
    r = HORIZONS[0].solve(np.zeros(3), np.zeros(2), u_prev, DT, mpc.Surroundings.none())
    assert r.ok
    np.testing.assert_allclose(r.u, u_prev + np.array([-1.0, 1.0]) * lim.du_max * DT, atol=1e-12)
    lo, hi = mpc.horizon_boxes(lim, u_prev, DT, PARAMS.horizon)
    steps = np.arange(1, PARAMS.horizon + 1)
    # v needs 34 steps of 0.03 m/s, omega 30 of 0.1 rad/s: neither reaches the box in 20
    np.testing.assert_allclose(lo, np.column_stack([2.0 - 0.03 * steps, -4.0 + 0.1 * steps]), atol=1e-12)
    np.testing.assert_array_equal(lo, hi)
    np.testing.assert_allclose(r.plan, lo, atol=1e-12)


def test_reachable_is_the_rate_limited_recursion():
    rng = np.random.default_rng(1)
    lo, hi = rng.uniform(-1, 0, (20, 2)), rng.uniform(0, 1, (20, 2))
    step = np.array([0.03, 0.1])
    rlo, rhi = mpc.reachable(lo, hi, step)
    want_lo, want_hi = lo.copy(), hi.copy()
    for k in range(1, 20):
        want_lo[k] = np.maximum(lo[k], want_lo[k - 1] - step)
        want_hi[k] = np.minimum(hi[k], want_hi[k - 1] + step)
    np.testing.assert_allclose(rlo, want_lo, atol=1e-15)
    np.testing.assert_allclose(rhi, want_hi, atol=1e-15)


def test_horizon_boxes_inside_the_velocity_box():
    """From u_prev inside the box: level 0 first, then the velocity box (the rate rows do the rest)."""
    lim = ROBOT.limits
    lo, hi = mpc.horizon_boxes(lim, np.array([1.0, 0.0]), DT, PARAMS.horizon)
    np.testing.assert_array_equal(np.vstack([lo[0], hi[0]]), np.vstack(lim.level0_box(np.array([1.0, 0.0]), DT)))
    assert np.all(lo[1:] == lim.u_min) and np.all(hi[1:] == lim.u_max)


# -- full control and the (7.7) sharing ---------------------------------------------------------
@settings(max_examples=400)
@given(st.floats(-1.0, 1.5), st.floats(-1.5, 1.5), st.floats(-0.5, 1.2), st.floats(-1.5, 1.5),
       st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.booleans())
def test_no_danger_far_from_walls_gives_the_user_full_control(v, w, pv, pw, y, th, warm):
    """A = 0 in a 10 m wide corridor: every distance row is slack, and u_0 = v_op clipped to
    level 0 (per component: the rate term only acts inside the horizon)."""
    v_op, u_prev = np.array([v, w]), np.array([pv, pw])
    h = HORIZONS[0]
    previous = np.tile(u_prev, (PARAMS.horizon, 1)) if warm else None
    r = h.solve(np.array([0.0, y, th]), v_op, u_prev, DT, corridor(10.0), previous)
    assert r.ok and r.slack == 0.0
    np.testing.assert_allclose(r.u, ROBOT.limits.clamp(v_op, u_prev, DT), atol=TOL)


@settings(max_examples=200)
@given(st.floats(0.0, 0.8), st.floats(-0.5, 0.5), st.floats(0.0, 0.8), st.floats(-0.5, 0.5),
       st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_with_nothing_near_u0_is_the_linear_sharing(v, w, vr, wr, a_v, a_w):
    """(7.7): u = (I - A) v_op + A v_r when no bound is active (u_prev at that command)."""
    A = np.array([a_v, a_w])
    t = (1 - A) * np.array([v, w]) + A * np.array([vr, wr])
    r = HORIZONS[0].solve(np.zeros(3), t, t, DT, corridor(10.0))
    np.testing.assert_allclose(r.u, t, atol=TOL)
    np.testing.assert_allclose(r.plan, np.tile(t, (PARAMS.horizon, 1)), atol=1e-7)


def test_controller_no_danger_passes_the_users_command():
    """Through SharedController: centred in a wide corridor the clearance is far above
    wall_danger, so A = 0 and the chair does what the (level-0-limited) user says."""
    cfg = ControllerConfig(mode="qp_mpc", corridor_assist=replace(ControllerConfig().corridor_assist, width=10.0))
    ctrl = SharedController(cfg)
    mount = cfg.corridor_mount
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(60):
        v_op = np.array([0.6, 0.3 * np.sin(0.2 * k)])
        obs = Observation(t=k * DT, v_op=v_op, joystick_t=k * DT, corridor=sensors.corridor_features(pose, mount, 10.0))
        u_prev = ctrl.u_prev.copy()
        cmd = ctrl.step(obs)
        assert not cmd.faults
        np.testing.assert_allclose(cmd.assist, 0.0)
        np.testing.assert_allclose(cmd.u, ROBOT.limits.clamp(cmd.v_op, u_prev, DT), atol=TOL)
        pose = ROBOT.integrate(pose, cmd.u, DT)


# -- closed loop: the walls -----------------------------------------------------------------------
def run_drift(mode: str, controller: dict | None = None, duration: float = 30.0):
    scn, base = load_scenario(DRIFT)
    scn = scn.model_copy(update={"duration": duration, "controller": {**scn.controller, **(controller or {})}})
    return simulate(prepare(scn, base, mode))


def test_wall_rows_keep_a_drifting_user_off_the_wall():
    """The drifting user alone hits the wall; with qp_mpc and the robot's own task off
    (A = 0 unless the clearance is below 1 um), only the linearised distance rows act, and the
    true footprint never comes closer than d_safe (the model is exact: no calibration error)."""
    alone = run_drift("none")
    assert alone.result["metrics"]["collisions"] > 0
    run = run_drift("qp_mpc", {"wall_danger": [0.0, 1e-6]})
    m = run.result["metrics"]
    assert m["collisions"] == 0 and m["bound_violations"] == 0
    assert m["min_clearance"] >= PARAMS.d_safe - 1e-6
    assert np.max(run.rows["alpha_omega"]) < 1e-9  # nothing but the distance rows acted
    assert not any(f and "qp_mpc" in f for f in run.rows["faults"])


def test_default_qp_mpc_run_reaches_the_goal_without_faults():
    m = run_drift("qp_mpc", duration=60.0).result["metrics"]
    assert m["collisions"] == 0 and m["bound_violations"] == 0 and m["reached_goal"]
    assert m["min_clearance"] > PARAMS.d_safe


def head_on(params: mpc.MPCParams, speed: float, offset: float) -> float:
    """A user holding (speed, 0) straight at a post 4 m ahead (offset sideways); the post is
    given to the QP in the robot frame each tick, as the true geometry places it. Returns the
    smallest true distance from the footprint to the post."""
    h = mpc.RecedingHorizon(params, ROBOT.limits, ROBOT.footprint)
    pose, post = np.zeros(3), np.array([4.0, offset])
    u, plan, closest = np.array([speed, 0.0]), None, np.inf
    for _ in range(160):
        c, s = np.cos(pose[2]), np.sin(pose[2])
        local = np.array([[c, s], [-s, c]]) @ (post - pose[:2])
        r = h.solve(np.zeros(3), np.array([speed, 0.0]), u, DT, mpc.Surroundings(np.zeros((0, 3)), local[None]), plan)
        assert r.ok
        u, plan = r.u, r.plan
        pose = ROBOT.integrate(pose, u, DT)
        closest = min(closest, polygon_point_distance(footprint_world(pose, ROBOT.footprint.corners()), post))
    return closest


@pytest.mark.parametrize("offset", [0.0, 0.2])
def test_point_rows_stop_or_steer_the_chair_before_a_post(offset):
    """At v_max the braking distance is v^2 / (2 dv_max) = 0.83 m: the default horizon (N dt =
    1 s >= v_max / (2 dv_max)) sees the post in time and keeps d_safe; a 0.6 s horizon does not."""
    assert head_on(PARAMS, ROBOT.limits.u_max[0], offset) >= PARAMS.d_safe - 1e-9
    if offset == 0.0:
        assert head_on(replace(PARAMS, horizon=12), ROBOT.limits.u_max[0], offset) < PARAMS.d_safe


INTIMATE = 0.45  # m, the margin the navigation task keeps around people (Hall's intimate zone)


def crossing(moving: bool) -> float:
    """A user holding (0.8, 0) while a person 3 m ahead walks across the path at 0.5 m/s. The
    person reaches the QP as the laser gives it, (x, y, vx, vy) in the robot frame, and is put
    into the frame of x0 (here the world pose) by with_people. ``moving``: with the person's
    velocity (else as if standing). Returns the smallest true footprint distance to the person."""
    h = HORIZONS[0]
    pose, p, v = np.array([0.0, 0.3, 0.1]), np.array([3.0, -1.5]), np.array([0.0, 0.5])
    u, plan, closest = np.array([0.8, 0.0]), None, np.inf
    for _ in range(200):
        c, s = np.cos(pose[2]), np.sin(pose[2])
        R = np.array([[c, -s], [s, c]])
        person = np.concatenate([(p - pose[:2]) @ R, (v if moving else 0.0 * v) @ R])
        env = mpc.with_people(mpc.Surroundings.none(), person[None], pose, PARAMS.max_points, INTIMATE)
        r = h.solve(pose, np.array([0.8, 0.0]), u, DT, env, plan)
        assert r.ok
        u, plan = r.u, r.plan
        pose, p = ROBOT.integrate(pose, u, DT), p + v * DT
        closest = min(closest, polygon_point_distance(footprint_world(pose, ROBOT.footprint.corners()), p))
    return closest


def test_people_are_extrapolated_and_kept_out_of_the_intimate_zone():
    """With the person's velocity over the horizon the chair keeps intimate zone + d_safe; taken
    as standing (each tick's position held over the horizon) it cuts into the zone."""
    assert crossing(moving=True) >= INTIMATE + PARAMS.d_safe - 1e-6
    assert crossing(moving=False) < INTIMATE


def test_with_people_puts_the_robot_frame_rows_into_the_frame_of_x0():
    pose = np.array([1.0, -0.4, 0.7])
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    world = np.array([[3.0, 1.0, 0.2, -0.5], [1.5, -1.0, 0.0, 0.3], [9.0, 9.0, 0.0, 0.0]])
    local = np.hstack([(world[:, :2] - pose[:2]) @ R, world[:, 2:] @ R])
    env = mpc.with_people(corridor(1.8), local, pose, 2, INTIMATE)
    np.testing.assert_allclose(env.points, world[[1, 0], :2], atol=1e-12)  # the two nearest, nearest first
    np.testing.assert_allclose(env.velocities, world[[1, 0], 2:], atol=1e-12)
    np.testing.assert_array_equal(env.margins, [INTIMATE, INTIMATE])
    np.testing.assert_array_equal(env.walls, corridor(1.8).walls)


# -- the model and its Jacobians ------------------------------------------------------------------
STATES = [np.array([0.3, -0.2, 0.4]), np.array([-1.0, 0.5, -2.9]), np.array([0.0, 0.0, 3.1])]
INPUTS = [np.array([0.7, 0.0]), np.array([0.5, 1e-7]), np.array([-0.2, 0.9]), np.array([1.0, -1.0])]


@pytest.mark.parametrize("x", STATES)
@pytest.mark.parametrize("u", INPUTS)
def test_step_is_the_exact_unicycle_and_its_jacobians_match_finite_differences(x, u):
    step = mpc.build_step_function()
    f, A, B = (np.asarray(o) for o in step(x, u, DT))
    np.testing.assert_allclose(f.ravel(), unwrap(ROBOT.integrate(x, u, DT), f.ravel()), atol=1e-14)
    fd_A = np.column_stack([(unwrap(ROBOT.integrate(x + EPS * e, u, DT), f.ravel())
                             - unwrap(ROBOT.integrate(x - EPS * e, u, DT), f.ravel())) / (2 * EPS) for e in np.eye(3)])
    fd_B = np.column_stack([(ROBOT.integrate(x, u + EPS * e, DT) - ROBOT.integrate(x, u - EPS * e, DT)) / (2 * EPS)
                            for e in np.eye(2)])
    assert close(fd_A, A) and close(fd_B, B), (A, fd_A, B, fd_B)


def test_condensed_sensitivity_and_distance_rows_match_finite_differences_and_casadi():
    rng = np.random.default_rng(3)
    h = HORIZONS[0]
    n = PARAMS.horizon
    x0 = np.array([0.0, 0.35, -0.3])
    U = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(-1.0, 1.0, n)])
    env = mpc.Surroundings(corridor(1.8).walls, np.array([[1.5, -0.6], [2.0, 0.8]]),
                           np.array([[-0.5, 0.3], [0.0, 0.0]]), np.array([0.45, 0.0]))
    X, S, D, JD = h.linearise(x0, U, DT, env)
    np.testing.assert_allclose(X, unwrap(rollout(x0, U, DT), X), atol=1e-13)
    np.testing.assert_allclose(D, distances(X, env, ROBOT.footprint, PARAMS.discs), atol=1e-12)
    fd_S, fd_D = [], []
    for j in range(2 * n):
        e = np.zeros(2 * n)
        e[j] = EPS
        Xp, Xm = rollout(x0, U + e.reshape(n, 2), DT), rollout(x0, U - e.reshape(n, 2), DT)
        fd_S.append((unwrap(Xp, X) - unwrap(Xm, X)).ravel() / (2 * EPS))
        fd_D.append((distances(Xp, env, ROBOT.footprint, PARAMS.discs)
                     - distances(Xm, env, ROBOT.footprint, PARAMS.discs)) / (2 * EPS))
    S_flat = S.reshape(3 * n, 2 * n)
    assert close(np.column_stack(fd_S), S_flat)
    assert close(np.column_stack(fd_D), JD)
    # casadi's own reverse of the whole rollout (no step Jacobians, no numpy condensing)
    xs, Us = ca.SX.sym("x0", 3), ca.SX.sym("U", 2 * n)
    x, chain = xs, []
    for k in range(n):
        x = mpc._unicycle_step(x, Us[2 * k: 2 * k + 2], DT)
        chain.append(x)
    jac = ca.Function("rollout_jacobian", [xs, Us], [ca.jacobian(ca.vertcat(*chain), Us)])
    np.testing.assert_allclose(np.asarray(jac(x0, U.ravel())), S_flat, atol=1e-12)
    # the states are causal: u_k moves x_{k+1} and later states only
    for k in range(n):
        assert np.all(S[k][:, 2 * (k + 1):] == 0)


def test_linearised_rows_predict_the_true_distance_to_second_order():
    """The QP's rows are D + JD du: for a small input change the error is O(|du|^2)."""
    h = HORIZONS[0]
    n = PARAMS.horizon
    x0 = np.array([0.0, 0.3, -0.2])
    U = np.tile([0.6, -0.2], (n, 1))
    env = corridor(1.8)
    _, _, D, JD = h.linearise(x0, U, DT, env)
    errs = []
    for scale in (0.1, 0.05):
        du = scale * np.tile([0.2, 1.0], n)
        true = distances(rollout(x0, U + du.reshape(n, 2), DT), env, ROBOT.footprint, PARAMS.discs)
        errs.append(np.max(np.abs(D + JD @ du - true)))
    assert errs[1] < errs[0] / 3.0  # quadratic: halving du divides the error by about 4


def test_doorpost_points_match_the_true_geometry():
    """A doorpost seen by the true camera maps back to its world position."""
    mount = Mount(l=0.1, w=-0.3, h=0.5, theta=-0.8, fov=np.deg2rad(120))
    pose = np.array([1.0, 0.5, 0.3])
    posts = np.array([[2.5, -0.2], [2.0, -1.0]])
    feats = tuple(sensors.doorpost_feature(pose, mount, p, ident=i) for i, p in enumerate(posts))
    assert all(f.valid for f in feats)
    local = doorpost_points(feats, mount, 4)
    world = footprint_world(pose, local)
    order = np.argsort([f.r for f in feats])
    np.testing.assert_allclose(world, posts[order], atol=1e-12)
    assert doorpost_points(feats, mount, 1).shape == (1, 2)


def test_discs_cover_the_footprint():
    fp = ROBOT.footprint
    centres, radius = mpc.footprint_discs(fp, PARAMS.discs)
    g = np.stack(np.meshgrid(np.linspace(-fp.axle_from_rear, fp.length - fp.axle_from_rear, 61),
                             np.linspace(-fp.width / 2, fp.width / 2, 21)), -1).reshape(-1, 2)
    nearest = np.min(np.hypot(*(g[:, None, :] - centres[None]).transpose(2, 0, 1)), axis=1)
    assert np.all(nearest <= radius + 1e-12)


# -- faults, determinism, configuration -----------------------------------------------------------
def test_failed_solve_gives_the_safe_command_and_a_fault(monkeypatch):
    ctrl = SharedController(ControllerConfig(mode="qp_mpc"), ROBOT)
    ctrl.reset(np.array([0.5, 0.2]))
    mount = ctrl.config.corridor_mount
    obs = Observation(t=0.0, v_op=np.array([0.5, 0.2]), joystick_t=0.0,
                      corridor=sensors.corridor_features(np.array([0.0, 0.0, 0.0]), mount, 1.8))

    class Refused:
        x, found = None, False

    monkeypatch.setattr(mpc.qpsolvers, "solve_problem", lambda *a, **k: Refused())
    cmd = ctrl.step(obs)
    assert any(f.startswith("qp_mpc_failed") for f in cmd.faults)
    np.testing.assert_allclose(cmd.u, ROBOT.limits.decelerate(np.array([0.5, 0.2]), DT))
    assert ctrl.recipe.receding.plan is None  # the next tick starts from a fresh linearisation


@pytest.mark.parametrize("task", ["corridor_following", "doorway_passing", "navigation"])
def test_every_task_accepts_qp_mpc_and_never_raises_on_bad_input(task):
    ctrl = SharedController(ControllerConfig(task=task, mode="qp_mpc"), ROBOT)
    nan = float("nan")
    cmd = ctrl.step(Observation(t=0.0, v_op=np.array([nan, 0.0]), joystick_t=0.0))
    assert "non_finite_input" in cmd.faults
    # a person right ahead (navigation keeps its intimate zone; the other tasks ignore people)
    cmd = ctrl.step(Observation(t=DT, v_op=np.array([0.3, 0.0]), joystick_t=DT, v_r=np.array([0.3, 0.1]),
                                danger_distance=0.2, people=np.array([[1.2, 0.0, -0.3, 0.0]])))
    assert not any("qp_mpc" in f or "internal" in f for f in cmd.faults), cmd.faults
    lo, hi = ROBOT.limits.level0_box(np.zeros(2), DT)
    assert np.all(cmd.u >= lo - TOL) and np.all(cmd.u <= hi + TOL)


def test_same_inputs_same_output():
    a = run_drift("qp_mpc", duration=6.0).rows
    b = run_drift("qp_mpc", duration=6.0).rows
    for col in ("x", "y", "theta", "v", "omega"):
        assert np.array_equal(a[col], b[col]), col
    h1, h2 = mpc.RecedingHorizon(PARAMS, ROBOT.limits, ROBOT.footprint), HORIZONS[0]
    args = (np.array([0.0, 0.3, -0.2]), np.array([0.8, -0.4]), np.array([0.3, 0.0]), DT, corridor(1.8))
    r1, r2 = h1.solve(*args), h2.solve(*args)
    assert np.array_equal(r1.u, r2.u) and np.array_equal(r1.plan, r2.plan)


def test_configuration_is_validated():
    with pytest.raises(ValueError, match="horizon"):
        mpc.MPCParams(horizon=9)
    with pytest.raises(ValueError, match="solver"):
        mpc.MPCParams(solver="osqp")
    scn, base = load_scenario(DRIFT)
    bad = scn.model_copy(update={"controller": {"mpc": {"horizon": 5}}})
    with pytest.raises(ConfigError, match="controller: mpc.horizon"):
        prepare(bad, base, "qp_mpc")
    good = scn.model_copy(update={"controller": {"mpc": {"horizon": 15, "solver": "quadprog"}}})
    cfg = prepare(good, base, "qp_mpc").controller
    assert cfg.mpc.horizon == 15 and cfg.mpc.solver == "quadprog"
