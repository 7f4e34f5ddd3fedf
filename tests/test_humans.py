"""Simulated people (sim/humans.py) and the group_joining task through the runner."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest

from qpctl.fformation import fformation
from qpctl.frames import Mount
from qpctl.robots import Footprint
from sim.config import CONFIGS, ConfigError, load_scenario, validate, Scenario
from sim.geometry import footprint_world
from qpctl.clearance import disc_clearance, nearest_obstacles
from sim.humans import Crowd, Group, Walker, footprint_distance, observe_group, starts_around, visible
from sim.report import write_trajectory
from sim.runner import GROUP_COLUMNS, run_variant
from sim.sensors import laser_scan

LASER = Mount(l=0.8, w=0.0, h=0.35, theta=0.0, fov=np.deg2rad(240.0))
FP = Footprint()
DT = 0.05


def chair_at(x, y, theta):
    return footprint_world(np.array([x, y, theta]), FP.corners())


def test_walker_walks_its_path_at_its_speed():
    w = Walker(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]]))
    for _ in range(100):  # 5 s at 0.8 m/s: 4 m, at the corner
        w.step(DT, None)
    np.testing.assert_allclose(w.position(), [4.0, 0.0], atol=1e-9)
    for _ in range(200):
        w.step(DT, None)
    np.testing.assert_allclose(w.position(), [4.0, 3.0], atol=1e-9)  # stops at the end
    np.testing.assert_allclose(w.velocity(), 0.0)


def test_walker_stops_for_the_chair_ahead_and_goes_on_when_it_leaves():
    w = Walker(np.array([[0.0, 0.0], [10.0, 0.0]]))
    chair = chair_at(3.0, 0.0, np.pi / 2)  # across the path, 2.65 m ahead of its nearest side
    gaps = []
    for _ in range(100):
        w.step(DT, chair)
        gaps.append(float(footprint_distance(np.array([3.0, 0.0, np.pi / 2]), FP, w.position()[None, :])[0]))
    assert w.v == 0.0
    # decelerating at 1 m/s^2 from 0.8 m/s takes 0.32 m: it stops between 0.68 and 1 m away
    assert 0.6 < gaps[-1] <= 1.0 and min(gaps) == gaps[-1]
    for _ in range(40):
        w.step(DT, chair_at(3.0, 5.0, np.pi / 2))  # the chair moved away
    assert w.v == pytest.approx(0.8)


def test_walker_ignores_a_chair_beside_or_behind():
    w = Walker(np.array([[0.0, 0.0], [10.0, 0.0]]))
    for _ in range(20):
        w.step(DT, chair_at(0.5, 1.3, 0.0))  # beside the path: 0.95 m to the side, abreast
        w.step(DT, chair_at(w.position()[0] - 1.5, 0.0, 0.0))  # following behind
    assert w.v == pytest.approx(0.8)


def test_group_moves_rigidly():
    members = np.array([[-0.5, 0.0, np.pi / 2], [0.5, 0.0, np.pi / 2]])
    g = Group(members, np.array([-0.07, -0.07]))
    f0 = g.formation()
    for _ in range(200):
        g.step(DT)
    f = g.formation()
    np.testing.assert_allclose(f.o_center - f0.o_center, [-0.7, -0.7], atol=1e-9)
    assert f.o_radius == f0.o_radius
    np.testing.assert_allclose(f.members[:, 2], members[:, 2])


def test_laser_field_of_view_and_range():
    pose = np.array([0.0, 0.0, 0.0])  # laser at (0.8, 0), looking along +x
    ray = lambda deg: [0.8 + 2.0 * np.cos(np.deg2rad(deg)), 2.0 * np.sin(np.deg2rad(deg))]  # noqa: E731
    pts = np.array([[3.0, 0.0], ray(119.5), ray(-120.5), [0.8 + 5.7, 0.0]])
    # ahead; 119.5 degrees (in); -120.5 degrees (out); beyond 5.6 m
    assert visible(pose, LASER, 5.6, pts).tolist() == [True, True, False, False]


def test_observation_needs_the_whole_group_in_view():
    crowd = Crowd.from_spec([{"path": [[1.0, 2.0], [3.0, 2.0]]}],
                            [{"members": [[4.0, -0.5, np.pi], [4.0, 0.5, np.pi]]}])
    group, people = observe_group(np.array([0.0, 0.0, 0.0]), LASER, 5.6, crowd, FP)
    assert group is not None and group.valid
    assert people.shape == (3, 4)
    np.testing.assert_allclose(people[:2, :2], [[4.0, -0.5], [4.0, 0.5]])  # robot frame at the origin
    np.testing.assert_allclose(people[2, 2:], [0.8, 0.0])
    group, _ = observe_group(np.array([0.0, 0.0, np.pi]), LASER, 5.6, crowd, FP)
    assert group is None  # behind the chair


def test_starts_are_around_and_in_front_of_the_group():
    f = fformation(np.array([[-0.5, 0.0, np.pi / 2], [0.5, 0.0, np.pi / 2]]))
    from qpctl.fformation import meeting_point

    mp = meeting_point(f, clearance=1.0)
    s = starts_around(f, mp, np.random.default_rng(0), 200)
    r = np.hypot(*(s[:, :2] - f.o_center).T)
    assert np.all((r >= 3.0) & (r <= 6.0))
    assert np.all((s[:, :2] - f.o_center) @ (mp.pose[:2] - f.o_center) >= -1e-9)


def test_bad_people_spec_is_a_config_error():
    with pytest.raises(ConfigError, match="exactly one of pose and path"):
        validate(Scenario, {"name": "x", "world": {"people": [{"pose": [0, 0, 0], "path": [[0, 0], [1, 0]]}]}}, "s")
    with pytest.raises(ConfigError, match="needs a group"):
        validate(Scenario, {"name": "x", "task": "group_joining", "mode": "autonomous"}, "s")


def test_asc_run_joins_the_pair(tmp_path):
    run = run_variant(CONFIGS / "scenarios" / "group_pair.yaml")
    m = run.result["metrics"]
    assert m["joined"] and m["reached_goal"] and m["meeting_error"] < 0.1 and m["facing_error_deg"] < 5
    assert m["o_space_entries"] == 0 and m["collisions"] == 0 and m["in_view_after_turn"]
    assert m["min_distance_people"] > 0.5
    # the trajectory carries the joining measures of every tick; its last row is the result's
    write_trajectory(run, tmp_path)
    rows = list(csv.DictReader((tmp_path / "trajectory.csv").read_text().splitlines()))
    assert len(rows) == len(run.rows["t"]) and set(GROUP_COLUMNS) <= set(rows[0])
    assert float(rows[-1]["meeting_error"]) == pytest.approx(m["meeting_error"], abs=1e-6)
    assert float(rows[-1]["facing_error"]) == pytest.approx(np.deg2rad(m["facing_error_deg"]), abs=1e-6)
    assert min(float(r["o_space_clearance"]) for r in rows) == pytest.approx(m["min_o_space_clearance"], abs=1e-6)


def test_a_walking_group_is_joined_by_walking_with_it_at_its_meeting_point():
    """6.5.3's moving pair (0.1 m/s at -135 degrees): the meeting point walks, so a differential
    drive that keeps station at it heads along the walk and cannot also face the O-space (the
    facing error stays near 73 degrees). Joined is then within 0.1 m of the meeting point,
    heading along the group's motion within 5 degrees, to the end of the run."""
    run = run_variant(CONFIGS / "scenarios" / "group_moving.yaml")
    m, r = run.result["metrics"], run.rows
    assert m["joined"] and m["meeting_error"] < 0.1 and m["heading_error_deg"] < 5.0
    assert m["facing_error_deg"] > 45.0  # the standing group's test would say not joined
    after = r["t"] >= m["time_to_join"]
    assert after.sum() > 100 and np.all(r["meeting_error"][after] <= 0.1)
    along = np.unwrap(r["theta"][after]) - np.arctan2(-1.0, -1.0)
    assert np.all(np.abs(np.remainder(along + np.pi, 2 * np.pi) - np.pi) <= np.deg2rad(5.0))
    speed = np.hypot(np.diff(r["x"][after]), np.diff(r["y"][after])) / np.diff(r["t"][after])
    assert np.median(speed) == pytest.approx(0.1, abs=0.01)  # it walks with the group
    # a standing group has no direction of motion: the heading measure is absent
    standing = run_variant(CONFIGS / "scenarios" / "group_pair.yaml").result["metrics"]
    assert standing["heading_error_deg"] is None and np.all(np.isnan(
        run_variant(CONFIGS / "scenarios" / "group_pair.yaml").rows["heading_error"]))


