"""Robot models behind one protocol (qpctl/robots): level 0 never empty and physically right,
exact integration, twists, joystick maps D (8.5.1), and teleoperation through solve_hqp that
keeps joints and steering inside their limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import linprog

from qpctl.frames import ROBOT_JACOBIAN, wrap_angle
from qpctl.hqp import solve_hqp
from qpctl.robots import Footprint, Limits
from qpctl.robots import ROBOTS, Bicycle, Level0, Omnidirectional, PlanarArm, RobotModel, Unicycle, make_robot
from qpctl.robots.braking import braking_speed
from qpctl.task import interval, track

NAMES = sorted(ROBOTS)
seeds = st.integers(0, 2**32 - 1)


# -- random robots, states and commands (all through a seeded numpy Generator) --------------

def random_limits(rng: np.random.Generator, m: int) -> Limits:
    u_min = -rng.uniform(0.0, 1.5, m) * (rng.random(m) > 0.1)  # some components cannot reverse
    u_max = rng.uniform(0.05, 2.0, m)
    return Limits(u_min, u_max, rng.uniform(0.05, 5.0, m))


def random_robot(name: str, rng: np.random.Generator, rows: bool | None = None):
    if name == "unicycle":
        wheels = rng.random() < 0.5 if rows is None else rows
        extra = dict(track=rng.uniform(0.3, 0.8), wheel_speed=rng.uniform(0.2, 1.5)) if wheels else {}
        return Unicycle(limits=random_limits(rng, 2), **extra)
    if name == "omnidirectional":
        return Omnidirectional(limits=random_limits(rng, 3), turn_axis=str(rng.choice(["omega", "vy"])))
    if name == "bicycle":
        return Bicycle(limits=random_limits(rng, 2), wheelbase=rng.uniform(0.3, 3.0), delta_max=rng.uniform(0.1, 1.4),
                       a_lat=rng.uniform(0.3, 5.0))
    n = int(rng.integers(1, 7))
    centre, half = rng.uniform(-1.0, 1.0, n), rng.uniform(0.1, 2.5, n)
    lim = Limits(-rng.uniform(0.2, 2.0, n), rng.uniform(0.2, 2.0, n), rng.uniform(0.5, 10.0, n))
    return PlanarArm(lengths=rng.uniform(0.1, 1.0, n), q_min=centre - half, q_max=centre + half, limits=lim,
                     ee_speed=rng.uniform(0.05, 1.0), damping=rng.uniform(0.01, 0.2))


def random_state(robot, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
    """A state; ``margin`` > 0 lets steering and joints start that far past their limits."""
    if isinstance(robot, PlanarArm):
        return rng.uniform(robot.q_min - margin, robot.q_max + margin)
    pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
    if isinstance(robot, Bicycle):
        d = min(robot.delta_max + margin, 1.5)
        return np.append(pose, rng.uniform(-d, d))
    return pose


def random_u(robot, rng: np.random.Generator, spread: float = 1.0) -> np.ndarray:
    """A command in ``spread`` times the velocity box (spread > 1 reaches outside it)."""
    lim = robot.limits
    return rng.uniform(lim.u_min * spread - 0.01 * (spread > 1), lim.u_max * spread)


def random_dt(rng: np.random.Generator) -> float:
    return float(rng.uniform(0.005, 0.3))


def in_velocity_set(robot, u, tol=1e-12) -> bool:
    lim = robot.limits
    ok = np.all(u >= lim.u_min - tol) and np.all(u <= lim.u_max + tol)
    if isinstance(robot, Unicycle):
        G, h = robot.wheel_rows()
        ok = ok and np.all(G @ u <= h + tol)
    return bool(ok)


def feasible(L: Level0) -> bool:
    """Level 0 non-empty, by a feasibility LP (independent of the models' own reasoning)."""
    res = linprog(np.zeros(L.m), A_ub=L.G if L.h.size else None, b_ub=L.h if L.h.size else None,
                  bounds=list(zip(L.lo, L.hi)), method="highs")
    return res.status == 0


# -- level 0 ---------------------------------------------------------------------------------

@settings(max_examples=150)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_level0_is_never_empty(name, seed):
    """Random robots, states (steering and joints also past their limits), previous commands
    (also far outside the velocity bounds) and periods: lo <= hi, and an LP finds a point."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    L = robot.level0(random_state(robot, rng, margin=0.3), random_u(robot, rng, spread=3.0), random_dt(rng))
    assert np.all(L.lo <= L.hi)
    assert feasible(L)


@settings(max_examples=150)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_level0_never_asks_more_than_the_rate_limits(name, seed):
    """Whatever the fallback, no command of level 0 changes faster than du_max (the one bound
    a motor cannot be argued out of); and when u_prev was a command of the velocity set and
    level 0 is not the fallback, level 0 lies inside the velocity set."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    u_prev = random_u(robot, rng, spread=float(rng.choice([1.0, 3.0])))
    dt = random_dt(rng)
    L = robot.level0(random_state(robot, rng, margin=0.3), u_prev, dt)
    step = robot.limits.du_max * dt
    assert np.all(L.lo >= u_prev - step - 1e-12) and np.all(L.hi <= u_prev + step + 1e-12)
    if not L.fallback:
        assert np.all(L.lo >= robot.limits.u_min - 1e-12) and np.all(L.hi <= robot.limits.u_max + 1e-12)
        for _ in range(5):  # points of level 0, rows included
            assert in_velocity_set(robot, L.nearest(random_u(robot, rng, spread=3.0)), tol=1e-9)


@settings(max_examples=200)
@given(seed=seeds)
def test_unicycle_level0_without_wheels_is_limits_level0_box(seed):
    """The new model keeps today's rule (qpctl.robots.Limits.level0_box), fallback included."""
    rng = np.random.default_rng(seed)
    robot = random_robot("unicycle", rng, rows=False)
    u_prev, dt = random_u(robot, rng, spread=3.0), random_dt(rng)
    L = robot.level0(np.zeros(3), u_prev, dt)
    lo, hi = robot.limits.level0_box(u_prev, dt)
    assert np.array_equal(L.lo, lo) and np.array_equal(L.hi, hi) and L.h.size == 0


@settings(max_examples=150)
@given(seed=seeds)
def test_wheel_rows_bound_each_wheel(seed):
    """With a differential drive, every command of level 0 (not a fallback) keeps each wheel's
    speed v +- b omega / 2 within +-v_w; and level 0 is the fallback only when no command within
    the rate limits meets the velocity set (a feasibility LP agrees)."""
    rng = np.random.default_rng(seed)
    robot = random_robot("unicycle", rng, rows=True)
    u_prev = random_u(robot, rng, spread=float(rng.choice([1.0, 2.0])))
    dt = random_dt(rng)
    L = robot.level0(np.zeros(3), u_prev, dt)
    b, vw = robot.track, robot.wheel_speed
    for _ in range(10):
        u = L.nearest(random_u(robot, rng, spread=3.0))
        assert L.contains(u, tol=1e-9)
        wheels = np.array([u[0] + b * u[1] / 2, u[0] - b * u[1] / 2])
        if not L.fallback:
            assert np.all(np.abs(wheels) <= vw + 1e-9)
    if L.fallback:  # then no command within the rate limits is in the velocity set (an LP agrees)
        step = robot.limits.du_max * dt
        lo, hi = np.maximum(u_prev - step, robot.limits.u_min), np.minimum(u_prev + step, robot.limits.u_max)
        if np.all(lo <= hi):
            assert not feasible(Level0(lo, hi, *robot.wheel_rows()))


@settings(max_examples=150)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_decelerate_stays_in_level0_and_slows_down(name, seed):
    """The safe command is in level 0 and nearest rest there; it reduces every component's
    magnitude for a box-only level 0, and |u| for the wheel rows when u_prev was allowed."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    state, u_prev, dt = random_state(robot, rng, margin=0.3), random_u(robot, rng, spread=2.0), random_dt(rng)
    L = robot.level0(state, u_prev, dt)
    d = robot.decelerate(state, u_prev, dt)
    assert L.contains(d, tol=1e-9)
    for _ in range(10):  # nearest rest: no point of level 0 is closer to 0
        assert np.linalg.norm(d) <= np.linalg.norm(L.nearest(random_u(robot, rng, spread=3.0))) + 1e-9
    if L.h.size == 0:
        assert np.all(np.abs(d) <= np.abs(u_prev) + 1e-12)
    elif in_velocity_set(robot, u_prev):
        assert np.linalg.norm(d) <= np.linalg.norm(u_prev) + 1e-9


@settings(max_examples=100)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_decelerating_reaches_rest(name, seed):
    """Repeated, the safe command brings the robot to rest in finitely many ticks, never
    faster than the rate limits allow (|u| / du_max ticks at best)."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    state, u, dt = random_state(robot, rng), random_u(robot, rng), random_dt(rng)
    bound = int(np.max(np.abs(u) / (robot.limits.du_max * dt))) + 2
    for _ in range(bound):
        nxt = robot.decelerate(state, u, dt)
        assert np.all(np.abs(nxt - u) <= robot.limits.du_max * dt + 1e-12)
        if not isinstance(robot, Bicycle):  # (a bicycle's wheels could be carried past pi/2 by a random u)
            state = robot.integrate(state, nxt, dt)
        u = nxt
    assert np.allclose(u, 0.0, atol=1e-12)


# -- kinematics --------------------------------------------------------------------------------

def ode(robot):
    if isinstance(robot, Unicycle):
        return lambda t, s, u: [u[0] * np.cos(s[2]), u[0] * np.sin(s[2]), u[1]]
    if isinstance(robot, Omnidirectional):
        return lambda t, s, u: [u[0] * np.cos(s[2]) - u[1] * np.sin(s[2]), u[0] * np.sin(s[2]) + u[1] * np.cos(s[2]),
                                u[2]]
    if isinstance(robot, Bicycle):
        return lambda t, s, u: [u[0] * np.cos(s[2]), u[0] * np.sin(s[2]), u[0] * np.tan(s[3]) / robot.wheelbase, u[1]]
    return lambda t, s, u: u


def state_gap(robot, a, b) -> np.ndarray:
    g = np.asarray(a, float) - np.asarray(b, float)
    if not isinstance(robot, PlanarArm):
        g[2] = wrap_angle(g[2])
    return np.abs(g)


def episode_command(robot, rng, state, dt):
    """A command in the velocity box that integration can take (the bicycle's wheels stay
    short of pi/2)."""
    u = random_u(robot, rng)
    if isinstance(robot, Bicycle):
        u[1] = np.clip(u[1], (-1.45 - state[3]) / dt, (1.45 - state[3]) / dt)
    return u


@settings(max_examples=60)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_integration_is_exact(name, seed):
    """integrate against a tight numerical integration of the ODE (DOP853, rtol 1e-13)."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    state, dt = random_state(robot, rng), float(rng.uniform(0.01, 0.5))
    u = episode_command(robot, rng, state, dt)
    ref = solve_ivp(ode(robot), (0.0, dt), state, args=(u,), method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]
    assert np.all(state_gap(robot, robot.integrate(state, u, dt), ref) <= 1e-9)


@settings(max_examples=200)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_two_half_steps_are_one_step(name, seed):
    """For a constant command the flow composes: phi(dt/2) o phi(dt/2) = phi(dt)."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    state, dt = random_state(robot, rng), float(rng.uniform(0.01, 0.5))
    u = episode_command(robot, rng, state, dt)
    half = robot.integrate(robot.integrate(state, u, dt / 2), u, dt / 2)
    assert np.all(state_gap(robot, half, robot.integrate(state, u, dt)) <= 1e-12)


def body_motion(robot, state, u, h):
    """Central differences of integrate: the body twist (vx, vy, 0, 0, 0, wz) in the robot
    frame for a base, the end effector's (x_dot, y_dot, 0, 0, 0, phi_dot) for the arm."""
    if isinstance(robot, PlanarArm):
        a, b = robot.end_effector(robot.integrate(state, u, -h)), robot.end_effector(robot.integrate(state, u, h))
        lin, ang = (b[:2] - a[:2]) / (2 * h), (b[2] - a[2]) / (2 * h)
    else:
        a, b = robot.integrate(state, u, -h), robot.integrate(state, u, h)
        c, s = np.cos(state[2]), np.sin(state[2])
        lin = np.array([[c, s], [-s, c]]) @ (b[:2] - a[:2]) / (2 * h)
        ang = wrap_angle(b[2] - a[2]) / (2 * h)
    return np.array([lin[0], lin[1], 0.0, 0.0, 0.0, ang])


@settings(max_examples=200)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_twist_matches_finite_differences_of_integrate(name, seed):
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    state = random_state(robot, rng)
    u = random_u(robot, rng)
    J = robot.twist(state)
    assert J.shape == (6, robot.m)
    np.testing.assert_allclose(J @ u, body_motion(robot, state, u, 1e-6), atol=1e-6)


@settings(max_examples=50)
@given(seed=seeds)
def test_unicycle_twist_is_the_robot_jacobian(seed):
    rng = np.random.default_rng(seed)
    robot = random_robot("unicycle", rng)
    assert np.array_equal(robot.twist(random_state(robot, rng)), ROBOT_JACOBIAN)


@settings(max_examples=200)
@given(seed=seeds)
def test_arm_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    arm = random_robot("planar_arm", rng)
    q, h = random_state(arm, rng), 1e-6
    fd = np.column_stack([(arm.end_effector(q + h * e) - arm.end_effector(q - h * e)) / (2 * h) for e in np.eye(arm.m)])
    np.testing.assert_allclose(arm.jacobian(q, orientation=True), fd, atol=1e-8)
    np.testing.assert_allclose(arm.jacobian(q), fd[:2], atol=1e-8)


def test_arm_capsules_follow_the_links():
    arm = PlanarArm(lengths=np.array([0.5, 0.3]), q_min=[-2, -2], q_max=[2, 2],
                    limits=Limits([-1, -1], [1, 1], [3, 3]), radius=0.04)
    q = np.array([np.pi / 2, -np.pi / 2])
    seg = arm.body.segments(q)
    np.testing.assert_allclose(seg, [[[0, 0], [0, 0.5]], [[0, 0.5], [0.3, 0.5]]], atol=1e-15)
    np.testing.assert_allclose(seg[-1, 1], arm.end_effector(q)[:2])
    assert arm.body.radius == 0.04


# -- the joystick maps D (8.5.1) -----------------------------------------------------------------

@settings(max_examples=300)
@given(name=st.sampled_from(NAMES), seed=seeds, f=st.floats(-1.2, 1.2), t=st.floats(-1.2, 1.2))
def test_joystick_stays_in_the_velocity_bounds_and_rests_at_zero(name, seed, f, t):
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    state = random_state(robot, rng)
    u = robot.joystick(state, [f, t])
    assert u.shape == (robot.m,) and in_velocity_set(robot, u, tol=1e-12)
    assert np.array_equal(robot.joystick(state, [0.0, 0.0]), np.zeros(robot.m))


def test_joystick_full_deflection_reaches_the_bounds():
    uni = Unicycle()
    assert uni.joystick(None, [1.0, 0.0]) == pytest.approx([1.0, 0.0])
    assert uni.joystick(None, [-1.0, -1.0]) == pytest.approx([-0.3, -1.0])  # reverse at its own bound
    omni = Omnidirectional()
    assert omni.joystick(None, [1.0, 1.0]) == pytest.approx([0.8, 0.0, 1.0])
    assert Omnidirectional(turn_axis="vy").joystick(None, [0.0, -1.0]) == pytest.approx([0.0, -0.5, 0.0])
    assert Bicycle().joystick(None, [0.5, 1.0]) == pytest.approx([0.75, 1.0])


@settings(max_examples=200)
@given(seed=seeds, f=st.floats(0.05, 1.0), t=st.floats(-1.0, 1.0))
def test_wheel_rows_keep_the_joysticks_curvature(seed, f, t):
    """Scaled into the wheel rows, the user's (v, omega) keeps its ratio: the same arc."""
    rng = np.random.default_rng(seed)
    robot = random_robot("unicycle", rng, rows=True)
    free = Unicycle(limits=robot.limits)
    u, raw = robot.joystick(None, [f, t]), free.joystick(None, [f, t])
    assert u[0] * raw[1] == pytest.approx(u[1] * raw[0], abs=1e-12)
    assert np.linalg.norm(u) <= np.linalg.norm(raw) + 1e-12


@settings(max_examples=300)
@given(seed=seeds, angle=st.floats(-np.pi, np.pi), r=st.floats(0.1, 1.0))
def test_arm_joystick_moves_the_end_effector_the_way_the_stick_points(seed, angle, r):
    """D of the arm: the end effector's velocity J D(axes) points along (forward, turn) away
    from singular postures (the damped inverse bends it toward the reachable directions)."""
    rng = np.random.default_rng(seed)
    arm = random_robot("planar_arm", rng)
    q = random_state(arm, rng)
    axes = r * np.array([np.cos(angle), np.sin(angle)])
    xd = arm.jacobian(q) @ arm.joystick(q, axes)
    sigma = np.linalg.svd(arm.jacobian(q), compute_uv=False)
    if sigma.size == 2 and sigma[-1] > 5 * arm.damping:
        assert xd @ axes > 0
        cos = xd @ axes / (np.linalg.norm(xd) * np.linalg.norm(axes))
        assert cos > 0.95


@settings(max_examples=100)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_models_are_deterministic(name, seed):
    """The same inputs give bit-identical outputs (no hidden state, no randomness)."""
    outs = []
    for _ in range(2):
        rng = np.random.default_rng(seed)
        robot = random_robot(name, rng)
        state, u_prev, dt = random_state(robot, rng), random_u(robot, rng, 2.0), random_dt(rng)
        L = robot.level0(state, u_prev, dt)
        outs.append(np.concatenate([L.lo, L.hi, L.G.ravel(), L.h, robot.decelerate(state, u_prev, dt),
                                    robot.joystick(state, rng.uniform(-1, 1, 2)), robot.twist(state).ravel(),
                                    robot.integrate(state, episode_command(robot, rng, state, dt), dt)]))
    assert np.array_equal(outs[0], outs[1])


# -- through solve_hqp ---------------------------------------------------------------------------

def residual(task, u) -> float:
    w = task.violation(u)
    return float(np.sqrt(task.weights @ w**2))


@settings(max_examples=200)
@given(name=st.sampled_from(NAMES), seed=seeds)
def test_hqp_over_each_robots_level0_box(name, seed):
    """Each robot's box as level 0 of solve_hqp: the result is in it; a random task keeps its
    residual when the user's tracking is added below it (strict priority); with no task active
    (none, or one the user's clipped command already meets) the user is in full control."""
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng, rows=False)
    state, u_prev, dt = random_state(robot, rng), random_u(robot, rng, 1.5), random_dt(rng)
    L = robot.level0(state, u_prev, dt)
    user = track("user", robot.joystick(state, rng.uniform(-1, 1, 2)))
    k = int(rng.integers(1, 3))
    A = rng.normal(size=(k, robot.m))
    b = rng.normal(scale=0.5, size=k)
    task = interval("task", A, b - rng.uniform(0, 0.3, k), b + rng.uniform(0, 0.3, k))
    alone, both = solve_hqp([[task]], L.lo, L.hi), solve_hqp([[task], [user]], L.lo, L.hi)
    for r in (alone, both):
        assert r.ok and np.all(r.u >= L.lo - 1e-12) and np.all(r.u <= L.hi + 1e-12)
    assert residual(task, both.u) <= residual(task, alone.u) + 1e-7
    clipped = np.clip(user.lower, L.lo, L.hi)
    np.testing.assert_allclose(solve_hqp([[user]], L.lo, L.hi).u, clipped, atol=1e-9)
    y = A @ clipped
    inactive = interval("inactive", A, y - rng.uniform(0, 0.3, k), y + rng.uniform(0, 0.3, k))
    np.testing.assert_allclose(solve_hqp([[inactive], [user]], L.lo, L.hi).u, clipped, atol=1e-9)


