"""The navigation ``qp`` mode's wall barrier (issue 12, standard doors): from the laser's returns,
which leave a door's opening free, instead of the corridor features' two unbroken wall lines,
which hold the chair at the door's wall line whatever the door.

The closed-loop runs are ``door_riskrrt`` without its planner: the route follower's v_r (to the
door's axis on the centre line, then through the door) shared with the ideal user by (7.7) under
the barriers. The clearance checked is the simulator's exact polygon distance to the wall
segments (``sim.geometry``), never the barrier's own points.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpctl.config import ControllerConfig
from qpctl.frames import Mount
from qpctl.memory.laser import NEAR_KEEP, OBSTACLE_CELL, LaserMemory
from qpctl.memory.odometry import Motion
from qpctl.observation import Observation
from qpctl.robots import Footprint, Unicycle
from qpctl.terms.walls import walls_scanned
from sim.config import Scenario, load_scenario, validate
from sim.geometry import footprint_world
from sim.runner import prepare, simulate
from sim.sensors import laser_scan

FOOTPRINT = Footprint()  # 1.2 x 0.7 m, the front 0.85 m ahead of the axle
LASER = Mount(l=0.8, fov=np.deg2rad(240.0))  # configs/sensors/laser.yaml
D_SAFE, GAMMA, REACH = ControllerConfig().wall_safe, 1.0, 1.5


def _wall_ahead(gap: float) -> np.ndarray:
    """A wall 0.15 m ahead of the chair's front (x = 1.0 in F_r) with an opening |y| < gap / 2."""
    if gap <= 0:
        return np.array([[1.0, -5.0, 1.0, 5.0]])
    return np.array([[1.0, -5.0, 1.0, -gap / 2], [1.0, gap / 2, 1.0, 5.0]])


def _fastest_forward(pose: np.ndarray, segments: np.ndarray) -> float:
    """The largest v the barrier rows admit for u = (v, 0) at ``pose`` (inf: no row bounds it)."""
    rows = walls_scanned(laser_scan(pose, LASER, 5.6, segments), FOOTPRINT, REACH, D_SAFE, GAMMA)
    if rows.task is None:
        return np.inf
    a, lower = rows.task.A[:, 0], rows.task.lower
    closing = a < 0  # d falls as the chair drives forward: v <= lower / a
    return float(np.min(lower[closing] / a[closing], initial=np.inf))


@pytest.mark.parametrize("gap", [0.9, 1.0, 1.2])
def test_the_laser_barrier_lets_the_chair_through_a_door_and_stops_it_at_a_wall(gap):
    """The chair centred on the opening, its front from 0.3 m before the wall line to 0.3 m
    past it. The frame's corners keep (gap - 0.7) / 2 >= 2 d_safe from the footprint's sides,
    so the barrier slows the approach but admits a forward speed all the way through; an
    unbroken wall admits none once the front is d_safe from it (d_dot >= -gamma (d - d_safe))."""
    depths = np.linspace(-0.3, 0.3, 61)  # the front's distance past the wall line x = 1.0
    through = [_fastest_forward(np.array([0.15 + s, 0.0, 0.0]), _wall_ahead(gap)) for s in depths]
    assert min(through) > 0.1  # m/s, at gamma = 1
    stopped = _fastest_forward(np.array([0.15 - D_SAFE, 0.0, 0.0]), _wall_ahead(0.0))
    assert stopped == pytest.approx(0.0, abs=1e-9)
    assert _fastest_forward(np.array([0.15 - D_SAFE - 0.1, 0.0, 0.0]), _wall_ahead(0.0)) > 0.0


