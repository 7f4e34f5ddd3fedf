"""planners.riskrrt.prediction and social_force: what the constant-velocity model and the social
forces must give (growing uncertainty, deflection by walls, people keeping apart)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.riskrrt.prediction import (
    ConstantVelocity,
    People,
    cv_covariances,
    people_from_scene,
    predict_constant_velocity,
    predict_social_force,
    tracked_people,
)
from planners.riskrrt.social_force import SocialForce
from planners.riskrrt.walls import nearest_on_segments
from planners.social_costs import social_scene
from qpctl.fformation import fformation

R = 0.25  # body radius of every person here
NO_WALLS = np.zeros((0, 4))
LONG_WALL = np.array([[5.0, -50.0, 5.0, 50.0]])  # x = 5, far longer than any walk here


def anisotropic(rng, n, scale):
    """n random symmetric positive semi-definite 2 x 2 matrices with eigenvalues up to scale^2."""
    th = rng.uniform(0, np.pi, n)
    c, s = np.cos(th), np.sin(th)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    lam = rng.uniform(0, scale, (n, 2)) ** 2
    return rot @ (lam[:, :, None] * np.eye(2)) @ np.swapaxes(rot, -1, -2)


def random_people(rng, n):
    poses = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    return People(positions=poses[:, :2], velocities=rng.normal(0, 1, (n, 2)), headings=poses[:, 2],
                  radii=np.full(n, R), position_cov=anisotropic(rng, n, 0.3), velocity_cov=anisotropic(rng, n, 0.5),
                  member_of=np.full(n, -1))


# -- constant velocity -----------------------------------------------------------------------

@settings(max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), q=st.sampled_from([0.0, 0.05, 1.0]))
def test_cv_covariance_grows_monotonically_with_the_horizon(seed, q):
    """Sigma(t_{k+1}) - Sigma(t_k) is positive semi-definite at every step, and the trace grows
    strictly whenever there is velocity or acceleration uncertainty."""
    rng = np.random.default_rng(seed)
    people = random_people(rng, 4)
    pred = predict_constant_velocity(people, 6.0, 0.3, ConstantVelocity(q))
    step = np.diff(pred.covariances, axis=0)
    assert np.all(np.linalg.eigvalsh(step) >= -1e-12)
    growth = np.diff(np.trace(pred.covariances, axis1=-2, axis2=-1), axis=0)
    moving = (np.trace(people.velocity_cov, axis1=-2, axis2=-1) > 1e-12) | (q > 0)
    assert np.all(growth[:, moving] > 0)
    np.testing.assert_allclose(pred.covariances[0], people.position_cov, atol=1e-15)


def test_cv_covariance_is_that_of_the_white_noise_acceleration_model():
    """Monte Carlo of the model itself (exact discretisation of white-noise acceleration, q = 0.3,
    40 000 seeded draws): sample mean and covariance at t = 3 s match (CV); the sample covariance's
    relative standard error is about sqrt(2 / n) = 0.7 %, the tolerance 4 %."""
    rng = np.random.default_rng(7)
    people = tracked_people([[1.0, -2.0, 0.0]], [[0.8, 0.3]], position_sigma=0.2, velocity_sigma=0.3)
    q, h, steps, n = 0.3, 0.1, 30, 40_000
    x = rng.multivariate_normal(people.positions[0], people.position_cov[0], n)
    v = rng.multivariate_normal(people.velocities[0], people.velocity_cov[0], n)
    qd = q * np.array([[h**3 / 3, h**2 / 2], [h**2 / 2, h]])  # per axis, (position, velocity)
    for _ in range(steps):
        w = rng.multivariate_normal(np.zeros(2), qd, (n, 2))  # (n, axis, [dx, dv])
        x = x + v * h + w[..., 0]
        v = v + w[..., 1]
    t = steps * h
    expected = cv_covariances(people, np.array([t]), ConstantVelocity(q))[0, 0]
    np.testing.assert_allclose(np.cov(x.T), expected, rtol=0.04, atol=0.04 * expected[0, 0])
    np.testing.assert_allclose(x.mean(axis=0), people.positions[0] + t * people.velocities[0], atol=0.02)


def test_cv_means_are_straight_lines_and_at_interpolates():
    people = tracked_people([[0.0, 0.0, 0.0], [3.0, 1.0, np.pi]], [[1.0, 0.5], [-0.4, 0.0]])
    pred = predict_constant_velocity(people, 3.0, 0.3)
    np.testing.assert_allclose(pred.means[-1], people.positions + pred.times[-1] * people.velocities)
    mid = pred.at([0.45])  # halfway between t = 0.3 and 0.6
    np.testing.assert_allclose(mid.means[0], people.positions + 0.45 * people.velocities, atol=1e-12)
    np.testing.assert_allclose(mid.covariances[0], 0.5 * (pred.covariances[1] + pred.covariances[2]))
    np.testing.assert_allclose(pred.at(pred.times).means, pred.means)
    np.testing.assert_allclose(mid.headings[0], [np.arctan2(0.5, 1.0), np.pi])
    with pytest.raises(ValueError):
        pred.at([pred.horizon + 0.1])
    with pytest.raises(ValueError):
        pred.at([-0.1])


def test_people_are_validated():
    with pytest.raises(ValueError):
        tracked_people([[0.0, 0.0, 0.0]], [[np.nan, 0.0]])
    with pytest.raises(ValueError):
        tracked_people([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[1.0, 0.0]])
    with pytest.raises(ValueError):
        tracked_people([[0.0, 0.0, 0.0]], member_of=[0])  # no such group


# -- social force: walls ---------------------------------------------------------------------------

def wall_distance(means, segments):
    """(T, P) distance of each predicted centre to the nearest segment."""
    return np.stack([nearest_on_segments(m, segments)[1].min(axis=1) for m in means])


def test_walking_straight_at_a_wall_stops_short_of_it():
    """Head-on at 1.3 m/s toward a wall: constant velocity goes through it, the social force stops
    the person with their body clear of it by more than 10 cm (the wall force, not the contact
    rule, which alone would leave the body touching)."""
    people = tracked_people([[0.0, 0.0, 0.0]], [[1.3, 0.0]], radius=R)
    cv = predict_constant_velocity(people, 10.0, 0.3)
    assert cv.means[-1, 0, 0] > 5.0 + R  # the test's premise: CV walks into the wall
    sf = predict_social_force(people, LONG_WALL, 10.0, 0.3)
    d = wall_distance(sf.means, LONG_WALL)
    assert np.all(sf.means[..., 0] < 5.0)
    assert d.min() > R + 0.1
    assert np.linalg.norm(sf.velocities[-1, 0]) < 0.05  # at rest against the wall's push


def test_walking_obliquely_at_a_wall_is_deflected_along_it():
    """At 30 degrees to the wall's normal: the walk turns parallel to the wall (no velocity left
    into it, most of the speed kept along it) and the body never enters it."""
    a = np.deg2rad(30.0)
    people = tracked_people([[0.0, 0.0, a]], [[1.3 * np.cos(a), 1.3 * np.sin(a)]], radius=R)
    sf = predict_social_force(people, LONG_WALL, 12.0, 0.3)
    d = wall_distance(sf.means, LONG_WALL)
    assert d.min() >= R
    assert np.all(sf.means[..., 0] < 5.0 - R)
    vx, vy = sf.velocities[-1, 0]
    assert abs(vx) < 0.05 and vy > 0.6
    heading_change = np.angle(np.exp(1j * (sf.headings[-1, 0] - a)))
    assert heading_change > np.deg2rad(45)  # turned toward the wall's direction (+y)


def corridor_with_doors():
    """A 2 m corridor along x with two door gaps framed by 0.15 m jambs."""
    return np.array([
        [0, 1, 3, 1], [3, 1, 3, 1.15], [3.9, 1, 3.9, 1.15], [3.9, 1, 12, 1],
        [0, -1, 6, -1], [6, -1, 6, -1.15], [6.9, -1, 6.9, -1.15], [6.9, -1, 12, -1],
    ], dtype=float)


@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1))
def test_nobody_is_ever_predicted_inside_a_wall(seed):
    """Five people anywhere in the corridor, any heading, up to 2 m/s: every predicted body stays
    clear of every wall and jamb (centre at least r from each segment, to rounding)."""
    rng = np.random.default_rng(seed)
    walls = corridor_with_doors()
    n = 5
    poses = np.column_stack([rng.uniform(0.5, 11.5, n), rng.uniform(-0.7, 0.7, n), rng.uniform(-np.pi, np.pi, n)])
    speed = rng.uniform(0.0, 2.0, n)
    vel = speed[:, None] * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    people = tracked_people(poses, vel, radius=R)
    sf = predict_social_force(people, walls, 6.0, 0.3)
    assert wall_distance(sf.means, walls).min() >= R - 1e-9
    assert np.all(np.isfinite(sf.means)) and np.all(np.isfinite(sf.covariances))


def test_a_person_starting_against_a_wall_is_put_back_on_their_side():
    people = tracked_people([[4.9, 0.0, 0.0]], [[0.5, 0.0]], radius=R)  # 10 cm from x = 5
    sf = predict_social_force(people, LONG_WALL, 3.0, 0.3)
    assert np.all(sf.means[1:, 0, 0] <= 5.0 - R + 1e-9)


# -- social force: people ----------------------------------------------------------------------------

@pytest.mark.parametrize("offset", [0.0, 0.1, 0.3])
def test_two_people_walking_toward_each_other_keep_apart(offset):
    """8 m apart at 1.3 m/s each, laterally offset by 0, 0.1 or 0.3 m: under constant velocity
    their bodies overlap; under the social force their centres stay more than r1 + r2 + 0.15 m
    apart (the repulsion acts before contact), and an offset pair side-steps and passes."""
    people = tracked_people([[0.0, 0.0, 0.0], [8.0, offset, np.pi]], [[1.3, 0.0], [-1.3, 0.0]], radius=R)
    cv = predict_constant_velocity(people, 10.0, 0.1)
    assert np.linalg.norm(cv.means[:, 0] - cv.means[:, 1], axis=-1).min() < 2 * R  # the premise
    sf = predict_social_force(people, NO_WALLS, 10.0, 0.1)
    gap = np.linalg.norm(sf.means[:, 0] - sf.means[:, 1], axis=-1)
    assert gap.min() > 2 * R + 0.15
    if offset > 0:
        assert sf.means[-1, 0, 0] > sf.means[-1, 1, 0] + 1.0  # they passed each other
        assert sf.means[-1, 0, 1] < 0 < sf.means[-1, 1, 1]  # each to their own side


def test_crossing_paths_keep_apart():
    people = tracked_people([[0.0, 0.0, 0.0], [4.0, -4.0, np.pi / 2]], [[1.3, 0.0], [0.0, 1.3]], radius=R)
    sf = predict_social_force(people, NO_WALLS, 8.0, 0.1)
    assert np.linalg.norm(sf.means[:, 0] - sf.means[:, 1], axis=-1).min() > 2 * R + 0.15


def test_a_moving_group_stays_together_and_carries_its_o_space():
    """Two members walking side by side 0.8 m apart at 0.5 m/s: as a group they keep their spacing
    and their O-space centre moves with them; as strangers the same two drift apart."""
    members = np.array([[0.0, 0.4, -np.pi / 2 + 0.3], [0.0, -0.4, np.pi / 2 - 0.3]])
    f = fformation(members)
    scene = social_scene(groups=[f], group_velocities=[[0.5, 0.0]])
    group = people_from_scene(scene, radius=R)
    sf = predict_social_force(group, NO_WALLS, 6.0, 0.3)
    spacing = np.linalg.norm(sf.means[:, 0] - sf.means[:, 1], axis=-1)
    np.testing.assert_allclose(spacing, 0.8, atol=1e-9)
    np.testing.assert_allclose(sf.group_centres[:, 0], f.o_center + sf.times[:, None] * [0.5, 0.0], atol=1e-9)
    strangers = tracked_people(scene.poses, scene.velocities, radius=R)
    apart = predict_social_force(strangers, NO_WALLS, 6.0, 0.3)
    assert np.linalg.norm(apart.means[-1, 0] - apart.means[-1, 1]) > 0.8 + 0.3


def test_a_standing_person_stays_put():
    people = tracked_people([[0.0, 0.0, 0.0], [0.0, 3.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]], radius=R)
    sf = predict_social_force(people, LONG_WALL, 5.0, 0.3)
    np.testing.assert_allclose(sf.means, np.broadcast_to(people.positions, sf.means.shape))


def test_social_force_without_obstacles_is_constant_velocity():
    """One walker, nothing around: the driving term holds the velocity, so the prediction equals
    constant velocity, covariances included."""
    people = tracked_people([[0.0, 0.0, 0.0]], [[1.1, -0.4]], radius=R)
    sf = predict_social_force(people, NO_WALLS, 5.0, 0.3)
    cv = predict_constant_velocity(people, 5.0, 0.3)
    np.testing.assert_allclose(sf.means, cv.means, atol=1e-12)
    np.testing.assert_allclose(sf.covariances, cv.covariances)


def test_social_force_parameters_are_checked():
    with pytest.raises(ValueError):
        SocialForce(tau=0.0)
    with pytest.raises(ValueError):
        SocialForce(max_speed_ratio=0.5)