@settings(max_examples=200)
@given(seed=seeds)
def test_hqp_with_the_wheel_rows_as_coupled_level0(seed):
    """The unicycle's wheel rows passed as solve_hqp's coupled level-0 rows: the result obeys
    box and rows, a task keeps its residual with the user below it, and with no task the user
    gets the point of level 0 nearest their command (Level0.nearest)."""
    rng = np.random.default_rng(seed)
    robot = random_robot("unicycle", rng, rows=True)
    u_prev, dt = random_u(robot, rng, float(rng.choice([1.0, 2.0]))), random_dt(rng)
    L = robot.level0(np.zeros(3), u_prev, dt)
    user = track("user", robot.joystick(None, rng.uniform(-1, 1, 2)) + rng.normal(scale=0.3, size=2))
    k = int(rng.integers(1, 3))
    A, b = rng.normal(size=(k, 2)), rng.normal(scale=0.5, size=k)
    task = interval("task", A, b - 0.1, b + 0.1)
    alone = solve_hqp([[task]], L.lo, L.hi, coupled=L.coupled)
    both = solve_hqp([[task], [user]], L.lo, L.hi, coupled=L.coupled)
    free = solve_hqp([[user]], L.lo, L.hi, coupled=L.coupled)
    for r in (alone, both, free):
        assert r.ok, r.status
        assert L.contains(r.u, tol=1e-9)
    assert residual(task, both.u) <= residual(task, alone.u) + 1e-7
    np.testing.assert_allclose(free.u, L.nearest(user.lower), atol=1e-7)


