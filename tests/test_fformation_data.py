"""The Cocktail Party ground truth that scripts/eval_fformation.py scores against.

The loader reads cocktailparty_gt_frames.csv, in which ``group_id`` = -1 marks a person in no
group (a singleton, per ../shared/data/fformation/README.txt). The -1 rows of a frame must not
become one group among themselves: 34 of the 320 frames have two or more of them, and
groundtruth.mat, the original annotation, has no such groups. The check against
groundtruth.mat needs the shared data and skips without it (CI runs on a clean checkout); the
synthetic table checks the -1 handling alone.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
from evaluation import load_script

from perception.people import remove_singletons


def _eval_script():
    return load_script("eval_fformation")


COCKTAIL = _eval_script().DATA / "cocktailparty_gcff"
HAVE_COCKTAIL = (COCKTAIL / "cocktailparty_gt_frames.csv").is_file() and (
    COCKTAIL / "groundtruth.mat"
).is_file()


def _row(k, pid, gid, t=1_000_000):
    return {
        "gt_index": str(k),
        "timestamp_us": str(t + k),
        "person_id": str(pid),
        "x_cm": "100.0",
        "y_cm": "200.0",
        "orientation_rad": "0.5",
        "group_id": str(gid),
    }


def _groups(truth):
    return sorted(tuple(sorted(g)) for g in truth)


def test_minus_one_rows_are_singletons_not_a_group():
    ev = _eval_script()
    rows = [
        _row(0, 1, 0), _row(0, 2, 0), _row(0, 3, -1), _row(0, 4, -1), _row(0, 5, -1),
        _row(1, 1, -1), _row(1, 2, -1),
        _row(2, 1, 1), _row(2, 2, 1), _row(2, 3, 0), _row(2, 4, 0), _row(2, 5, 0),
    ]  # fmt: skip
    frames = ev._cocktail_frames(rows)
    assert [len(f.people) for f in frames] == [5, 2, 5]
    assert frames[0].people[0].x == 1.0 and frames[0].people[0].y == 2.0  # cm -> m
    assert _groups(frames[0].truth) == [(1, 2), (3,), (4,), (5,)]
    assert _groups(frames[1].truth) == [(1,), (2,)]
    assert _groups(frames[2].truth) == [(1, 2), (3, 4, 5)]
    # what is scored: only the real groups (the -1 people are in none)
    assert [sorted(map(sorted, remove_singletons(f.truth))) for f in frames] == [
        [[1, 2]], [], [[1, 2], [3, 4, 5]],
    ]  # fmt: skip


def test_a_group_id_below_minus_one_is_a_data_error(tmp_path):
    ev = _eval_script()
    header = "gt_index,timestamp_us,person_id,x_cm,y_cm,orientation_rad,group_id\n"
    (tmp_path / "cocktailparty_gt_frames.csv").write_text(header + "0,1,198,1.0,2.0,0.0,-2\n")
    with pytest.raises(ev.DataError, match="group_id -2"):
        ev.load_cocktail_party(tmp_path)


def _mat_groups():
    """groundtruth.mat: GTgroups{k} (cell of ID lists) and GTtimestamp(k), k = 1..320."""
    m = scipy.io.loadmat(COCKTAIL / "groundtruth.mat")
    groups = [[[int(i) for i in np.ravel(g)] for g in np.ravel(cell)] for cell in m["GTgroups"].ravel()]
    return groups, [int(t) for t in m["GTtimestamp"].ravel()]


@pytest.mark.skipif(not HAVE_COCKTAIL, reason=f"Cocktail Party data not found at {COCKTAIL}")
def test_cocktail_party_loader_finds_the_groups_of_groundtruth_mat():
    ev = _eval_script()
    frames = ev.load_cocktail_party(COCKTAIL)
    mat, stamps = _mat_groups()
    assert len(frames) == len(mat) == 320
    several_alone = 0
    for k, (f, gt, t) in enumerate(zip(frames, mat, stamps)):
        assert round(f.time * 1e6) == t, k
        tracked = {p.id for p in f.people}
        # groundtruth.mat has no singletons and no one in two groups
        assert all(len(g) >= 2 for g in gt), k
        assert sum(map(len, gt)) == len({i for g in gt for i in g}), k
        # the CSV holds the tracked people only (person 202 is annotated but untracked in 9
        # frames): the groups of the .mat restricted to them, and everyone else alone
        expected = [tuple(sorted(i for i in g if i in tracked)) for g in gt]
        expected = [g for g in expected if g]
        alone = sorted(tracked - {i for g in gt for i in g})
        assert _groups(f.truth) == sorted(expected + [(i,) for i in alone]), k
        several_alone += len(alone) >= 2
    # the frames in which the old loader made a false group of the people in no group
    assert several_alone == 34