def test_a_remembered_door_frame_stays_within_one_cell_of_the_barrier():
    """The frame's corner leaves the laser's view as the chair drives past it: the memory keeps
    it to within a cell's diagonal, which is what the barrier's d_safe must exceed."""
    corner = np.array([1.5, 0.6])  # a wall along the corridor ending at a door, left of the chair
    segments = np.array([[-3.0, 0.6, *corner]])
    memory = LaserMemory(LASER, FOOTPRINT, REACH)
    pose, robot, u, dt = np.zeros(3), Unicycle(), np.array([0.3, 0.0]), 0.05
    for _ in range(80):  # 1.2 m: the corner is then 0.3 m ahead of the axle, behind the laser's view
        memory.see(Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, obstacles=laser_scan(pose, LASER, 5.6, segments)))
        pose = robot.integrate(pose, u, dt)
        memory.carry(Motion.of(robot, u, dt))
    c, s = np.cos(pose[2]), np.sin(pose[2])
    seen = (corner - pose[:2]) @ np.array([[c, -s], [s, c]])
    assert np.degrees(abs(np.arctan2(seen[1], seen[0] - LASER.l))) > 120.0  # out of view
    assert np.min(np.hypot(*(memory.points - seen).T)) <= OBSTACLE_CELL * np.sqrt(2.0)
    assert OBSTACLE_CELL * np.sqrt(2.0) < D_SAFE


def test_a_scan_without_a_return_does_not_clear_what_is_next_to_the_chair():
    """A laser passing through a doorway sees the frame edge-on and gives no return off it: the
    frame must stay remembered while it is within NEAR_KEEP of the footprint; farther in view,
    the scan replaces the memory."""
    near, far = np.array([1.0, 0.3]), np.array([1.8, 0.0])  # 0.15 m and 0.95 m ahead of the front, in view
    memory = LaserMemory(LASER, FOOTPRINT, REACH)

    def scan(points):
        memory.see(Observation(t=0.0, v_op=np.zeros(2), joystick_t=0.0, obstacles=np.asarray(points).reshape(-1, 2)))

    scan([near, far])
    scan([])
    assert 0.15 <= NEAR_KEEP and len(memory.points) == 1 and np.allclose(memory.points[0], near)


@pytest.mark.parametrize("start", [(3.3463, 0.0916, 0.0918)])
def test_on_risk_rrt_s_plan_the_qp_mode_passes_a_door_without_touching_its_frame(start):
    """scripts/eval_doors.py's run that touched (2.0 m corridor, 1.0 m door on the right, its
    sixth start): the laser lost the frame as it passed through the doorway, and the chair's
    side drove into it (clearance 0 at t = 8.7 s)."""
    scn, base = load_scenario("door_riskrrt")
    data = scn.model_dump(mode="json")
    data["world"]["corridor"].update(width=2.0, length=12.0, doors=[{"side": "right", "at": 6.0, "width": 1.0}])
    data.update(mode="qp", seed=5, duration=30.0)
    data["robot"]["start"] = list(start)
    data["user"].update(goal=[6.0, -2.5], route=[[6.0, 0.0]])
    run = simulate(prepare(validate(Scenario, data, "scenario"), base))
    assert run.result["metrics"]["collisions"] == 0 and np.min(run.rows["clearance"]) > 0.01



def test_the_planner_alone_keeps_its_wall_margin_through_a_door_it_once_clipped():
    """scripts/eval_doors.py's autonomous run that touched (1.8 m corridor, 1.0 m door on the
    right, its third start): the plan passed the doorpost by 2.1 cm at 0.75 m/s with omega at
    its bound, nothing left for the tracker's feedback, and the chair's corner met the post
    (clearance 0 at t = 4.25 s). With the wall margin the plans keep 3 cm, and the run keeps
    more than a centimetre."""
    scn, base = load_scenario("door_riskrrt")
    data = scn.model_dump(mode="json")
    data["world"]["corridor"].update(width=1.8, length=12.0, doors=[{"side": "right", "at": 6.0, "width": 1.0}])
    data.update(mode="autonomous", seed=2, duration=30.0)
    data["robot"]["start"] = [3.470628, 0.398503, -0.137611]
    data["user"].update(goal=[6.0, -2.4], route=[[6.0, 0.0]])
    run = simulate(prepare(validate(Scenario, data, "scenario"), base))
    assert run.result["metrics"]["reached_goal"] and np.min(run.rows["clearance"]) > 0.01

@pytest.fixture(scope="module")
def door_route():
    scn, base = load_scenario("door_riskrrt")
    data = scn.model_dump(mode="json")
    data.update(planner=None, mode="qp", name="door_route")
    return validate(Scenario, data, "scenario"), base