# -- teleoperation episodes ----------------------------------------------------------------------

def random_user(rng: np.random.Generator, ticks: int) -> np.ndarray:
    """A joystick trace: a random walk with jumps to full deflection and releases to 0."""
    event, jump = rng.random(ticks), rng.choice([-1.0, 1.0], (ticks, 2)) * (rng.random((ticks, 2)) < 0.8)
    noise = rng.normal(scale=0.2, size=(ticks, 2))
    axes = np.empty((ticks, 2))
    a = rng.uniform(-1, 1, 2)
    for k in range(ticks):
        a = jump[k] if event[k] < 0.1 else 0.0 * a if event[k] < 0.15 else np.clip(a + noise[k], -1, 1)
        axes[k] = a
    return axes


def test_arm_teleoperation_never_leaves_the_joint_limits():
    """1,000 episodes of 40 ticks: a random arm (1-6 joints, random lengths, position,
    velocity and acceleration limits), a fixed random dt, a random user pushing the stick;
    each tick u = solve_hqp of tracking the user's mapped command under level 0. At every tick
    the joints are inside their limits, |u| <= qd_max, |u - u_prev| <= qdd_max dt, and level 0
    is never the fallback. The limits must actually be pressed for this to mean anything."""
    pressed = ticks = 0
    for episode in range(1000):
        rng = np.random.default_rng(episode)
        arm = random_robot("planar_arm", rng)
        lim, dt = arm.limits, float(rng.uniform(0.02, 0.1))
        q, u = rng.uniform(arm.q_min, arm.q_max), np.zeros(arm.m)
        qs, us, his, fallback = [q], [u], [], False
        for axes in random_user(rng, 40):
            L = arm.level0(q, u, dt)
            fallback |= L.fallback
            u = solve_hqp([[track("user", arm.joystick(q, axes))]], L.lo, L.hi).u
            q = arm.integrate(q, u, dt)
            qs.append(q), us.append(u), his.append(np.concatenate([L.lo, L.hi]))
        qs, us, his = np.array(qs), np.array(us), np.array(his)
        assert not fallback
        assert np.all(np.abs(np.diff(us, axis=0)) <= lim.du_max * dt + 1e-12)
        assert np.all(us >= lim.u_min - 1e-12) and np.all(us <= lim.u_max + 1e-12)
        assert np.all(qs >= arm.q_min - 1e-12) and np.all(qs <= arm.q_max + 1e-12)
        # a bound of level 0 inside the velocity and rate bounds: a joint limit shapes the command
        step = lim.du_max * dt
        inner_hi = his[:, arm.m:] < np.minimum(lim.u_max, us[:-1] + step) - 1e-9
        inner_lo = his[:, :arm.m] > np.maximum(lim.u_min, us[:-1] - step) + 1e-9
        pressed += int(np.count_nonzero((inner_hi | inner_lo).any(axis=1)))
        ticks += len(his)
    assert pressed > 0.05 * ticks


