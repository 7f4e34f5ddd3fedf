"""planners.riskrrt.planner (with motion, tree and bound): what Risk-RRT's tree and chosen branch
must satisfy (thesis 5.3.3, Algorithm 1). Trees are grown for a fixed number of RRT iterations
(``solve(..., iterations=n)``), so every test is reproducible from its generator's seed and none
depends on the machine's speed."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.base import Planner
from planners.riskrrt import ConstantVelocity, RiskModel, node_risk, predict_constant_velocity, tracked_people
from planners.riskrrt.bound import SuccessBound
from planners.riskrrt.motion import SlotModel, steer, toward
from planners.riskrrt.planner import RiskRRT, RiskRRTConfig
from planners.riskrrt.risk import static_collision
from planners.social_costs import polygon_samples, social_scene
from qpctl.references import TimedPlan
from qpctl.robots import Footprint, Unicycle
from sim.geometry import footprint_world, polygon_segment_distance

FP = Footprint()
ROBOT = Unicycle()
LIM = ROBOT.limits
ITERATIONS = 1200
# a person standing still, tracked to 5 cm: their position uncertainty grows slowly
STILL = ConstantVelocity(acceleration_psd=0.005)


def planner(seed: int = 0, **kw) -> RiskRRT:
    return RiskRRT(RiskRRTConfig(**kw), rng=np.random.default_rng(seed))


def standing(x: float, y: float, heading: float):
    return tracked_people([[x, y, heading]], position_sigma=0.05, velocity_sigma=0.02)


def tree_arrays(p: RiskRRT):
    t = p._table
    return (np.array(t.parent), np.array([e for e in t.ends], dtype=float), np.array(t.time),
            t.success[: len(t)].copy())


# -- the edges: the unicycle inside its bounds -----------------------------------------------------

@settings(max_examples=150)
@given(u_prev=st.floats(-3, 3), u_cmd=st.floats(-3, 3), dt=st.sampled_from([0.05, 0.1, 0.3]), axis=st.integers(0, 1))
def test_the_slot_rule_is_the_level0_clamp(u_prev, u_cmd, dt, axis):
    """(S) of ``motion`` for one component equals ``Limits.clamp`` (level 0), also from outside the box."""
    prev = np.zeros(2)
    prev[axis] = u_prev
    cmd = np.zeros(2)
    cmd[axis] = u_cmd
    expected = LIM.clamp(cmd, prev, dt)[axis]
    got = toward(u_prev, u_cmd, LIM.u_min[axis], LIM.u_max[axis], LIM.du_max[axis] * dt)
    assert got == pytest.approx(expected, abs=1e-15)


@settings(max_examples=100)
@given(th=st.floats(-4, 4), v=st.floats(-0.3, 1.0), w=st.floats(-1, 1), vc=st.floats(-2, 2), wc=st.floats(-2, 2))
def test_a_rollout_is_the_unicycle_integrated_slot_by_slot(th, v, w, vc, wc):
    model = SlotModel(LIM, 0.1)
    ends = model.rollout((0.3, -0.2, th, v, w), vc, wc, 4)
    pose, u = np.array([0.3, -0.2, th]), np.array([v, w])
    for end in ends:
        u = LIM.clamp(np.array([vc, wc]), u, 0.1)
        pose = ROBOT.integrate(pose, u, 0.1)
        np.testing.assert_allclose(end[3:], u, atol=1e-15)
        np.testing.assert_allclose(end[:2], pose[:2], atol=1e-12)
        assert abs(math.remainder(end[2] - pose[2], 2 * math.pi)) < 1e-12 and -math.pi <= end[2] <= math.pi


def test_steering_turns_toward_the_point_forward_and_backward():
    v, w = steer((0.0, 0.0, 0.0, 0.0, 0.0), 1.0, 1.0, 0.8, 1.5)
    assert v == pytest.approx(0.8 * math.cos(math.pi / 4)) and w == pytest.approx(1.5 * math.pi / 4)
    v, w = steer((0.0, 0.0, 0.0, 0.0, 0.0), -1.0, -0.2, -0.3, 1.5)  # behind: reverse, rear toward it
    assert v < 0 and w > 0


def scene_with_people_and_walls():
    people = tracked_people([[3.5, 1.2, math.pi / 2], [4.5, -1.3, 0.0]], [[0.0, 0.3], [0.0, 0.0]])
    walls = np.array([[-1.0, -2.2, 8.0, -2.2], [-1.0, 2.2, 8.0, 2.2], [3.0, 1.0, 3.0, 2.2]])
    return {"t": 0.0, "people": people, "segments": walls}


@pytest.mark.parametrize("root", [(0.0, 0.0, 0.2, 0.0, 0.0), (0.0, 0.0, -0.3, 0.7, -0.6), (0.0, 0.0, 0.0, 1.25, 0.0)])
def test_every_edge_of_the_tree_and_the_plan_respect_velocity_and_acceleration_bounds(root):
    """Also from a measured velocity outside the box (1.25 m/s): toward it at the rate bound."""
    p = planner(1, seed_branch=False)
    cycle = p.solve(root, [6.0, 0.5], scene_with_people_and_walls(), 0.0, iterations=ITERATIONS)
    parent, ends, _, _ = tree_arrays(p)
    step = LIM.du_max * p.config.slot
    for i in range(1, len(parent)):
        u_prev = ends[parent[i], -1, 3:]
        for slot in ends[i]:
            u = slot[3:]
            lo, hi = LIM.level0_box(u_prev, p.config.slot)
            assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12)
            assert np.all(np.abs(u - u_prev) <= step + 1e-12)
            u_prev = u
    plan = cycle.plan
    u = np.vstack([[root[3], root[4]], plan.commands])
    assert np.all(np.abs(np.diff(u, axis=0)) <= step + 1e-12)
    inside = np.all((plan.commands >= LIM.u_min - 1e-12) & (plan.commands <= LIM.u_max + 1e-12), axis=1)
    assert inside[int(np.ceil((root[3] - LIM.u_max[0]) / step[0])):].all()  # once back in the box, in it
    for k, cmd in enumerate(plan.commands):  # the poses are the commands integrated exactly
        np.testing.assert_allclose(ROBOT.integrate(plan.poses[k], cmd, plan.dt)[:2], plan.poses[k + 1, :2], atol=1e-9)


def test_the_probability_of_success_never_grows_and_is_the_product_along_the_branch():
    p = planner(2, seed_branch=False)
    snapshot = scene_with_people_and_walls()
    cycle = p.solve([0.0, 0.0, 0.0], [6.0, 0.5], snapshot, 0.0, iterations=ITERATIONS)
    parent, ends, times, success = tree_arrays(p)
    assert np.all(success[1:] <= success[parent[1:]])  # every node, every branch
    branch = cycle.branch
    assert branch.depth > 3 and np.all(np.diff(branch.success) <= 0)
    # recomputed independently from risk.node_risk at the branch's nodes
    ids = p._table.chain(p._table.best(np.arange(len(parent)), *_goal_args(p, [6.0, 0.5])))
    pred = predict_constant_velocity(snapshot["people"], p.config.horizon, p.config.step)
    risk = node_risk(p.config.risk, ends[ids[1:], -1, :3], times[ids[1:]], pred, snapshot["segments"]).collision
    slots_hit = static_collision(FP, ends[ids[1:], :-1, :3].reshape(-1, 3), snapshot["segments"]).reshape(-1, 2).max(1)
    p_node = 1 - (1 - slots_hit) * (1 - risk)
    p_node[p_node > p.config.max_node_risk] = 1.0
    np.testing.assert_allclose(branch.success, np.concatenate([[1.0], np.cumprod(1 - p_node)]), rtol=1e-12)


def _goal_args(p, goal):
    from planners.riskrrt.tree import Goal

    return Goal.of(goal, p.config.goal_tolerance), p.config.weights, p.config.min_success


@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_cheap_bound_is_never_below_the_evaluated_success(seed):
    """``bound.SuccessBound``: prod (1 - bound on P_ps) >= 1 - P_node for any pose, time and people."""
    rng = np.random.default_rng(seed)
    n = 3
    people = tracked_people(np.column_stack([rng.uniform(-2, 2, (n, 2)), rng.uniform(-np.pi, np.pi, n)]),
                            rng.normal(0, 0.6, (n, 2)))
    model = RiskModel(social_weight=float(rng.uniform(0.2, 1.0)))
    pred = predict_constant_velocity(people, 3.0, 0.3)
    bound = SuccessBound.of(model, pred, 0.3)
    poses = np.column_stack([rng.uniform(-3, 3, (40, 2)), rng.uniform(-np.pi, np.pi, 40)])
    times = 0.3 * rng.integers(0, 11, 40)
    exact = 1.0 - node_risk(model, poses, times, pred, np.zeros((0, 4))).collision
    cheap = np.array([bound.factor(*q, t) for q, t in zip(poses, times)])
    assert np.all(cheap >= exact - 1e-12)
    assert np.any(cheap < 0.9)  # not vacuous: the bound does bite near people


# -- the chosen branch -----------------------------------------------------------------------------

def footprint_points(pose):
    return polygon_samples(footprint_world(np.asarray(pose), FP.corners()), 0.05)


@pytest.mark.parametrize("heading", [math.pi / 2, math.pi, 0.0])
def test_a_person_standing_on_the_straight_path_is_passed_beyond_their_personal_zone(heading):
    """Facing across the path, toward the chair and away from it. Checked on the footprint
    sampled every 5 cm at every slot pose against the personal space's level set
    (``SocialScene.encroachment``, another implementation than the planner's)."""
    person = (3.0, 0.0, heading)
    p = planner(3, uncertainty=STILL)
    cycle = p.solve([0.0, 0.0, 0.0], [6.0, 0.0], {"t": 0.0, "people": standing(*person)}, 0.0, iterations=ITERATIONS)
    poses = cycle.plan.poses
    scene = social_scene([person])
    assert poses[-1, 0] > person[0] + 1.2  # past the person and the front of their space
    assert not any(scene.encroachment(footprint_points(q), 0.0).people.any() for q in poses)
    assert np.max(np.abs(poses[:, 1])) > 0.8  # it went around, not through
    # the straight line would have entered it
    assert any(scene.encroachment(footprint_points((x, 0.0, 0.0)), 0.0).people.any() for x in np.arange(0, 6, 0.1))


def test_with_nobody_around_the_branch_heads_to_the_goal():
    goal = np.array([4.0, 1.0])
    cycle = planner(4).solve([0.0, 0.0, 0.0], goal, {"t": 0.0}, 0.0, iterations=ITERATIONS)
    assert cycle.reached and cycle.branch.distance <= 0.5
    d = np.hypot(*(cycle.branch.poses[:, :2] - goal).T)
    assert d[-1] < 0.5 and np.all(np.diff(d) < 0.05)  # it approaches all the way (no detour)
    np.testing.assert_allclose(cycle.plan.commands[-1], [0.0, 0.0])  # and ends at rest


def test_a_goal_out_of_reach_gives_a_partial_plan_toward_it():
    cycle = planner(5).solve([0.0, 0.0, 0.0], [30.0, 0.0], {"t": 0.0}, 0.0, iterations=ITERATIONS)
    assert not cycle.reached and cycle.branch.depth > 0
    end = cycle.plan.poses[-1]
    assert end[0] > 4.0 and abs(end[1]) < 1.0  # well on the way, within the window (6 m ahead)
    assert np.all(np.isfinite(cycle.plan.commands))


def test_a_goal_inside_an_obstacle_gives_a_plan_to_a_safe_place_near_it():
    box = np.array([[3.0, -0.5, 4.0, -0.5], [4.0, -0.5, 4.0, 0.5], [4.0, 0.5, 3.0, 0.5], [3.0, 0.5, 3.0, -0.5]])
    goal = np.array([3.5, 0.0])
    cycle = planner(6).solve([0.0, 0.0, 0.0], goal, {"t": 0.0, "segments": box}, 0.0, iterations=ITERATIONS)
    poses = cycle.plan.poses
    for q in poses:  # never touches (sim.geometry's exact polygon distance, not the planner's test)
        corners = footprint_world(q, FP.corners())
        assert min(polygon_segment_distance(corners, s[:2], s[2:]) for s in box) > 0
    assert not cycle.reached and np.hypot(*(poses[-1, :2] - goal)) < 1.8  # from 3.5 m to beside the box


def test_a_goal_inside_a_personal_space_gives_a_plan_to_its_edge():
    person = (3.0, 0.0, math.pi / 2)
    cycle = planner(7, uncertainty=STILL).solve([0.0, 0.0, 0.0], person[:2], {"t": 0.0, "people": standing(*person)},
                                                0.0, iterations=ITERATIONS)
    poses = cycle.plan.poses
    scene = social_scene([person])
    assert not any(scene.encroachment(footprint_points(q), 0.0).people.any() for q in poses)
    assert not cycle.reached and np.hypot(*(poses[-1, :2] - person[:2])) < 2.0  # from 3 m to the space's edge


# -- the loop and the protocol ---------------------------------------------------------------------

def test_the_tree_is_reproducible_from_the_generators_seed():
    """Whatever OMPL's own generator did in between (another planner grows a tree first)."""
    snapshot = scene_with_people_and_walls()

    def grown(seed):
        p = planner(seed)
        return p, p.solve([0.0, 0.0, 0.0], [6.0, 0.5], snapshot, 0.0, iterations=500)

    (a, ca), (c, cc), (b, cb) = grown(11), grown(12), grown(11)
    pa, ea, _, sa = tree_arrays(a)
    pb, eb, _, sb = tree_arrays(b)
    assert np.array_equal(pa, pb) and np.array_equal(ea, eb) and np.array_equal(sa, sb)
    assert np.array_equal(ca.plan.commands, cb.plan.commands)
    assert len(tree_arrays(c)[0]) != len(pa) or not np.array_equal(tree_arrays(c)[1], ea)


def test_equal_nodes_are_told_apart_by_age_in_the_nearest_neighbour_distance():
    """Children of one parent at saturated commands are equal states: without an order among them
    OMPL's GNAT returns whichever its own random pivots reach first, and the tree differs between
    runs of one seed (about one in 20). The older node must be strictly nearer to every sample."""
    from planners.riskrrt.planner import _write

    p = planner(0)
    space = p._space
    sample, older, newer = space.allocState(), space.allocState(), space.allocState()
    _write(sample, (1.0, 0.5, 0.3, 0.7, 0.0), 0.0, 1.0, -1)
    for state, node in ((older, 17), (newer, 18)):
        _write(state, (0.1, 0.0, 0.05, 0.36, 0.07), 0.6, 0.9, node)
    near, far = space.distance(sample, older), space.distance(sample, newer)
    assert near < far and far - near < 1e-6  # an order, not a change of what is near


def test_the_next_cycle_replays_the_last_branch_from_where_the_robot_is():
    p = planner(8, fan=())
    first = p.solve([0.0, 0.0, 0.0], [5.0, 0.0], {"t": 0.0}, 0.0, iterations=800)
    k = 6  # two node steps of 3 slots later the robot is where the branch said
    state = np.concatenate([first.plan.poses[k], first.plan.commands[k - 1]])
    second = p.solve(state, [5.0, 0.0], {"t": 0.6}, 0.0, iterations=1)
    assert second.seeded == first.branch.depth - 2
    replayed = np.array([p._table.end(i) for i in range(1, second.seeded + 1)])
    np.testing.assert_allclose(replayed[:, :3], first.branch.poses[3 * 3::3][: second.seeded], atol=1e-12)
    assert second.branch.distance <= first.branch.distance + 1e-9  # the replay is a candidate


def test_risk_rrt_is_a_planner_and_refuses_bad_input_by_name():
    p = planner(9)
    assert isinstance(p, Planner)
    plan = p.plan([0.0, 0.0, 0.0], [2.0, 0.0], {"t": 1.5}, 0.02)
    assert isinstance(plan, TimedPlan) and plan.t0 == 1.5 and plan.poses.shape == (len(plan.commands) + 1, 3)
    for state in ([np.nan, 0.0, 0.0], [0.0, 0.0]):
        with pytest.raises(ValueError, match="risk-rrt: the state"):
            p.plan(state, [2.0, 0.0], {"t": 0.0}, 0.02)
    with pytest.raises(ValueError, match="risk-rrt: the goal"):
        p.plan([0.0, 0.0, 0.0], [2.0, np.inf], {"t": 0.0}, 0.02)


def test_at_the_goal_the_plan_is_a_stop_within_the_rate_bounds():
    cycle = planner(10).solve([4.0, 1.0, 0.3, 0.6, 0.4], [4.2, 1.1], {"t": 0.0}, 0.05)
    assert cycle.reached and cycle.nodes == 1
    u = np.vstack([[0.6, 0.4], cycle.plan.commands])
    assert np.all(np.abs(np.diff(u, axis=0)) <= LIM.du_max * cycle.plan.dt + 1e-12)
    np.testing.assert_allclose(u[-1], 0.0)


def test_between_nodes_of_equal_cost_the_oldest_is_chosen_whatever_the_order_listed():
    """OMPL lists its tree in the order of its nearest-neighbour structure, whose pivots come
    from a generator seeded by the clock, and equal nodes are common (the rtr chains share their
    first turn): the choice must not depend on that order (door_riskrrt --mode qp drove two
    different ways in about one run of four before)."""
    from planners.riskrrt.tree import Goal, NodeTable, Weights

    root = (0.0, 0.0, 0.0, 0.0, 0.0)
    table = NodeTable(root, 2)
    twin = [(1.0, 0.5, 0.3, 0.4, 0.1)] * 2
    for _ in range(3):  # nodes 1, 2 and 3 are the same state: equal (J)
        table.add(0, (0.4, 0.1), 0.3, twin)
    table.add(0, (0.4, -0.1), 0.3, [(1.0, -0.9, -0.3, 0.4, -0.1)] * 2)  # farther from the goal
    table.evaluate(lambda poses, times, slots: (np.zeros(len(poses)), np.zeros(len(poses))))
    goal, weights = Goal.of((3.0, 0.5), 0.5), Weights()
    orders = [np.array(o) for o in ([1, 2, 3, 4], [3, 2, 1, 4], [4, 2, 3, 1], [2, 4, 3, 1, 3])]
    assert {table.best(o, goal, weights, 0.5) for o in orders} == {1}


def test_with_every_branch_hit_at_its_first_node_the_one_that_gets_clear_is_chosen():
    """The chair already inside the walls' margin: every branch meets an obstacle at its first
    node, so S = 0 on all and their first obstacle nodes come at once. The branch that leaves the
    obstacle after one node beats the one that stays in it toward the goal (the least J alone
    drove on into the door frame, door run 1.8 / 1.0 m / right, start 2)."""
    from planners.riskrrt.tree import Goal, NodeTable, Weights

    root = (0.0, 0.0, 0.0, 0.5, 0.0)
    table = NodeTable(root, 1)
    on = table.add(0, (0.5, 0.0), 0.3, [(0.15, 0.0, 0.0, 0.5, 0.0)])  # toward the goal, hit
    on = table.add(on, (0.5, 0.0), 0.6, [(0.3, 0.0, 0.0, 0.5, 0.0)])  # still hit
    back = table.add(0, (0.2, 0.0), 0.3, [(0.1, 0.0, 0.0, 0.2, 0.0)])  # braking, hit
    back = table.add(back, (0.0, 0.0), 0.6, [(0.12, 0.0, 0.0, 0.0, 0.0)])  # clear
    hit = {1, 2, 3}
    table.evaluate(lambda poses, times, slots: (
        np.array([1.0 if k in hit else 0.0 for k in range(1, 5)]), np.zeros(4)))
    goal = Goal.of((3.0, 0.0), 0.5)
    assert table.best(np.arange(1, 5), goal, Weights(), 0.1, lookahead=0.6) == 0  # none alive
    assert table.safest(goal, Weights(), lookahead=0.6) == back

@pytest.mark.parametrize("bearing", [80.0, -120.0, 180.0])
def test_a_near_goal_to_the_side_is_reached_by_turning_in_place_not_by_a_loop(bearing):
    """The goal 0.6 m away at ``bearing`` degrees off the heading, nobody and no wall around: a
    differential drive turns in place to face it and drives there, a path about as long as the
    distance. Steering at full speed orbits such a goal, and before the turn-and-drive chain the
    plan was a 4 m loop (turned back into the goal from beyond it)."""
    a = math.radians(bearing)
    goal = np.array([0.6 * math.cos(a), 0.6 * math.sin(a)])
    cycle = planner(3).solve([0.0, 0.0, 0.0, 0.1, 0.0], goal, {"t": 0.0}, 0.1, iterations=300)
    poses = cycle.plan.poses
    path = float(np.sum(np.hypot(*np.diff(poses[:, :2], axis=0).T)))
    assert cycle.reached and np.hypot(*(poses[-1, :2] - goal)) <= 0.5
    assert path <= 0.6 + 0.1  # the drive, and the few cm the chair rolls while it brakes to turn
    turned = np.flatnonzero(np.abs(np.remainder(poses[:, 2] - a + np.pi, 2 * np.pi) - np.pi) < 0.05)
    assert turned.size and np.hypot(*poses[turned[0], :2]) < 0.05  # facing the goal before it moves off


def test_a_post_swept_between_two_slot_ends_is_a_collision():
    """Turning in place at 1 rad/s, the footprint's front-left corner moves 9 cm between two slot
    ends (0.1 s). A post where the corner passes halfway, at 0.05 rad, is outside the footprint at
    both slot ends (at 0 and 0.1 rad); the edge is checked halfway along each slot too, so the node
    is in collision (the checks at slot ends alone passed it, and a door's post so)."""
    from planners.riskrrt.tree import NodeTable

    corner = np.array([FP.length - FP.axle_from_rear, FP.width / 2])
    c, s = math.cos(0.05), math.sin(0.05)
    post = np.array([c * corner[0] - s * corner[1], s * corner[0] + c * corner[1]])
    segment = np.array([[post[0], post[1], post[0] + 1e-4, post[1]]])
    for heading in (0.0, 0.1):  # not at either slot end
        assert not static_collision(FP, [[0.0, 0.0, heading]], segment)[0]
    root = (0.0, 0.0, 0.0, 0.0, 1.0)
    table = NodeTable(root, 3)
    table.add(0, (0.0, 1.0), 0.3, SlotModel(LIM, 0.1).rollout(root, 0.0, 1.0, 3))
    seen = []

    def risk(poses, times, slots):
        seen.append(slots.shape)
        hit = static_collision(FP, slots.reshape(-1, 3), segment).reshape(slots.shape[:2]).max(axis=1)
        return np.maximum(hit, static_collision(FP, poses, segment)), np.zeros(len(poses))

    table.evaluate(risk)
    assert table.success[1] == 0.0
    assert seen == [(1, 5, 3)]  # two earlier slot ends and three halfway poses


def test_the_turn_chains_wall_test_keeps_every_pose_and_cuts_turns_finely():
    """``way_in._dense``, the poses the turn-and-drive chain is checked at: every given pose (a
    straight drive's too: a pair with no turn once added nothing, so the chain's drive was never
    tested against the walls) and, between two, poses at most ``_TURN_CHECK`` rad apart."""
    from planners.riskrrt.way_in import _TURN_CHECK, _dense

    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.1, 0.0, 0.3], [0.2, 0.0, 0.3], [0.2, 0.0, -0.1]])
    d = _dense(poses)
    for p in poses:  # every given pose is among them
        assert np.min(np.hypot(*(d[:, :2] - p[:2]).T) + np.abs(d[:, 2] - p[2])) < 1e-12
    assert np.all(np.abs(np.diff(d[:, 2])) <= _TURN_CHECK + 1e-12)
    assert len(d) == 1 + 6 + 1 + 1 + 8  # 0.3 rad in 6 cuts, two straight steps, -0.4 rad in 8


def test_the_turn_chain_is_not_built_through_a_wall_on_its_drive():
    """The goal 2 m to the left, a wall across the way at 1.3 m: the turn in place is clear, the
    drive is not, so there is no turn chain (and without the wall there is one)."""
    from planners.riskrrt.tree import Goal, NodeTable
    from planners.riskrrt.way_in import turn_drive_chain

    p = planner(0)
    root, goal = (0.0, 0.0, 0.0, 0.0, 0.0), Goal.of([0.0, 2.0], p.config.goal_tolerance)
    p._reset_tree(root, goal)
    wall = np.array([[-1.0, 1.3, 1.0, 1.3]])
    for segments, built in ((wall, False), (np.zeros((0, 4)), True)):
        chain = turn_drive_chain(p.config, p.motion, p._window, NodeTable(root, p.config.slots), root, goal, segments)
        assert bool(chain) is built
