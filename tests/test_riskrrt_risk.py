"""planners.riskrrt.risk and its parts: the collision probability against closed forms and Monte
Carlo, the social spaces as virtual obstacles against dense sampling, the static test against a
plain loop, and the branch product."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr

from planners.riskrrt.gaussian_polygon import gaussian_polygon_mass, grown_footprint
from planners.riskrrt.prediction import predict_constant_velocity, predict_social_force, people_from_scene
from planners.riskrrt.risk import (
    RiskModel,
    branch_success,
    child_success,
    combined_collision,
    interaction_space_probability,
    node_risk,
    person_collision_probability,
    personal_space_probability,
    risk_at,
    static_collision,
)
from planners.riskrrt.social_maximum import world_points
from planners.riskrrt.walls import footprint_box
from planners.social_costs import InteractionSpace, PersonalSpace, social_scene
from qpctl.fformation import fformation
from qpctl.robots import Footprint
from sim.geometry import footprint_world, polygon_segment_distance

FP = Footprint()  # 1.2 x 0.7 m, axle 0.35 m from the rear
R = 0.25


def rotation(th):
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s], [s, c]])


def world_of(pose, local_point):
    """A point given in the robot frame of ``pose``, in the world."""
    return pose[:2] + rotation(pose[2]) @ local_point


def one(pose, mean, cov, radius=R, k=2):
    return float(person_collision_probability(FP, [pose], [[mean]], [[cov]], [radius], k)[0, 0])


# -- P_collision with a Gaussian person --------------------------------------------------------------

@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1))
def test_box_grown_by_r_has_the_closed_form_of_independent_axes(seed):
    """k = 1 is the rectangle grown by r in both axes; with Sigma diagonal in the robot frame the
    mass is the product of two normal-CDF differences. Any pose, so the frame changes are tested."""
    rng = np.random.default_rng(seed)
    pose = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi)])
    local_mean = rng.uniform(-1.5, 1.5, 2)
    sig = np.exp(rng.uniform(np.log(0.01), np.log(2.0), 2))
    cov = rotation(pose[2]) @ np.diag(sig**2) @ rotation(pose[2]).T
    p = one(pose, world_of(pose, local_mean), cov, k=1)
    c = FP.corners()
    lo, hi = c.min(axis=0) - R, c.max(axis=0) + R
    exact = np.prod(ndtr((hi - local_mean) / sig) - ndtr((lo - local_mean) / sig))
    assert p == pytest.approx(exact, abs=1e-9)


def inside_convex(points, poly):
    a, b = poly, np.roll(poly, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (points[:, None, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (points[:, None, 0] - a[:, 0])
    return np.all(cross >= 0, axis=1)


MC_N = 200_000


@pytest.mark.parametrize("case", range(6))
def test_probability_matches_monte_carlo_for_correlated_covariances(case):
    """Correlated, elongated covariances near and across the footprint's edge (seeded): the exact
    polygon mass against 200 000 draws, tolerance 4.5 binomial standard errors; and the true event
    (the person's disc meets the rectangle) is never likelier than the polygon's, and at most by
    the sliver's mass below it."""
    rng = np.random.default_rng(100 + case)
    pose = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
    local_mean = np.array([rng.uniform(-1.0, 1.6), rng.uniform(-0.9, 0.9)])
    sig = np.exp(rng.uniform(np.log(0.05), np.log(0.8), 2))
    th = rng.uniform(0, np.pi)
    cov = rotation(th) @ np.diag(sig**2) @ rotation(th).T
    mean = world_of(pose, local_mean)
    k = 2
    p = one(pose, mean, cov, k=k)
    draws = rng.multivariate_normal(mean, cov, MC_N)
    local = (draws - pose[:2]) @ rotation(pose[2])  # robot frame
    poly = grown_footprint(FP, R, k)
    in_poly = inside_convex(local, poly).mean()
    tol = 4.5 * np.sqrt(max(p * (1 - p), 1e-4) / MC_N)
    assert p == pytest.approx(in_poly, abs=tol)
    c = FP.corners()
    gap = np.maximum(np.maximum(c.min(axis=0) - local, local - c.max(axis=0)), 0.0)
    in_disc_reach = (np.hypot(gap[:, 0], gap[:, 1]) <= R).mean()
    assert in_disc_reach <= p + tol
    sliver = (inside_convex(local, poly) & (np.hypot(gap[:, 0], gap[:, 1]) > R)).mean()
    assert p - in_disc_reach <= sliver + tol


def test_a_point_footprint_gives_the_rayleigh_law_and_finer_polygons_nest():
    """A zero-size footprint with a person at its centre, isotropic sigma: the disc's mass is
    1 - exp(-r^2 / 2 sigma^2); the circumscribed polygons shrink toward it as k doubles, so P falls
    monotonically and reaches the disc within 1e-3 at k = 32."""
    point = Footprint(length=0.0, width=0.0, axle_from_rear=0.0)
    sigma = 0.2
    exact = 1 - np.exp(-R**2 / (2 * sigma**2))
    ps = [float(person_collision_probability(point, [[0, 0, 0.3]], [[[0.0, 0.0]]], [[sigma**2 * np.eye(2)]],
                                             [R], k)[0, 0]) for k in (1, 2, 4, 8, 16, 32)]
    assert all(a >= b for a, b in zip(ps, ps[1:]))
    assert ps[-1] >= exact - 1e-12
    assert ps[-1] - exact < 1e-3
    assert ps[0] - exact > 0.05  # the square is not the disc: the test can tell them apart


cov_scales = st.sampled_from([0.0, 1e-12, 1e-6, 1e-2, 0.3, 5.0, 1e3])


@settings(max_examples=150)
@given(x=st.floats(-20, 20), y=st.floats(-20, 20), th=st.floats(-7, 7), mx=st.floats(-20, 20),
       my=st.floats(-20, 20), s1=cov_scales, s2=cov_scales, rho=st.floats(-1, 1), radius=st.sampled_from([0.0, R, 1.0]),
       k=st.sampled_from([1, 2, 4]))
def test_probability_is_finite_and_in_the_unit_interval_for_any_input(x, y, th, mx, my, s1, s2, rho, radius, k):
    """Including zero, singular (|rho| = 1), tiny and huge covariances and zero radii."""
    cov = np.array([[s1 * s1, rho * s1 * s2], [rho * s1 * s2, s2 * s2]])
    p = one(np.array([x, y, th]), np.array([mx, my]), cov, radius, k)
    assert np.isfinite(p) and 0.0 <= p <= 1.0


def test_far_people_give_zero_and_a_person_at_the_centre_one():
    pose = np.array([1.0, 2.0, 0.7])
    centre = world_of(pose, footprint_box(FP)[0])
    for cov in (np.zeros((2, 2)), 1e-12 * np.eye(2), 1e-4 * np.eye(2)):
        assert one(pose, centre, cov) > 1 - 1e-12
    assert one(pose, centre + [50.0, 0.0], 0.01 * np.eye(2)) == 0.0
    assert one(pose, centre + [5.0, 0.0], 0.01 * np.eye(2)) < 1e-12
    assert one(pose, centre + [5.0, 0.0], np.zeros((2, 2))) == 0.0
    # a very wide person (sigma 50 m) 50 m away: the mass is the polygon's area times the density
    poly = grown_footprint(FP, R, 2)
    area = 0.5 * abs(np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1)))
    density = np.exp(-0.5) / (2 * np.pi * 2500.0)
    assert one(pose, centre + [50.0, 0.0], 2500.0 * np.eye(2)) == pytest.approx(area * density, rel=2e-3)