def test_the_continuous_braking_bound_would_overshoot():
    """Why braking_speed is not pink's sqrt(2 a d): held over a tick, that speed crosses a
    limit that is close (d < v dt); the discrete bound stops in time."""
    d, a, dt = 0.01, 1.0, 0.1
    assert np.sqrt(2 * a * d) * dt > d
    assert braking_speed(d, a, dt) * dt <= d


@settings(max_examples=500)
@given(d=st.floats(0.0, 5.0), a=st.floats(0.1, 20.0), dt=st.floats(0.002, 0.3))
def test_braking_speed_stops_within_the_distance_and_is_the_largest(d, a, dt):
    def stop(v):
        travelled = 0.0
        while v > 0:
            travelled += v * dt
            v -= a * dt
        return travelled

    v = float(braking_speed(d, a, dt))
    assert stop(v) <= d + 1e-12 * (1 + d)
    assert stop(v * (1 + 1e-6) + 1e-9) > d  # any faster overshoots: the bound is tight


def test_bicycle_teleoperation_never_leaves_the_steering_limits():
    """200 episodes of 50 ticks, random bicycles (with lateral bounds low enough to matter) and
    users, u = solve_hqp of the user's mapped command under level 0: |delta| <= delta_max and
    the rate bounds at every tick, and the lateral acceleration v^2 |tan delta| / L <= a_lat at
    both ends of every tick whose level 0 is not the fallback (|tan| is largest at an end of a
    tick, delta being linear in t); with a steering acceleration large enough to stop in one
    tick the fallback never happens. Both limits must actually be pressed."""
    fallbacks = ticks = steer_pressed = lateral_pressed = 0
    for episode in range(200):
        rng = np.random.default_rng(10_000 + episode)
        bike = random_robot("bicycle", rng)
        lim = bike.limits
        if episode % 3 == 0:  # a steering servo that can stop within one tick
            lim = Limits(lim.u_min, lim.u_max, [lim.du_max[0], 2 * (lim.u_max[1] - lim.u_min[1]) / 0.01])
        bike = Bicycle(limits=lim, wheelbase=bike.wheelbase, delta_max=bike.delta_max, a_lat=rng.uniform(0.05, 0.8))
        dt = float(rng.uniform(0.01, 0.1))
        state = np.array([0.0, 0.0, 0.0, rng.uniform(-bike.delta_max, bike.delta_max)])
        u_prev = np.zeros(2)
        for axes in random_user(rng, 50):
            L = bike.level0(state, u_prev, dt)
            if episode % 3 == 0:
                assert not L.fallback
            u = solve_hqp([[track("user", bike.joystick(state, axes))]], L.lo, L.hi).u
            assert np.all(np.abs(u - u_prev) <= lim.du_max * dt + 1e-12)
            nxt = bike.integrate(state, u, dt)
            assert abs(nxt[3]) <= bike.delta_max + 1e-12
            lateral = u[0] ** 2 * np.abs(np.tan([state[3], nxt[3]])) / bike.wheelbase
            if not L.fallback:
                assert np.all(lateral <= bike.a_lat * (1 + 1e-9))
                assert np.all(u >= lim.u_min - 1e-12) and np.all(u <= lim.u_max + 1e-12)
            fallbacks += L.fallback
            steer_pressed += abs(nxt[3]) > 0.95 * bike.delta_max
            lateral_pressed += lateral.max() > 0.95 * bike.a_lat
            ticks += 1
            state, u_prev = nxt, u
    assert fallbacks < 0.05 * ticks
    assert steer_pressed > 0.05 * ticks and lateral_pressed > 0.03 * ticks


