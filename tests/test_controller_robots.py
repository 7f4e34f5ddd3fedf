"""The controller for every robot model (qpctl/robots), through the modes written for any
robot: the navigation task's ``none``, ``autonomous``, ``analytic``, ``qp_linear`` and ``qp``.

Random robots, users, references, distances to danger and people, one episode per example;
at every tick the command lies in the robot's level 0 (box and coupled rows) for the state
it was given, joints and steering stay inside their limits, the user is in full control when
no assistance is due, the barriers keep the residual they have alone (strict priority), and
the same inputs give the same commands."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_robots import NAMES, random_robot, random_state, random_user

from qpctl.controller import ControllerConfig, Observation, SharedController
from qpctl.hqp import solve_hqp
from qpctl.modes import MODES
from qpctl.references import FromCallable
from qpctl.robots import Bicycle, Footprint, PlanarArm, planar_twist
from qpctl.terms.people import people_rows

ANY_ROBOT_MODES = ("none", "autonomous", "analytic", "qp_linear", "qp")
TICKS = 40


def episode(robot, mode: str, seed: int):
    """One run of the controller: (states, commands, level-0 sets, observations, ticks' faults)."""
    rng = np.random.default_rng(seed)
    dt = float(rng.uniform(0.02, 0.1))
    config = ControllerConfig(task="navigation", mode=mode, dt=dt)
    lim = robot.limits
    wishes = rng.uniform(lim.u_min * 1.2 - 0.05, lim.u_max * 1.2 + 0.05, (TICKS, robot.m))
    ctrl = SharedController(config, robot, FromCallable(lambda tick: wishes[round(tick.t / dt)]))
    state = random_state(robot, rng)
    if isinstance(robot, Bicycle):
        state[3] = rng.uniform(-robot.delta_max, robot.delta_max)
    danger = np.where(rng.random(TICKS) < 0.3, np.inf, rng.uniform(0.0, 2.0, TICKS))
    axes = random_user(rng, TICKS)
    out = []
    for k in range(TICKS):
        people = None
        if isinstance(robot.body, Footprint) and rng.random() < 0.5:
            n = int(rng.integers(1, 4))
            people = np.column_stack([rng.uniform(-2.5, 2.5, (n, 2)), rng.normal(scale=0.3, size=(n, 2))])
        v_op = robot.joystick(state, axes[k]) + rng.normal(scale=0.05, size=robot.m) * (rng.random() < 0.3)
        obs = Observation(t=k * dt, v_op=v_op, joystick_t=k * dt, danger_distance=float(danger[k]),
                          people=people, state=state.copy())
        L = robot.level0(state, ctrl.u_prev, dt)
        cmd = ctrl.step(obs)
        out.append((state.copy(), cmd, L, obs))
        state = robot.integrate(state, cmd.u, dt)
    return out, state


def within_state_limits(robot, state) -> bool:
    if isinstance(robot, PlanarArm):
        return bool(np.all(state >= robot.q_min - 1e-12) and np.all(state <= robot.q_max + 1e-12))
    if isinstance(robot, Bicycle):
        return abs(state[3]) <= robot.delta_max + 1e-12
    return True


@settings(max_examples=120, deadline=None)
@given(name=st.sampled_from(NAMES), mode=st.sampled_from(ANY_ROBOT_MODES), seed=st.integers(0, 2**32 - 1))
def test_every_robot_in_every_mode_for_any_robot(name, mode, seed):
    rng = np.random.default_rng(seed)
    robot = random_robot(name, rng)
    run, last = episode(robot, mode, seed)
    gamma = ControllerConfig().wall_gamma
    for state, cmd, L, obs in run:
        assert not cmd.faults, cmd.faults
        assert np.isfinite(cmd.u).all() and L.contains(cmd.u, tol=1e-9)
        assert within_state_limits(robot, state)
        if mode in ("analytic", "qp_linear", "qp") and obs.danger_distance == np.inf and obs.people is None:
            # nothing dangerous, no barrier: the user's command (as limited), within level 0
            np.testing.assert_allclose(cmd.u, L.nearest(cmd.v_op), atol=1e-8)
        if mode == "qp" and obs.people is not None:
            barrier = people_rows(obs.people, robot.body, gamma, planar_twist(robot, state)).task
            alone = solve_hqp([[barrier]], L.lo, L.hi, coupled=L.coupled)
            assert alone.ok
            assert cmd.diagnostics["residual_1"] <= alone.levels[0].residual + 1e-7
    assert within_state_limits(robot, last)
    again, _ = episode(random_robot(name, np.random.default_rng(seed)), mode, seed)
    for (_, a, _, _), (_, b, _, _) in zip(run, again):
        assert np.array_equal(a.u, b.u)


def test_arm_joints_never_leave_their_limits_through_the_controller():
    """1,000 random teleoperation episodes of a random arm through the controller in
    ``qp_linear`` with a random user and a reference that pulls toward the limits: the joints
    stay inside them. The limits must be pressed for this to mean anything."""
    pressed = ticks = 0
    for seed in range(1000):
        rng = np.random.default_rng(seed)
        arm = random_robot("planar_arm", rng)
        dt = float(rng.uniform(0.02, 0.1))
        push = rng.choice([-1.0, 1.0], arm.m) * arm.limits.u_max * 2  # toward a limit, beyond the box
        ctrl = SharedController(ControllerConfig(task="navigation", mode="qp_linear", dt=dt), arm,
                                FromCallable(lambda tick: push))
        q = rng.uniform(arm.q_min, arm.q_max)
        for k, axes in enumerate(random_user(rng, 40)):
            cmd = ctrl.step(Observation(t=k * dt, v_op=arm.joystick(q, axes), joystick_t=k * dt,
                                        danger_distance=float(rng.uniform(0.0, 1.0)), state=q))
            assert not cmd.faults
            q = arm.integrate(q, cmd.u, dt)
            assert np.all(q >= arm.q_min - 1e-12) and np.all(q <= arm.q_max + 1e-12)
            pressed += bool(np.any(np.minimum(q - arm.q_min, arm.q_max - q) < 0.05))
            ticks += 1
    assert pressed > 0.1 * ticks


@pytest.mark.parametrize("robot", [PlanarArm(), Bicycle()], ids=lambda r: r.name)
def test_a_robot_whose_level0_needs_its_state_stops_safely_without_it(robot):
    ctrl = SharedController(ControllerConfig(task="navigation", mode="none"), robot)
    state = np.zeros(robot.state_size)
    ok = ctrl.step(Observation(t=0.0, v_op=robot.joystick(state, (1.0, 0.5)), joystick_t=0.0, state=state))
    assert not ok.faults and np.any(ok.u)
    cmd = ctrl.step(Observation(t=0.05, v_op=robot.joystick(state, (1.0, 0.5)), joystick_t=0.05))
    assert cmd.faults == ("missing_robot_state",)
    assert np.all(np.abs(cmd.u) <= np.abs(ok.u))  # decelerating
    bad = ctrl.step(Observation(t=0.1, v_op=np.zeros(robot.m), joystick_t=0.1, state=np.zeros(robot.state_size + 1)))
    assert bad.faults == ("bad_robot_state",)


def test_modes_written_for_the_unicycle_refuse_other_robots():
    for (task, name), mode in MODES.items():
        if mode.robots is None:
            continue
        with pytest.raises(ValueError, match="is for unicycle, not planar_arm"):
            SharedController(ControllerConfig(task=task, mode=name), PlanarArm())


def test_a_state_the_model_cannot_integrate_never_escapes_the_loop():
    """A bicycle told its wheels are at 1.6 rad (past 90 degrees): its exact flow refuses to
    integrate, and the controller must still answer every tick within level 0."""
    robot = Bicycle()
    ctrl = SharedController(ControllerConfig(task="navigation", mode="none"), robot)
    state = np.array([0.0, 0.0, 0.0, 1.6])
    for k in range(3):
        cmd = ctrl.step(Observation(t=0.05 * k, v_op=np.array([0.5, 0.0]), joystick_t=0.05 * k,
                                    state=state if k < 2 else None))
        assert np.isfinite(cmd.u).all()
    assert cmd.faults == ("missing_robot_state",)