def test_qp_form_keeps_walkers_out_of_the_intimate_zone():
    """6.5.3's second scenario, first 30 s (both walkers cross): no contact and no entry of
    the footprint into anyone's 0.45 m intimate zone."""
    scn, _ = load_scenario(CONFIGS / "scenarios" / "group_walkers.yaml")
    from sim.runner import prepare, simulate

    scn = scn.model_copy(update={"duration": 30.0})
    m = simulate(prepare(scn, CONFIGS / "scenarios")).result["metrics"]
    assert m["collisions"] == 0 and m["intimate_entries"] == 0 and m["min_distance_people"] > 0.2


# -- the laser's returns from the walls, and the group QP's rows on them -------------------------
def test_laser_scan_hits_the_nearest_wall_within_its_view_and_range():
    walls = np.array([[-5.0, 1.0, 5.0, 1.0], [-5.0, 2.0, 5.0, 2.0], [3.0, -5.0, 3.0, 5.0]])
    pts = laser_scan(np.zeros(3), LASER, 5.6, walls, resolution=np.deg2rad(0.5))
    bearing = np.arctan2(pts[:, 1], pts[:, 0] - LASER.l)
    rng = np.hypot(pts[:, 0] - LASER.l, pts[:, 1])
    assert len(pts) and np.all(np.abs(bearing) <= LASER.fov / 2 + 1e-12) and np.all(rng <= 5.6)
    # each return lies on the nearest wall along its beam: y = 1 (never the hidden y = 2), or x = 3
    on_near = np.isclose(pts[:, 1], 1.0, atol=1e-9) | np.isclose(pts[:, 0], 3.0, atol=1e-9)
    assert on_near.all() and not np.any(np.isclose(pts[:, 1], 2.0))
    # where both lie ahead, the nearer one along the beam: y = 1 short of x = 3, x = 3 below y = 1
    assert np.all(pts[:, 0] <= 3.0 + 1e-9) and np.all(pts[:, 1] <= 1.0 + 1e-9)
    assert np.any(pts[:, 1] < 1.0 - 1e-3) and np.any(pts[:, 0] < 3.0 - 1e-3)  # both walls are hit
    # the same walls seen from a turned and moved pose, in that pose's frame
    pose = np.array([0.5, -0.5, 0.3])
    moved = laser_scan(pose, LASER, 5.6, walls)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    world = pose[:2] + moved @ np.array([[c, s], [-s, c]])
    assert (np.isclose(world[:, 1], 1.0, atol=1e-9) | np.isclose(world[:, 0], 3.0, atol=1e-9)).all()
    assert laser_scan(np.zeros(3), LASER, 0.5, walls).shape == (0, 2)  # nothing within 0.5 m