# -- the registry and validation -------------------------------------------------------------------

def test_registry_names_the_scenario_models():
    assert set(ROBOTS) == {"unicycle", "omnidirectional", "bicycle", "planar_arm"}
    for name, cls in ROBOTS.items():
        robot = make_robot(name)
        assert isinstance(robot, cls) and isinstance(robot, RobotModel) and robot.name == name
    assert make_robot("unicycle", track=0.5, wheel_speed=1.0).wheel_rows()[0].shape == (4, 2)


def test_unknown_model_gives_one_clear_error():
    with pytest.raises(ValueError, match="unknown robot model 'tank'.*bicycle, omnidirectional, planar_arm, unicycle"):
        make_robot("tank")


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="rest"):
        Unicycle(limits=Limits([0.1, -1.0], [1.0, 1.0], [1.0, 1.0]))
    with pytest.raises(ValueError):
        Unicycle(track=0.5)
    with pytest.raises(ValueError):
        Bicycle(delta_max=1.6)
    with pytest.raises(ValueError):
        PlanarArm(lengths=np.array([0.3, 0.2]))  # three limits for two links
    with pytest.raises(ValueError):
        Omnidirectional(turn_axis="sideways")
    with pytest.raises(ValueError):
        Unicycle().joystick(None, [np.nan, 0.0])
    with pytest.raises(ValueError):
        Bicycle().integrate([0, 0, 0, 1.5], [1.0, 1.0], 0.1)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.1, 3.0), st.floats(0.1, 3.0), st.floats(-1.0, 4.0))