def _beyond_wall_line(rows, setup) -> np.ndarray:
    """How far each tick's footprint reaches past the door's wall line [m] (a right-wall door)."""
    wall_y, corners = setup.world.doors[0].wall_y, setup.robot.footprint.corners()
    return np.array([wall_y - footprint_world(np.array(p), corners)[:, 1].min()
                     for p in zip(rows["x"], rows["y"], rows["theta"])])


def test_the_qp_mode_takes_the_chair_through_the_door_on_the_laser_walls(door_route):
    setup = prepare(*door_route)
    run = simulate(setup)
    m = run.result["metrics"]
    assert m["reached_goal"] and m["collisions"] == 0 and m["bound_violations"] == 0
    assert np.min(run.rows["clearance"]) > 0.0


@pytest.mark.parametrize("width, door, side", [(2.0, 0.8, "left"), (1.8, 0.8, "right")])
def test_a_door_too_narrow_for_the_route_leaves_the_chair_off_the_frame(door_route, width, door, side):
    """The route follower turns toward the door while driving, which a 0.8 m door does not
    leave room for at d_safe: the barrier holds the chair, on every point of the frame it has
    seen, the corners behind the laser's view included (a memory thinned to 5 cm cells let the
    chair's rear corner reach the frame in both cases)."""
    scn, base = door_route
    data = scn.model_dump(mode="json")
    beyond = width / 2 + 1.5
    data["world"]["corridor"].update(width=width, doors=[{"side": side, "at": 5.0, "width": door}])
    data["user"]["goal"] = [5.0, beyond if side == "left" else -beyond]
    run = simulate(prepare(validate(Scenario, data, "scenario"), base))
    assert run.result["metrics"]["collisions"] == 0 and np.min(run.rows["clearance"]) > 0.0


def test_on_the_features_walls_alone_the_chair_stops_at_the_door_wall_line(door_route):
    """Without a scan the barrier falls back on the features' walls, which have no door."""
    setup = prepare(*door_route)
    run = simulate(setup, tamper=lambda k, obs: replace(obs, obstacles=None))
    assert not run.result["metrics"]["reached_goal"] and run.result["metrics"]["collisions"] == 0
    assert np.max(_beyond_wall_line(run.rows, setup)) < 0.0


def test_the_receding_horizon_enters_the_doorway_on_the_laser_walls(door_route):
    """``qp_mpc`` keeps the same returns away (the nearest per sector, as points for its discs):
    on the features' walls it stopped the chair ``d_safe`` before the door's wall line; on the
    returns the chair enters the doorway, the frame kept off. (With only the route follower's
    v_r it then stays against the frame: the user's early turn, and the discs cover 5 cm more
    than the footprint on each side; on Risk-RRT's plan, ``asc run door_riskrrt --mode qp_mpc``,
    it reaches the goal.)"""
    scn, base = door_route
    setup = prepare(scn.model_copy(update={"mode": "qp_mpc", "duration": 12.0}), base)
    run = simulate(setup)
    assert run.result["metrics"]["collisions"] == 0 and run.result["metrics"]["bound_violations"] == 0
    assert np.min(run.rows["clearance"]) > 0.0
    assert np.max(_beyond_wall_line(run.rows, setup)) > 0.2


def test_the_footprint_distance_is_the_disc_clearance_of_radius_zero():
    """What the laser memory keeps per point each tick is disc_clearance's d, inside the
    footprint (negative), on its edges and outside, for any footprint."""
    from qpctl.clearance import disc_clearance, footprint_distance

    rng = np.random.default_rng(3)
    for fp in (FOOTPRINT, Footprint(0.9, 0.6, 0.1), Footprint(2.0, 1.0, 1.5)):
        corners = fp.corners()
        P = np.vstack([rng.uniform(-3.0, 3.0, (500, 2)), corners, 0.5 * (corners + np.roll(corners, 1, axis=0))])
        np.testing.assert_allclose(footprint_distance(fp, P), disc_clearance(fp, P, 0.0).d, rtol=0, atol=1e-15)
