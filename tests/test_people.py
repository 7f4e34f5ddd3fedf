"""Conversational-group detection (perception.people) and GCFF's evaluation criterion.

Synthetic scenes check that the O-space voting energy recovers the groups that the geometry of
an F-formation defines; hand-made cases check the criterion; a small real sample (the first 30
annotated frames of Cocktail Party) checks the tuned detector on data. The full evaluation is
``scripts/eval_fformation.py``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from evaluation import load_script
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.people import (
    FrameScore,
    GroupingParams,
    Person,
    _facility_cost,
    aggregate,
    candidate_centres,
    detect_groups,
    facing_cost,
    groups_match,
    score_frame,
    solve_facility_location,
    visibility_cost,
)



def ring(centre, radius, angles, first_id=0, away=()):
    """People on a circle around ``centre`` facing it (or facing out, for ids in ``away``)."""
    out = []
    for k, a in enumerate(angles):
        pid = first_id + k
        x, y = centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)
        theta = a if pid in away else a + np.pi
        out.append(Person(pid, float(x), float(y), float(np.arctan2(np.sin(theta), np.cos(theta)))))
    return out


def members(groups):
    return [g.members for g in groups]


# --- synthetic groups -------------------------------------------------------------------


def test_vis_a_vis_pair_is_one_group_with_its_formation_and_meeting_point():
    people = [Person(7, 0.0, 0.0, 0.0), Person(3, 1.4, 0.0, np.pi)]
    (g,) = detect_groups(people)
    assert g.members == (3, 7)
    assert g.o_center == pytest.approx((0.7, 0.0), abs=1e-12)
    assert g.formation.kind == "vis_a_vis"
    # 6.3: the meeting point is on the line through H_12 and V_i (here the bisector x = 0.7),
    # on the members' circle, facing the focus point
    mp = g.meeting
    assert mp.pose[0] == pytest.approx(0.7, abs=1e-12)
    assert abs(mp.pose[1]) == pytest.approx(0.7, abs=1e-12)
    to_focus = np.asarray(g.formation.focus) - mp.pose[:2]
    assert mp.facing == pytest.approx(to_focus / np.linalg.norm(to_focus), abs=1e-12)


def test_circle_of_four_is_one_circular_group_centred_on_the_circle():
    centre = (2.0, -3.0)
    people = ring(centre, 0.9, np.deg2rad([0, 90, 180, 270]))
    (g,) = detect_groups(people)
    assert g.members == (0, 1, 2, 3)
    assert g.o_center == pytest.approx(centre, abs=1e-12)
    assert g.formation.kind == "circular"
    # for more than two people the meeting point is in the middle of the largest gap (here
    # all four gaps tie: any of the diagonals), on the members' circle
    rel = g.meeting.pose[:2] - np.asarray(centre)
    assert np.linalg.norm(rel) == pytest.approx(0.9, abs=1e-9)
    assert np.rad2deg(np.arctan2(rel[1], rel[0])) % 90 == pytest.approx(45.0, abs=1e-6)


def test_two_separate_groups_are_both_found():
    pair = [Person(10, 5.0, 0.0, 0.0), Person(11, 6.3, 0.0, np.pi)]
    triangle = ring((0.0, 0.0), 0.8, np.deg2rad([90, 210, 330]))
    groups = detect_groups(triangle + pair)
    assert members(groups) == [(0, 1, 2), (10, 11)]


def test_person_facing_away_from_the_o_space_is_left_out():
    people = ring((0.0, 0.0), 0.8, np.deg2rad([90, 210, 330]))
    # a fourth person, on the same circle as the members but facing out
    people += ring((0.0, 0.0), 0.8, [np.deg2rad(30.0)], first_id=3, away=(3,))
    assert members(detect_groups(people)) == [(0, 1, 2)]


def test_people_facing_away_from_each_other_form_no_group():
    people = [Person(0, 0.0, 0.0, np.pi), Person(1, 1.2, 0.0, 0.0)]
    assert detect_groups(people) == ()


@settings(deadline=None, max_examples=40)
@given(
    angle=st.floats(-np.pi, np.pi),
    dx=st.floats(-20.0, 20.0),
    dy=st.floats(-20.0, 20.0),
    perm_seed=st.integers(0, 2**16),
)
def test_groups_do_not_depend_on_the_frame_or_on_the_order_of_people(angle, dx, dy, perm_seed):
    scene = (
        ring((0.0, 0.0), 0.8, np.deg2rad([90, 210, 330]))
        + [Person(10, 4.0, 0.0, 0.0), Person(11, 5.3, 0.0, np.pi)]
        + ring((0.0, 0.0), 0.8, [np.deg2rad(30.0)], first_id=3, away=(3,))
    )
    c, s = np.cos(angle), np.sin(angle)
    moved = [
        Person(p.id, c * p.x - s * p.y + dx, s * p.x + c * p.y + dy, p.theta + angle) for p in scene
    ]
    order = np.random.default_rng(perm_seed).permutation(len(moved))
    shuffled = [moved[i] for i in order]
    assert members(detect_groups(shuffled, geometry=False)) == members(
        detect_groups(scene, geometry=False)
    )
    # with the geometry attached, groups still compare (by members and O-space centre)
    assert detect_groups(scene) == detect_groups(list(scene))


@settings(deadline=None, max_examples=60)
@given(
    sizes=st.lists(st.integers(2, 6), min_size=1, max_size=3),
    radius=st.floats(0.5, 1.0),
    noise_seed=st.integers(0, 2**16),
)
def test_well_separated_circular_groups_are_recovered_exactly(sizes, radius, noise_seed):
    # members evenly spread on a circle, each looking within 10 degrees of its centre; the
    # groups stand 6 m apart, far beyond any vote's reach (sqrt(M) + stride < 2.2 m)
    rng = np.random.default_rng(noise_seed)
    people, truth = [], []
    for g, n in enumerate(sizes):
        start = rng.uniform(0.0, 2 * np.pi)
        ids = list(range(10 * g, 10 * g + n))
        for pid, a in zip(ids, start + 2 * np.pi * np.arange(n) / n):
            x, y = 6.0 * g + radius * np.cos(a), radius * np.sin(a)
            theta = a + np.pi + np.deg2rad(rng.uniform(-10.0, 10.0))
            people.append(Person(pid, float(x), float(y), float(theta)))
        truth.append(tuple(ids))
    assert members(detect_groups(people, geometry=False)) == truth


def test_detect_groups_rejects_duplicate_ids_and_non_finite_poses():
    with pytest.raises(ValueError):
        detect_groups([Person(1, 0.0, 0.0, 0.0), Person(1, 1.0, 0.0, np.pi)])
    with pytest.raises(ValueError):
        detect_groups([Person(1, np.nan, 0.0, 0.0), Person(2, 1.0, 0.0, np.pi)])
    assert detect_groups([]) == ()


# --- the pieces of the energy -----------------------------------------------------------


def test_candidate_centre_is_one_stride_ahead():
    c = candidate_centres(np.array([[1.0, 2.0]]), np.array([np.pi / 2]), 0.7)
    assert c == pytest.approx(np.array([[1.0, 2.7]]), abs=1e-12)


def test_facing_cost_is_zero_toward_the_centre_and_full_facing_away():
    pos = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    thetas = np.array([np.pi, 0.0, np.pi / 2])  # toward the centre, away, sideways
    f = facing_cost(pos, thetas, np.array([[0.0, 0.0]]), 2.0)
    assert f[:, 0] == pytest.approx([0.0, 2.0, 1.0], abs=1e-12)


def test_visibility_penalises_a_member_whose_sight_line_is_blocked():
    centre = np.array([[0.0, 0.0]])
    # person 0 at 2 m, person 1 on the sight line at 1 m, person 2 off it, person 3 beyond
    # the centre (behind it, so not between 0 and the centre)
    pos = np.array([[2.0, 0.0], [1.0, 0.1], [1.0, 0.6], [-1.0, 0.0]])
    everyone = np.ones((4, 1), dtype=bool)
    v = visibility_cost(pos, centre, 2.0, 0.25, everyone)
    assert v[:, 0] == pytest.approx([2.0, 0.0, 0.0, 0.0])
    # a blocker that is not a plausible member of the group does not count (GCFF's mask)
    not_1 = everyone.copy()
    not_1[1, 0] = False
    assert visibility_cost(pos, centre, 2.0, 0.25, not_1)[0, 0] == 0.0


def _neighbours(open_, n_fac):
    closed = [f for f in range(n_fac) if f not in open_]
    for f in closed:
        yield open_ + (f,)
    if len(open_) > 1:
        for j in range(len(open_)):
            yield open_[:j] + open_[j + 1 :]
    for j in range(len(open_)):
        for f in closed:
            yield open_[:j] + open_[j + 1 :] + (f,)


def test_facility_location_search_ends_in_a_local_minimum_and_is_exact_on_small_cases():
    rng = np.random.default_rng(0)
    exact = 0
    for _ in range(60):
        n, n_fac = int(rng.integers(2, 7)), int(rng.integers(2, 7))
        unary = rng.uniform(0.0, 3.0, (n, n_fac))
        mdl = float(rng.uniform(0.2, 3.0))
        got = solve_facility_location(unary, mdl, [0])
        cost = _facility_cost(unary, got, mdl)
        assert all(cost <= _facility_cost(unary, nb, mdl) + 1e-12 for nb in _neighbours(got, n_fac))
        best = min(
            _facility_cost(unary, s, mdl)
            for k in range(1, n_fac + 1)
            for s in itertools.combinations(range(n_fac), k)
        )
        exact += cost <= best + 1e-12
    # a local search, not an exhaustive one; with these seeds 59 of 60 hit the optimum
    assert exact >= 57


def test_grouping_params_reject_nonsense():
    for bad in ({"stride": 0.0}, {"mdl": -1.0}, {"vis_weight": -0.1}, {"body_radius": -1.0}, {"max_iter": 0}):
        with pytest.raises(ValueError):
            GroupingParams(**bad)


# --- the evaluation criterion (GCFF's ff_evalgroups.m, 'card') ------------------------------


def test_criterion_is_two_thirds_of_the_larger_group():
    assert groups_match(frozenset({1, 2, 3}), frozenset({1, 2, 4}))  # 2 / 3: the boundary
    assert groups_match(frozenset({1, 2, 3}), frozenset({1, 2, 3, 4}))  # 3 / 4
    assert not groups_match(frozenset({1, 2}), frozenset({1, 2, 3, 4}))  # 2 / 4
    assert not groups_match(frozenset({1, 2, 3, 4, 5, 6}), frozenset({1, 2, 3}))  # 3 / 6
    assert groups_match(frozenset({1, 2}), frozenset({1, 2}))
    assert not groups_match(frozenset({1, 2}), frozenset({1, 3}))  # 1 / 2


def test_frame_score_removes_singletons_and_counts_matches():
    s = score_frame([[1], [2, 3], [4, 5, 6]], [[2, 3], [4, 5, 7], [8, 9], [1]])
    assert s == FrameScore(tp=2, fp=0, fn=1, precision=1.0, recall=2 / 3)
    s = score_frame([[1, 2], [3, 4], [5, 6]], [[1, 2, 3, 4]])
    assert (s.tp, s.fp, s.fn) == (0, 3, 1)
    # one detection cannot match two ground-truth groups, nor be counted twice
    s = score_frame([[1, 2, 3]], [[1, 2], [3, 4]])
    assert (s.tp, s.fp, s.fn) == (1, 0, 1)


def test_frame_score_degenerate_cases_follow_gcff():
    assert score_frame([[1], [2]], [[1], [2]]) == FrameScore(0, 0, 0, 1.0, 1.0)
    assert score_frame([], [[1, 2]]) == FrameScore(0, 0, 1, 1.0, 0.0)
    assert score_frame([[1, 2]], [[1], [2]]) == FrameScore(0, 1, 0, 0.0, 1.0)


def test_f1_comes_from_the_mean_precision_and_recall():
    frames = [FrameScore(0, 0, 1, 1.0, 0.0), FrameScore(0, 1, 0, 0.0, 1.0)]
    s = aggregate(frames)
    # the mean of per-frame F1 would be 0; GCFF forms F1 from the means
    assert (s.precision, s.recall, s.f1, s.frames) == (0.5, 0.5, 0.5, 2)
    with pytest.raises(ValueError):
        aggregate([])


# --- one small real check ---------------------------------------------------------------


def _eval_script():
    return load_script("eval_fformation")


def test_eval_script_exits_2_on_missing_data(tmp_path, capsys):
    assert _eval_script().main(["--no-tune", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: cannot read") and "\n" not in err


# Measured on the first 30 annotated frames of Cocktail Party (scripts/eval_fformation.py's
# loader and TUNED["cocktail_party"], found on the first 64 frames): F1 = 0.842 (P 0.833,
# R 0.850). One frame moves the mean P or R by up to 1/30 = 0.033, so the bound 0.80 allows
# over one frame's worth of new errors, and still lies above what the trivial detectors
# score on the same frames: everyone in one group 0.665, nobody grouped 0.0 (GCFF's energy,
# tuned on the same 64 frames, scores 0.775 there).
COCKTAIL_30_BOUND = 0.80
# ... and it must beat "everyone in one group" (which scores 0.665 because the six guests
# often stand in a single circle) by a clear margin: measured 0.18.
COCKTAIL_30_GAIN = 0.15


def test_cocktail_party_first_30_frames():
    ev = _eval_script()
    try:
        frames = ev.load_cocktail_party()[:30]
    except ev.DataError as e:
        pytest.skip(str(e))
    tuned = ev.evaluate(frames, ev.TUNED["cocktail_party"])
    everyone = aggregate([score_frame([[p.id for p in f.people]], f.truth) for f in frames])
    assert tuned.frames == 30
    assert tuned.f1 >= COCKTAIL_30_BOUND
    assert tuned.f1 >= everyone.f1 + COCKTAIL_30_GAIN