def test_nearest_obstacles_keeps_one_point_per_sector_within_reach():
    wall = np.column_stack([np.linspace(-3, 3, 601), np.full(601, -0.6)])  # a wall along the right side
    far = np.array([[0.0, 4.0]])
    kept, clearance = nearest_obstacles(FP, np.vstack([wall, far]), reach=1.0, sectors=24)
    sector = np.floor((np.arctan2(kept[:, 1], kept[:, 0]) + np.pi) / (2 * np.pi) * 24)
    assert len(np.unique(sector)) == len(kept)  # one per sector
    assert not np.any(np.all(kept == far, axis=1))  # beyond reach
    d = disc_clearance(FP, kept, 0.0).d
    np.testing.assert_array_equal(clearance.d, d)  # the clearances of the points returned
    assert np.all(d <= 1.0) and np.all(np.diff(d) >= 0)  # nearest first
    # the nearest point of the whole wall is among them: the side's 0.25 m
    assert d[0] == pytest.approx(0.6 - 0.35, abs=1e-9)


def test_the_group_qp_keeps_off_a_wall_the_orbit_law_touches():
    """group_by_wall: the orbit law alone drives the footprint into the wall on its way to the
    meeting point between the pair and the wall; the QP with the laser's wall rows keeps its
    margin from it and still joins."""
    from sim.runner import prepare, simulate

    scn, base = load_scenario(CONFIGS / "scenarios" / "group_by_wall.yaml")
    auto, qp = (simulate(prepare(scn, base, m)).result["metrics"] for m in ("autonomous", "qp"))
    assert auto["collisions"] >= 1 and auto["min_clearance"] == 0.0
    assert qp["collisions"] == 0 and qp["min_clearance"] > 0.02  # the barrier's 0.05 m, less a tick's overshoot
    assert qp["joined"] and qp["o_space_entries"] == 0


