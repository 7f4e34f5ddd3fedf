"""Real pedestrians replayed in a scenario's world (``world.replay``, sim.replayed): placed by a
rigid motion, started at the recording's t0, coming and going with one identity each, seen by the
laser's tracker by identity, and in the run's social measures and figure."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from planners.crowds import SCENES, CrowdReplay, parse_groups, parse_obsmat
from planners.social_costs import InteractionSpace, PersonalSpace
from qpctl.frames import Mount
from qpctl.robots import Footprint
from sim.cli import app
from sim.config import CONFIGS, ConfigError, load_scenario
from sim.humans import TRACK_MEMORY, Crowd, GroupScene
from sim.intention import crowd_scene
from sim.replayed import Placement
from sim.report import plot, replay_people
from sim.runner import prepare, simulate

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "eth_ucy" / "original"
HAVE_DATA = (DATA / SCENES["zara01"].folder / "obsmat.txt").is_file()
PERIOD = 0.04
LASER = Mount(l=0.0, w=0.0, h=0.3, theta=0.0, fov=math.radians(240.0))  # blind behind: |bearing| > 120 deg


def replay_of(rows, groups: str = "") -> CrowdReplay:
    text = "\n".join(f"{t / PERIOD:.1f} {pid} {x} 0.0 {y} 0.0 0.0 0.0" for t, pid, x, y in rows)
    return CrowdReplay.from_obsmat(parse_obsmat(text), PERIOD, parse_groups(groups), "hand-made")


def test_the_placement_moves_positions_velocities_and_headings_rigidly():
    rep = replay_of([(1.0, 3, 1.0, 0.0), (1.4, 3, 1.0, 0.4)])  # walking +y at 1 m/s
    place = Placement(rep, t0=1.0, origin=(2.0, -1.0, math.pi / 2))
    at = place.at(0.2)  # the recording's 1.2 s: (1, 0.2), turned by 90 degrees and shifted
    np.testing.assert_allclose(at.positions[0], [2.0 - 0.2, -1.0 + 1.0], atol=1e-12)
    np.testing.assert_allclose(at.velocities[0], [-1.0, 0.0], atol=1e-12)
    assert at.headings[0] == pytest.approx(math.pi)  # walking along -x in the world


def test_people_come_and_go_each_keeping_one_identity():
    rep = replay_of([(0.0, 5, 0.0, 0.0), (0.4, 5, 0.4, 0.0), (0.4, 8, 3.0, 0.0), (0.8, 8, 3.4, 0.0)])
    crowd = Crowd.from_spec([{"pose": [10.0, 10.0, 0.0]}], [], Placement(rep, 0.0))
    assert crowd.identities == 1 + 2
    seen = []
    for _ in range(5):  # t = 0, 0.2, 0.4, 0.6, 0.8
        seen.append((crowd.ids().tolist(), crowd.poses()[:, 0].round(9).tolist()))
        crowd.step(0.2, None)
    assert seen[0] == ([0, 1], [10.0, 0.0])
    assert seen[1] == ([0, 1], [10.0, 0.2])
    assert seen[2] == ([0, 1, 2], [10.0, 0.4, 3.0])  # 8 appears where the file says
    assert seen[3] == ([0, 2], [10.0, 3.2])  # 5 has left; 8 keeps identity 2
    assert crowd.poses().shape == (1, 3)  # both left after 0.8 s
    assert crowd.moving


def test_the_tracker_does_not_hand_a_leaver_s_memory_to_a_newcomer():
    """Person 1 walks through the laser's view and leaves the recording; person 2 then appears in
    the blind rear sector. Tracked by row (as the scenario's fixed people could be), 2 would take
    1's slot and its memory; by identity, 2 is not seen until the laser sees it."""
    rep = replay_of([(0.0, 1, 2.0, 0.0), (0.4, 1, 2.0, 0.4), (0.6, 2, -2.0, 0.0), (3.0, 2, -2.0, 0.1)])
    scene = GroupScene(Crowd.from_spec([], [], Placement(rep, 0.0)), LASER, 5.6, Footprint())
    pose = np.zeros(3)
    assert len(scene.people_seen(0.0, pose)) == 1  # 1 is ahead
    assert len(scene.people_seen(0.4, pose)) == 1
    scene.crowd.step(0.6, None)
    assert scene.crowd.ids().tolist() == [1]  # 2, behind the chair
    assert len(scene.people_seen(0.6, pose)) == 0  # not 1's memory (0.2 s old, within TRACK_MEMORY)
    assert 0.6 - 0.4 < TRACK_MEMORY


def test_the_social_scene_holds_the_people_present_and_their_walking_groups():
    rep = replay_of([(0.0, 1, 0.0, 0.0), (0.4, 1, 0.4, 0.0), (0.0, 2, 0.0, 0.6), (0.4, 2, 0.4, 0.6),
                     (0.0, 3, 4.0, 4.0), (0.4, 3, 4.0, 4.4)], "1 2\n")
    crowd = Crowd.from_spec([{"pose": [-3.0, 0.0, 0.0]}], [], Placement(rep, 0.0))
    social = crowd_scene(crowd, PersonalSpace(), InteractionSpace())
    assert social.n_groups == 1 and social.n_people == 2 + 2  # two alone (one fixed), a pair in one group
    assert len(crowd.formations()) == 1
    np.testing.assert_allclose(crowd.replayed.split()[2], [[1.0, 0.0]], atol=1e-12)  # the pair's mean velocity


@pytest.mark.skipif(not HAVE_DATA, reason=f"ETH/UCY data not found at {DATA}")
def test_the_replayed_people_are_where_the_file_says_in_the_world():
    """Checked on the raw file (plain split lines, not the project's parser): every person
    annotated at a frame is at the file's position, moved by the scenario's origin."""
    scn, base = load_scenario(CONFIGS / "scenarios" / "crowd_zara01.yaml")
    setup = prepare(scn.model_copy(update={"duration": 1.0}), base)
    spec = scn.world.replay
    raw = np.array([[float(w) for w in line.split()] for line in
                    (DATA / SCENES["zara01"].folder / "obsmat.txt").read_text().splitlines() if line.strip()])
    frame = raw[np.argmin(np.abs(raw[:, 0] * PERIOD - (spec.t0 + 2.0))), 0]  # an annotated frame ~2 s in
    rows = raw[raw[:, 0] == frame]
    at = setup.replay.at(frame * PERIOD - spec.t0)
    c, s = math.cos(spec.origin[2]), math.sin(spec.origin[2])
    for pid, x, y in rows[:, [1, 2, 4]]:
        k = at.ids.tolist().index(int(pid))
        np.testing.assert_allclose(at.positions[k], [c * x - s * y + spec.origin[0], s * x + c * y + spec.origin[1]],
                                   atol=1e-9)
    assert at.count >= len(rows)  # and those between two annotations of their own


@pytest.mark.skipif(not HAVE_DATA, reason=f"ETH/UCY data not found at {DATA}")
def test_a_short_crowd_run_measures_the_replayed_people(tmp_path):
    scn, base = load_scenario(CONFIGS / "scenarios" / "crowd_zara01.yaml")
    run = simulate(prepare(scn.model_copy(update={"duration": 3.0}), base))
    m = run.result["metrics"]
    d = run.rows["people_distance"]
    assert np.all(np.isfinite(d)) and m["min_distance_people"] == pytest.approx(float(d.min()))
    assert 0.0 < m["min_distance_people"] < 5.0 and m["bound_violations"] == 0
    people = replay_people(run)  # the figure's tracks: by identity, NaN while absent
    present = np.isfinite(people.tracks[:, :, 0])
    assert present.any(axis=0).sum() > 5 and not present.all()
    plot(run, tmp_path)
    assert (tmp_path / "figure.png").stat().st_size > 0


@pytest.mark.skipif(not HAVE_DATA, reason=f"ETH/UCY data not found at {DATA}")
@pytest.mark.parametrize("replay, message", [
    ({"data": "no/such/folder"}, "world.replay.data: cannot read zara01's files"),
    ({"t0": 1e6}, "world.replay.t0: 1e+06 s is outside the recording of zara01"),
])
def test_a_bad_replay_is_one_config_error(replay, message):
    scn, base = load_scenario(CONFIGS / "scenarios" / "crowd_zara01.yaml")
    spec = scn.world.replay.model_copy(update=replay)
    bad = scn.model_copy(update={"world": scn.world.model_copy(update={"replay": spec})})
    with pytest.raises(ConfigError, match=re.escape(message)):
        prepare(bad, base)


@pytest.mark.skipif(not HAVE_DATA, reason=f"ETH/UCY data not found at {DATA}")
def test_a_start_on_a_replayed_person_is_refused():
    scn, base = load_scenario(CONFIGS / "scenarios" / "crowd_zara01.yaml")
    setup = prepare(scn, base)
    p = setup.replay.at(0.0).positions[0]
    on = scn.model_copy(update={"robot": scn.robot.model_copy(update={"start": (float(p[0]), float(p[1]), 0.0)}),
                               "world": scn.world.model_copy(update={"corridor": scn.world.corridor.model_copy(
                                   update={"width": 2 * abs(float(p[1])) + 4.0})})})
    with pytest.raises(ConfigError, match="overlaps zara01's person"):
        prepare(on, base)


def test_asc_run_refuses_a_replay_without_its_files_in_one_line(tmp_path):
    text = (CONFIGS / "scenarios" / "crowd_zara01.yaml").read_text().replace(
        "data: ../shared/data/eth_ucy/original", "data: no/such/folder")
    path = tmp_path / "crowd.yaml"
    path.write_text(text)
    out = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert out.exit_code == 2
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "world.replay.data: cannot read zara01's files" in lines[0]
    assert not (tmp_path / "out").exists()