def test_footprint_bounds_are_its_corners_extremes(length, width, axle_from_rear):
    """The clearances read the rectangle from bounds(); it must be the corners' own box."""
    fp = Footprint(length, width, axle_from_rear)
    c = fp.corners()
    assert fp.bounds() == (c[:, 0].min(), c[:, 1].min(), c[:, 0].max(), c[:, 1].max())


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 3.0), st.floats(0.1, 3.0), st.floats(0.0, 1.0), st.floats(0.0, 0.5))
def test_a_grown_footprint_is_the_rectangle_margin_wider_on_every_side(length, width, share, margin):
    fp = Footprint(length, width, share * length)
    lo, hi = np.array(fp.bounds()[:2]), np.array(fp.bounds()[2:])
    g = fp.grown(margin)
    np.testing.assert_allclose(g.bounds(), [*(lo - margin), *(hi + margin)], atol=1e-12)


def test_unicycle_integration_of_a_non_finite_heading_or_rate_is_nan_not_an_error():
    """The math on floats raises where numpy gave NaN: the integration keeps numpy's answer."""
    robot = Unicycle()
    for state, u in (([0.0, 0.0, np.inf], [0.5, 0.1]), ([0.0, 0.0, 0.0], [0.5, -np.inf]), ([0.0, 0.0, np.nan], [0.5, 0.1])):
        assert np.isnan(robot.integrate(state, u, 0.05)).all()
    assert np.array_equal(robot.integrate([np.inf, 1.0, 0.0], [0.5, 0.0], 0.1), [np.inf, 1.0, 0.0])
    assert np.array_equal(robot.integrate([1.0, 2.0, 0.5], [0.0, 0.0], 0.1), [1.0, 2.0, 0.5])