def test_mass_of_the_whole_plane_cut_by_a_half_plane():
    """A huge square whose left edge passes through the mean holds half the mass."""
    poly = np.array([[0.0, -1e3], [2e3, -1e3], [2e3, 1e3], [0.0, 1e3]])
    cov = np.array([[0.5, 0.2], [0.2, 0.3]])
    assert gaussian_polygon_mass(np.zeros(2), cov, poly) == pytest.approx(0.5, abs=1e-12)
    assert gaussian_polygon_mass(np.array([1.0, 0.0]), cov, poly) == pytest.approx(ndtr(1.0 / np.sqrt(0.5)), abs=1e-12)


# -- social spaces as virtual obstacles ----------------------------------------------------------------

def dense_maximum(values_fn, pose, spacing=0.01):
    """Max of a field over the footprint rectangle, sampled on a grid of ``spacing`` (edges included)."""
    c = FP.corners()
    lo, hi = c.min(axis=0), c.max(axis=0)
    xs = np.linspace(lo[0], hi[0], int(round((hi[0] - lo[0]) / spacing)) + 1)
    ys = np.linspace(lo[1], hi[1], int(round((hi[1] - lo[1]) / spacing)) + 1)
    grid = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    return float(np.max(values_fn(world_points(np.asarray(pose)[None], grid)[0])))


@pytest.mark.parametrize("blend, dominant, tol", [(0.0, "none", 0.0), (0.0, "right", 0.0), (0.1, "none", 0.008),
                                                   (0.1, "left", 0.008)])
