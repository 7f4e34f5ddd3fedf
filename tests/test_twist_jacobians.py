"""Every rate that a task term builds from the robot's map u -> body twist
(``RobotModel.twist``), checked for the robots other than the unicycle against central finite
differences of the true geometry along the robot's own exact flow: the corridor features
(3.10) times the twist, the doorpost feature (3.23) and (A.11), the footprint's clearance to
the corridor walls and to a disc. For the unicycle the same functions give the thesis's rows
(tests/test_features_*.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fd import DT, close
from qpctl.clearance import disc_clearance, wall_clearance_at
from qpctl.features import corridor_jacobian, doorpost_jacobian
from qpctl.frames import Mount
from qpctl.robots import Bicycle, Omnidirectional, Unicycle, planar_twist
from sim.sensors import corridor_features, doorpost_feature

ROBOTS = [Omnidirectional(), Bicycle(), Unicycle()]


def fd_along(robot, state, value) -> np.ndarray:
    """d value / du by central differences along each unit command, through robot.integrate."""
    cols = []
    for j in range(robot.m):
        e = np.zeros(robot.m)
        e[j] = 1.0
        plus, minus = robot.integrate(state, e, DT), robot.integrate(state, e, -DT)
        cols.append((np.asarray(value(plus)) - np.asarray(value(minus))) / (2 * DT))
    return np.column_stack(cols)


def random_state(robot, rng):
    pose = np.array([rng.uniform(-3, 3), rng.uniform(-0.4, 0.4), rng.uniform(-0.6, 0.6)])
    return np.append(pose, rng.uniform(-0.5, 0.5)) if isinstance(robot, Bicycle) else pose


def random_mount(rng) -> Mount:
    return Mount(l=rng.uniform(-0.3, 0.6), w=rng.uniform(-0.3, 0.3), h=rng.uniform(0.4, 1.2),
                 theta=rng.uniform(-0.3, 0.3))


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_corridor_jacobian_with_the_robots_twist(robot):
    rng = np.random.default_rng(1)
    for _ in range(200):
        mount, state, width = random_mount(rng), random_state(robot, rng), rng.uniform(1.5, 3.0)
        f = corridor_features(state[:3], mount, width)
        J = corridor_jacobian(f, mount, robot.twist(state))
        J_fd = fd_along(robot, state, lambda s: corridor_features(s[:3], mount, width).as_array())
        assert close(J_fd, J), (state, J, J_fd)


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_doorpost_jacobian_with_the_robots_twist(robot):
    rng = np.random.default_rng(2)
    for _ in range(200):
        mount, state = random_mount(rng), random_state(robot, rng)
        cx, cy, psi = mount.world_pose(state[:3])
        phi, r = rng.uniform(-0.7, 0.7), rng.uniform(0.6, 5.0)
        point = np.array([cx + r * np.cos(psi - phi), cy + r * np.sin(psi - phi)])
        f = doorpost_feature(state[:3], mount, point)
        J = doorpost_jacobian(f, mount, planar_twist(robot, state))
        J_fd = fd_along(robot, state, lambda s: doorpost_feature(s[:3], mount, point).as_array())
        assert close(J_fd, J), (state, J, J_fd)


def corners_world(robot, state) -> np.ndarray:
    x, y, th = state[:3]
    c, s = np.cos(th), np.sin(th)
    return np.array([x, y]) + robot.body.corners() @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_wall_clearance_rates_with_the_robots_twist(robot):
    """The corridor along x, centre line y = 0: each corner's distance to each wall."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        state, width = random_state(robot, rng), rng.uniform(1.5, 3.0)

        def d(s):
            y = corners_world(robot, s)[:, 1]
            return np.concatenate([width / 2 - y, width / 2 + y])

        wc = wall_clearance_at(state[1], state[2], robot.body, width, planar_twist(robot, state))
        np.testing.assert_allclose(wc.d, d(state), atol=1e-12)
        assert close(fd_along(robot, state, d), wc.grad)


def rectangle_distance(corners: np.ndarray, p: np.ndarray) -> float:
    """Distance from a point outside a convex polygon to it: the least over its edges."""
    best = np.inf
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + t * (b - a) - p))))
    return best


@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: r.name)
def test_disc_clearance_rates_with_the_robots_twist(robot):
    """A disc fixed in the world, outside the footprint: distance and rate from the world
    geometry (point to polygon, written here), along the robot's flow."""
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(300):
        state = random_state(robot, rng)
        centre = state[:2] + rng.uniform(-2.5, 2.5, 2)
        radius = rng.uniform(0.0, 0.5)

        def d(s):
            return rectangle_distance(corners_world(robot, s), centre) - radius

        x, y, th = state[:3]
        c, s = np.cos(th), np.sin(th)
        local = np.array([[c, s], [-s, c]]) @ (centre - state[:2])
        corners = robot.body.corners()
        if np.all(local > corners.min(axis=0) - 0.05) and np.all(local < corners.max(axis=0) + 0.05):
            continue  # inside or on the footprint: the distance is not smooth there
        dc = disc_clearance(robot.body, local, radius, planar_twist(robot, state))
        np.testing.assert_allclose(dc.d[0], d(state), atol=1e-12)
        assert close(fd_along(robot, state, lambda z: [d(z)]), dc.grad), (state, centre)
        checked += 1
    assert checked > 200