def test_the_group_qp_remembers_the_wall_its_laser_no_longer_sees():
    """Beside a wall in a 5.5 m hall, the chair drives along it and then turns in place, which
    swings its back into the wall behind the laser's 240-degree view. The wall rows come from
    the returns remembered by odometry; with the current scan alone the back touched the wall."""
    from sim.runner import prepare, simulate

    scn, base = _hall(5.5, (23.0, 2.0, 3.14), 30.0)
    run = simulate(prepare(scn, base))
    m = run.result["metrics"]
    assert m["collisions"] == 0 and m["min_clearance"] > 0.02
    # where the footprint comes nearest the wall (y = 2.75) behind the laser's view, it still
    # keeps its margin: those rows came from memory
    unseen = []
    for x, y, th, d in zip(*(run.rows[c] for c in ("x", "y", "theta", "clearance"))):
        corner = chair_at(x, y, th)[np.argmax(chair_at(x, y, th)[:, 1])]
        c, s = np.cos(th), np.sin(th)
        px, py = (np.array([corner[0], 2.75]) - (x, y)) @ np.array([[c, -s], [s, c]])
        if abs(np.arctan2(py - LASER.w, px - LASER.l)) > LASER.fov / 2:
            unseen.append(2.75 - corner[1])
    assert 0.02 < min(unseen) < 0.1


def _hall(width: float, start, duration: float):
    scn, base = load_scenario(CONFIGS / "scenarios" / "group_by_wall.yaml")
    world = scn.world.model_copy(update={"corridor": scn.world.corridor.model_copy(update={"width": width})})
    return scn.model_copy(update={"world": world, "robot": scn.robot.model_copy(update={"start": list(start)}),
                                  "duration": duration}), base


def test_ticks_without_a_scan_keep_the_wall_memory():
    """The laser scans at 10 Hz against the 20 Hz control loop: on the ticks between scans
    (obstacles None) the walls in view are still rows. Clearing them there let the chair hit
    the wall of group_by_wall."""
    from sim.runner import prepare, simulate

    scn, base = load_scenario(CONFIGS / "scenarios" / "group_by_wall.yaml")
    run = simulate(prepare(scn, base), tamper=lambda k, o: o if k % 2 == 0 else replace(o, obstacles=None))
    m = run.result["metrics"]
    assert m["collisions"] == 0 and m["min_clearance"] > 0.02 and m["joined"]


def test_the_turn_toward_a_group_not_seen_keeps_off_the_wall():
    """Beside the wall with the group behind, out of the laser's view: the turn in place of
    6.4.3 swings the front corner toward the wall; in qp mode it runs under the wall rows too."""
    from sim.runner import prepare, simulate

    scn, base = _hall(5.5, (23.0, 2.0, 0.0), 20.0)
    run = simulate(prepare(scn, base))
    assert "group_not_seen" in run.rows["faults"][0]
    m = run.result["metrics"]
    assert m["collisions"] == 0 and m["min_clearance"] > 0.02