def test_personal_space_maximum_over_the_footprint(blend, dominant, tol):
    """Against the model sampled every 1 cm over the footprint: with the hard split (b = 0) the
    candidates give the exact maximum (never below the samples, above them by at most what a 1 cm
    grid misses); with the blend, within the stated 0.8 % of the peak."""
    ps = PersonalSpace(blend=blend, dominant=dominant)
    rng = np.random.default_rng(3)
    for _ in range(40):
        pose = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)])
        person = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
        speed = rng.choice([0.0, 0.5, 1.3])
        got = float(personal_space_probability(FP, [pose], [[person]], [[speed]], ps)[0, 0])
        dense = dense_maximum(lambda q: ps.values(q, person[None], [speed])[0], pose) / ps.amplitude
        assert got >= dense - tol - 1e-12
        assert got <= dense + 2e-3 + tol


def test_personal_space_probability_is_its_boundary_level_at_the_boundary():
    """A person standing 0.45 m (the rear reach) in front of the footprint's front edge, facing
    away from it: the footprint touches the personal-space boundary, P = level (0.5) x w."""
    ps = PersonalSpace()
    front = FP.length - FP.axle_from_rear
    person = np.array([front + ps.rear, 0.0, 0.0])  # facing +x, away from the chair
    for w in (1.0, 0.1):
        p = float(personal_space_probability(FP, [[0, 0, 0]], [[person]], [[0.0]], ps, w)[0, 0])
        assert p == pytest.approx(ps.level * w, abs=2e-4)
    inside = float(personal_space_probability(FP, [[0, 0, 0]], [[[0.3, 0.1, 1.0]]], [[1.0]], ps, 0.3)[0, 0])
    assert inside == pytest.approx(0.3)
    far = float(personal_space_probability(FP, [[0, 0, 0]], [[[0.0, 40.0, 0.0]]], [[0.0]], ps)[0, 0])
    assert far == 0.0


def test_interaction_space_probability_is_the_o_space_value_at_the_nearest_point():
    ispace = InteractionSpace()
    rng = np.random.default_rng(5)
    for _ in range(30):
        pose = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)])
        centre, radius = rng.uniform(-3, 3, 2), rng.uniform(0.2, 1.0)
        got = float(interaction_space_probability(FP, [pose], [[centre]], [radius], ispace)[0, 0])
        dense = dense_maximum(lambda q: ispace.values(q, centre[None], [radius])[0], pose) / ispace.amplitude
        assert dense - 1e-12 <= got <= dense + 2e-3


# -- static obstacles ------------------------------------------------------------------------------------

def test_static_test_equals_a_plain_loop_of_exact_polygon_distances():
    """Random poses against walls, jambs and a doorpost (a zero-length segment), against
    sim.geometry's scalar polygon-segment distance (an independent implementation)."""
    rng = np.random.default_rng(11)
    segments = np.array([[0, 1, 6, 1], [0, -1, 6, -1], [3, 1, 3, 1.15], [2.0, 0.3, 2.0, 0.3], [4, -0.2, 5, 0.4]])
    n = 1500
    poses = np.column_stack([rng.uniform(-0.5, 6.5, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-np.pi, np.pi, n)])
    got = static_collision(FP, poses, segments)
    corners = FP.corners()
    plain = [float(any(polygon_segment_distance(footprint_world(p, corners), s[:2], s[2:]) == 0.0 for s in segments))
             for p in poses]
    np.testing.assert_array_equal(got, plain)
    assert 0.2 < got.mean() < 0.9  # both outcomes are exercised
    assert static_collision(FP, [[2.0, 0.3, 0.0]], segments[3:4])[0] == 1.0  # the doorpost inside
    assert static_collision(FP, [[0.0, 0.0, 0.0]], np.zeros((0, 4)))[0] == 0.0



@pytest.mark.parametrize("margin", [0.0, 0.03, 0.08])
def test_walls_are_kept_at_the_wall_margin_by_exact_distance(margin):
    """The static risk counts a wall within ``wall_margin`` of the footprint (the tracker's
    allowance): against sim.geometry's exact polygon-segment distance (independent), every pose
    nearer than the margin is a collision, and none farther than margin sqrt(2) (the footprint is
    grown as a rectangle, whose corners reach that far along the diagonal)."""
    rng = np.random.default_rng(5)
    model = RiskModel(wall_margin=margin)
    segments = np.array([[0, 1, 6, 1], [0, -1, 6, -1], [2.0, 0.35, 2.0, 0.35], [4, -0.2, 5, 0.4]])
    n = 2000
    poses = np.column_stack([rng.uniform(-0.5, 6.5, n), rng.uniform(-1.2, 1.2, n), rng.uniform(-np.pi, np.pi, n)])
    got = risk_at(model, poses, predict_constant_velocity(people_from_scene(social_scene([], [], [])), 0.3, 0.3)
                  .at(np.zeros(n)), segments).static
    corners = FP.corners()
    exact = np.array([min(polygon_segment_distance(footprint_world(p, corners), s[:2], s[2:]) for s in segments)
                      for p in poses])
    assert np.all(got[exact <= margin] == 1.0)
    assert np.all(got[exact > margin * np.sqrt(2.0) + 1e-12] == 0.0)
    band = (exact > 0.0) & (exact <= margin)
    assert band.any() == (margin > 0)  # the margin's band is exercised where there is one
    for gap, hit in ((0.5 * margin, True), (margin + 1e-3, False)):  # a wall along the side (touching is a hit)
        side = FP.width / 2 + gap
        assert static_collision(model.walls_footprint, [[0.0, 0.0, 0.0]], [[-1.0, side, 2.0, side]])[0] == hit

