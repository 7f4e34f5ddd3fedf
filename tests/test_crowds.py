"""planners.crowds: the ETH/UCY replay against the raw files, and the crowd measures on hand-made
episodes whose answers are known in closed form (a straight pass at a known distance, a person
walking into a chair at rest, a walking pair's O-space crossed head-on)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planners.crowds import (
    SCENES,
    Crossing,
    CrowdReplay,
    Loop,
    Measures,
    Route,
    Schedule,
    Trace,
    crossings,
    measure,
    parse_groups,
    parse_obsmat,
    run,
)
from planners.crowds.measures import people_distances
from planners.riskrrt import RiskModel
from planners.riskrrt.planner import RiskRRT, RiskRRTConfig
from qpctl.fformation import BODY_RADIUS
from qpctl.robots import Footprint

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "eth_ucy" / "original"
HAVE_DATA = all((DATA / s.folder / "obsmat.txt").is_file() for s in SCENES.values())
FP = Footprint()  # 1.2 x 0.7 m, axle 0.35 m from the rear: the rectangle spans x in [-0.35, 0.85]
DT = 0.05
PERIOD = 0.04  # s per frame number (the UCY videos' 25 fps)


def obsmat(rows) -> str:
    """obsmat.txt text from (t, id, x, y) rows (velocity columns left 0: the replay ignores them)."""
    return "\n".join(f"{t / PERIOD:.1f} {pid} {x} 0.0 {y} 0.0 0.0 0.0" for t, pid, x, y in rows)


def replay_of(rows, groups: str = "") -> CrowdReplay:
    return CrowdReplay.from_obsmat(parse_obsmat(obsmat(rows)), PERIOD, parse_groups(groups), "hand-made")


def straight(v: float, duration: float, y: float = 0.0, goal=(100.0, 0.0)) -> Trace:
    """The chair driving along +x at v from (0, y), ``duration`` seconds in ticks of DT."""
    n = int(round(duration / DT))
    t = DT * np.arange(n + 1)
    poses = np.column_stack([v * t, np.full(n + 1, y), np.zeros(n + 1)])
    return Trace(times=t, poses=poses, commands=np.tile([v, 0.0], (n, 1)), goal=np.array(goal, dtype=float))


# -- the replay --------------------------------------------------------------------------------------


def test_a_person_moves_on_the_straight_segment_between_annotations():
    rep = replay_of([(0.8, 7, 3.0, 1.0), (0.0, 7, 1.0, 2.0), (0.4, 7, 2.0, 1.0), (0.4, 9, 5.0, 5.0)])  # unsorted
    at = rep.at(0.1)  # a quarter of the way from (1, 2) to (2, 1)
    assert at.ids.tolist() == [7]  # person 9 exists only at t = 0.4
    np.testing.assert_allclose(at.positions[0], [1.25, 1.75], atol=1e-12)
    np.testing.assert_allclose(at.velocities[0], [2.5, -2.5], atol=1e-12)  # (1, -1) m in 0.4 s
    assert at.headings[0] == pytest.approx(-math.pi / 4)
    at = rep.at(0.4)
    assert sorted(at.ids.tolist()) == [7, 9]
    np.testing.assert_allclose(at.positions[at.ids.tolist().index(7)], [2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(at.velocities[at.ids.tolist().index(7)], [2.5, 0.0], atol=1e-12)  # the next segment
    assert rep.at(0.81).count == 0 and rep.at(-0.01).count == 0


def test_groups_keep_lines_of_two_ids_or_more_and_known_people():
    groups = parse_groups("1 2\n\n3\n 4   5 6 \n")
    assert groups == ((1, 2), (4, 5, 6))
    rep = replay_of([(0.0, 1, 0.0, 0.0), (0.0, 2, 1.0, 0.0), (0.0, 4, 2.0, 0.0), (0.0, 5, 3.0, 0.0)], "1 2\n4 5 6\n")
    assert rep.groups == ((1, 2), (4, 5))  # 6 is in no row
    assert rep.at(0.0).group_of.tolist() == [0, 0, 1, 1]


def test_bad_obsmat_rows_are_refused():
    with pytest.raises(ValueError, match="8 columns"):
        parse_obsmat("1 2 3\n")
    with pytest.raises(ValueError, match="two rows at one frame"):
        replay_of([(0.0, 1, 0.0, 0.0), (0.0, 1, 1.0, 0.0)])


def _raw_rows(path: Path) -> list[list[float]]:
    """The file read without the project's parser: plain split lines."""
    return [[float(w) for w in line.split()] for line in path.read_text().splitlines() if line.strip()]