# -- nodes and branches -------------------------------------------------------------------------------------

def scene_prediction(social_force: bool):
    g = fformation([[6.0, 1.0, -np.pi / 2], [6.0, -0.2, np.pi / 2]])
    scene = social_scene([[3, 0.5, np.pi], [8, -0.5, np.pi], [2, -0.6, 0]], [[-1, 0], [-1.2, 0], [0.8, 0]], [g])
    people = people_from_scene(scene)
    walls = np.array([[0, 1.5, 20, 1.5], [0, -1.5, 20, -1.5]])
    if social_force:
        return predict_social_force(people, walls, 6.0, 0.3), walls
    return predict_constant_velocity(people, 6.0, 0.3), walls


@pytest.mark.parametrize("social_force", [False, True])
def test_vectorised_node_risk_equals_a_plain_loop(social_force):
    pred, walls = scene_prediction(social_force)
    rng = np.random.default_rng(2)
    n = 120
    poses = np.column_stack([rng.uniform(0, 10, n), rng.uniform(-1.6, 1.6, n), rng.uniform(-np.pi, np.pi, n)])
    times = rng.integers(0, 21, n) * 0.3
    model = RiskModel(social_weight=0.5)
    batch = node_risk(model, poses, times, pred, walls)
    for i in range(n):
        single = node_risk(model, poses[i : i + 1], times[i : i + 1], pred, walls)
        for name in ("static", "people", "personal", "interaction", "collision"):
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(single, name)[0], rtol=0, atol=1e-14)
    assert batch.people.shape == (n, 5) and batch.interaction.shape == (n, 1)  # 3 walkers + 2 members
    for name in ("static", "people", "personal", "interaction", "collision"):
        value = getattr(batch, name)
        assert np.all(np.isfinite(value)) and np.all((value >= 0) & (value <= 1))
    assert np.all(batch.collision >= batch.people.max(axis=1) - 1e-15)
    assert np.all(batch.collision >= batch.personal.max(axis=1) - 1e-15)
    assert np.all(batch.collision >= batch.static)


def test_combined_collision_is_one_minus_the_product_of_survivals():
    static = np.array([0.0, 1.0, 0.0])
    people = np.array([[0.1, 0.2], [0.0, 0.0], [0.5, 0.5]])
    social = np.array([[0.3], [0.0], [0.0]])
    np.testing.assert_allclose(combined_collision(static, people, social), [1 - 0.9 * 0.8 * 0.7, 1.0, 0.75])


@settings(max_examples=100)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=60))
def test_the_probability_of_success_along_a_branch_never_grows(ps):
    s = branch_success(np.array(ps))
    assert np.all((s >= 0) & (s <= 1))
    assert np.all(np.diff(s) <= 0)
    assert s[0] == 1 - ps[0]
    parent = 0.7
    assert all(child_success(parent, p) <= parent for p in ps)


def test_a_branch_toward_a_person_loses_success_monotonically():
    """Nodes along a straight branch driving at an oncoming walker: the node risks grow and the
    branch's success falls, never rising."""
    walls = np.array([[0, 1.5, 20, 1.5], [0, -1.5, 20, -1.5]])
    walker = people_from_scene(social_scene([[12.0, -0.4, np.pi]], [[-1.0, 0.0]]))
    pred = predict_social_force(walker, walls, 6.0, 0.3)
    t = np.arange(1, 21) * 0.3
    poses = np.column_stack([0.5 + 1.0 * t, np.full(t.size, -0.4), np.zeros(t.size)])
    risk = node_risk(RiskModel(), poses, t, pred, walls)
    success = branch_success(risk.collision)
    assert np.all(np.diff(success) <= 0)
    assert success[0] > 0.9 and success[-1] < 0.05


def test_risk_model_is_checked():
    with pytest.raises(ValueError):
        RiskModel(social_weight=1.5)
    with pytest.raises(ValueError):
        RiskModel(arc_segments=0)
    for bad in (-0.01, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            RiskModel(wall_margin=bad)
    with pytest.raises(ValueError):
        person_collision_probability(FP, [[0, 0, 0]], [[[np.nan, 0.0]]], [[np.eye(2)]], [R])