@pytest.mark.skipif(not HAVE_DATA, reason=f"ETH/UCY data not found at {DATA}")
@pytest.mark.parametrize("scene, row", [("eth", 0), ("eth", 1000), ("zara01", 2500), ("students03", 7)])
def test_the_replay_has_a_raw_row_where_and_when_the_file_says(scene, row):
    """A row's time is frame * frame_period: 0.4 s per 6 frames in seq_eth (the original annotation,
    not the benchmark copy re-sampled every 10 frame numbers), per 10 frames elsewhere."""
    seq = SCENES[scene]
    raw = _raw_rows(DATA / seq.folder / "obsmat.txt")
    frame, pid, x, _, y = raw[row][:5]
    tracks: dict[float, list[float]] = {}
    for r in raw:
        tracks.setdefault(r[1], []).append(r[0])
    step = min(min(np.diff(sorted(f))) for f in tracks.values() if len(f) > 1)  # frame numbers per annotation
    period = {6: 0.4 / 6, 10: 0.04}[int(step)]
    assert seq.frame_period == pytest.approx(period)
    rep = CrowdReplay.from_obsmat(parse_obsmat((DATA / seq.folder / "obsmat.txt").read_text()), seq.frame_period)
    at = rep.at(frame * period)
    k = at.ids.tolist().index(int(pid))
    np.testing.assert_allclose(at.positions[k], [x, y], atol=1e-12)
    gaps = np.diff(sorted(tracks[pid])) * period
    assert np.median(gaps) == pytest.approx(0.4)  # one annotation every 0.4 s


@pytest.mark.skipif(not HAVE_DATA, reason=f"ETH/UCY data not found at {DATA}")
def test_eth_speeds_are_walking_speeds_with_the_original_frame_step():
    """With 0.4 s per 6 frames, seq_eth's people walk at 1-2 m/s (the re-sampled benchmark copy read
    at 0.4 s per row gives ~2.45 m/s, the known error); the replay's slope matches the file's own
    central-difference velocities there."""
    seq = SCENES["eth"]
    table = parse_obsmat((DATA / seq.folder / "obsmat.txt").read_text())
    rep = CrowdReplay.from_obsmat(table, seq.frame_period)
    speeds = np.hypot(*rep.slopes.T)
    assert 1.0 < float(np.median(speeds)) < 1.7
    first = rep.first[0]  # the first row of a person: the file's velocity is the forward difference
    np.testing.assert_allclose(rep.slopes[first], table[np.lexsort((table[:, 0], table[:, 1]))][first, [5, 7]],
                               atol=1e-5)


# -- the measures ------------------------------------------------------------------------------------


def test_a_straight_pass_at_a_known_distance():
    """A person standing at (5, 1); the chair drives along y = 0 at 1 m/s. Its rectangle's top edge is
    at y = 0.35, so the smallest distance is 0.65 m (personal zone), reached while x_chair is in
    [4.15, 5.35]; the nearest person is within 1.2 m while the horizontal gap g satisfies
    g^2 + 0.65^2 <= 1.2^2: a stretch of 1.2 + 2 sqrt(1.2^2 - 0.65^2) = 3.2174 m, 3.2174 s of 10."""
    rep = replay_of([(0.0, 1, 5.0, 1.0), (20.0, 1, 5.0, 1.0)])
    m = measure(straight(1.0, 10.0), rep, FP)
    assert m.min_distance == pytest.approx(0.65, abs=1e-12)
    assert m.intimate_share == 0.0 and m.collisions == 0 and m.ospace_share == 0.0
    exact = (1.2 + 2 * math.sqrt(1.2**2 - 0.65**2)) / 10.0
    assert abs(m.personal_share - exact) <= 2 * DT / 10.0  # one tick at each end of the stretch
    assert m.jerk == pytest.approx(0.0, abs=1e-9) and m.time_not_moving == 0.0 and not m.reached


def test_reaching_the_goal_straight_gives_ratio_one_and_the_time():
    rep = replay_of([(0.0, 1, 50.0, 50.0), (20.0, 1, 50.0, 50.0)])
    trace = straight(1.0, 7.5, goal=(7.5, 0.0))  # reached within 0.5 m at x = 7.0, t = 7.0 s
    m = measure(trace, rep, FP, tolerance=0.5)
    assert m.reached and m.time_to_goal == pytest.approx(7.0)
    assert m.path_length == pytest.approx(7.5) and m.path_length_ratio == pytest.approx(7.5 / 7.0)


def test_a_person_walking_into_a_chair_at_rest_is_one_stopped_collision():
    """A person walks along y = 0 from x = 5 to x = -5 at 1 m/s into the chair at rest at the origin:
    one contact (from x_p = 0.85 + 0.25 until x_p = -0.35 - 0.25), the chair stopped; the person is
    intimate (d <= 0.45 m) while x_p is in [-0.8, 1.3]: 2.1 s of 10."""
    rep = replay_of([(0.0, 3, 5.0, 0.0), (10.0, 3, -5.0, 0.0)])
    m = measure(straight(0.0, 10.0), rep, FP)
    assert (m.collisions, m.stopped_collisions, m.sudden_collisions) == (1, 1, 0)  # seen 3.9 s before
    assert m.min_distance == 0.0
    assert abs(m.intimate_share - 0.21) <= 2 * DT / 10.0
    assert m.time_not_moving == pytest.approx(10.0)


def test_a_person_the_recording_has_appear_next_to_the_chair_is_a_sudden_collision():
    """First annotated at t = 5 s 1.6 m ahead, walking in at 1 m/s: contact 0.5 s later."""
    rep = replay_of([(5.0, 8, 1.6, 0.0), (9.0, 8, -2.4, 0.0)])
    m = measure(straight(0.0, 10.0), rep, FP)
    assert (m.collisions, m.stopped_collisions, m.sudden_collisions) == (1, 1, 1)


def test_driving_into_a_standing_person_is_a_collision_while_moving_and_ends_once():
    rep = replay_of([(0.0, 4, 3.0, 0.1), (20.0, 4, 3.0, 0.1)])
    m = measure(straight(0.5, 10.0), rep, FP)  # through the person and out again: one event
    assert (m.collisions, m.stopped_collisions) == (1, 0)
    d = people_distances(FP, np.array([3.0, 0.0, 0.0]), np.array([[3.0, 0.1]]))
    assert d[0] == 0.0 and BODY_RADIUS > 0



def test_who_made_a_contact_is_told_by_the_closing_speeds():
    """Driving into a standing person is the chair's contact; a person walking into the chair at
    rest, and a runner overtaking the chair from behind at 1.5 m/s while it drives away at 0.5 m/s,
    are not (the chair's closing speed is 0 and -0.5 m/s)."""
    standing = replay_of([(0.0, 4, 3.0, 0.1), (20.0, 4, 3.0, 0.1)])
    walking_in = replay_of([(0.0, 3, 5.0, 0.0), (10.0, 3, -5.0, 0.0)])
    runner = replay_of([(0.0, 5, -3.0, 0.0), (10.0, 5, 12.0, 0.0)])
    assert measure(straight(0.5, 10.0), standing, FP).chair_collisions == 1
    assert measure(straight(0.0, 10.0), walking_in, FP).chair_collisions == 0
    m = measure(straight(0.5, 10.0), runner, FP)
    assert (m.collisions, m.stopped_collisions, m.chair_collisions) == (1, 0, 0)


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_closing_speeds_of_a_turning_chair_in_closed_form(heading):
    """The chair turning in place at 1 rad/s, a person 0.25 m beside its front-left corner
    (0.85, 0.35) walking at it at 1 m/s: the corner moves at omega x (0.85, 0.35) = (-0.35, 0.85),
    so the chair closes at 0.85 m/s and the person at 1 m/s, whatever the heading."""
    from planners.crowds.measures import closing_speeds

    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[c, -s], [s, c]])
    centre = rot @ np.array([0.85, 0.6])
    chair, person = closing_speeds(FP, np.array([0.0, 0.0, heading]), np.array([0.0, 1.0]), centre,
                                   rot @ np.array([0.0, -1.0]))
    assert chair == pytest.approx(0.85, abs=1e-12) and person == pytest.approx(1.0, abs=1e-12)

def test_a_walking_pairs_ospace_crossed_head_on():
    """Two people walk side by side toward the chair (along -x at 1 m/s, at y = +-0.9); their O-space
    (``qpctl.fformation``) is centred 0.7 m ahead of them on y = 0 with radius
    sqrt(0.9^2 + 0.7^2) - 0.25 = 0.8902 m. The chair drives at 1 m/s along y = 0: the footprint is
    inside while the centre's x relative to the axle is in [-0.35 - 0.8902, 0.85 + 0.8902], closing
    at 2 m/s: 1.4902 s of 10. The nearest member passes 0.9 - 0.35 = 0.55 m from the footprint."""
    rows = [(0.0, 1, 12.0, 0.9), (10.0, 1, 2.0, 0.9), (0.0, 2, 12.0, -0.9), (10.0, 2, 2.0, -0.9)]
    rep = replay_of(rows, "1 2\n")
    m = measure(straight(1.0, 10.0), rep, FP)
    radius = math.hypot(0.9, 0.7) - 0.25
    exact = (0.85 + 0.35 + 2 * radius) / 2.0 / 10.0
    assert abs(m.ospace_share - exact) <= 2 * DT / 10.0
    assert m.min_distance == pytest.approx(0.55, abs=1e-12) and m.collisions == 0


# -- the episodes -----------------------------------------------------------------------------------


def test_crossings_start_clear_of_people_where_the_crowd_is():
    rows = [(t, 1, 5.0, -2.0 + 0.4 * t) for t in np.arange(0.0, 60.0, 0.4)]  # walks along x = 5
    rows += [(t, 2, 6.0, 0.0) for t in np.arange(0.0, 60.0, 0.4)]  # stands near the route
    rep = replay_of(rows)
    route = Route((0.0, 0.0), (10.0, 0.0), min_people=2)
    loop = Loop()
    episodes = crossings(rep, route, 5, np.random.default_rng(3), loop)
    assert len(episodes) == 5
    for e in episodes:
        start = np.array(e.start)
        assert np.all(people_distances(FP, start, rep.at(e.t0).positions) >= route.clear_start)
        assert e.t0 + e.limit <= 60.0
        nearest_end = min(np.hypot(*(np.array(e.goal) - np.array(p))) for p in (route.a, route.b))
        assert nearest_end <= route.jitter * math.sqrt(2)
    again = crossings(rep, route, 5, np.random.default_rng(3), loop)
    assert again == episodes


# -- Risk-RRT among people who do not stop for it ----------------------------------------------------


class _Iterations:
    """Risk-RRT grown for a fixed number of iterations per cycle (reproducible, machine-free)."""

    def __init__(self, planner, iterations: int = 200) -> None:
        self.planner, self.iterations = planner, iterations

    def plan(self, state, goal, snapshot, budget):
        return self.planner.solve(state, goal, snapshot, budget, iterations=self.iterations).plan


def _head_on(config: RiskRRTConfig) -> Measures:
    """Two people walking side by side at 1.3 m/s straight at the chair, which starts at rest 6 m
    from them, heading for a goal behind them."""
    rows = [(0.0, 1, 6.0, 0.3), (10.0, 1, -7.0, 0.3), (0.0, 2, 6.0, -0.5), (10.0, 2, -7.0, -0.5)]
    rep = replay_of(rows)
    crossing = Crossing("head-on", 0, (0.0, 0.0, 0.0), (8.0, 0.0), 0.0, 10.0)
    planner = _Iterations(RiskRRT(config, rng=np.random.default_rng(5)))
    trace = run(planner, Schedule(period=0.3, budget=0.08), rep, crossing, Loop())
    return measure(trace, rep, FP)


def test_risk_rrt_gets_out_of_the_way_of_people_walking_at_it():
    """The default (social spaces a cost, a lookahead) steps aside; the printed form (social spaces
    as probabilities of collision, a brake when no branch is alive) stands in the flow and is hit."""
    assert _head_on(RiskRRTConfig()).collisions == 0
    printed = _head_on(RiskRRTConfig(risk=RiskModel(social="probability"), lookahead=None))
    assert printed.collisions >= 1 and printed.stopped_collisions == printed.collisions
