"""Wall/floor boundaries on the nine YUD hallway photos (corridor_like.txt) against the hand labels
of tests/data/yud_floor_boundaries.json: the goal of the boundary issue, theta_m within 2 degrees
of the labels on at least 8 of the 9 and a confidence below 0.3 whenever it is off by more than 5.

Two of the photos show one boundary only (P1020833) or none (P1040798): they have no theta_m to
compare, and count as right when the corridor is not seen or its confidence is below 0.3 (as off
by more than 5 degrees otherwise), as in ``scripts/eval_yud.py --boundaries``. The photos are in
the shared data (../shared/data/yud), absent on CI: the tests that need them skip there.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from evaluation import load_script

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "yud"
LABELS = Path(__file__).resolve().parent / "data" / "yud_floor_boundaries.json"
needs_yud = pytest.mark.skipif(not (DATA / "yud_gt.json").is_file(), reason="YUD data not found at ../shared/data/yud")


def test_labels_are_numbers_only_and_boundaries_on_their_sides():
    labels = json.loads(LABELS.read_text())
    w, h = labels["image_size"]
    assert len(labels["images"]) == 9
    for name, im in labels["images"].items():
        for side, sign in (("left", -1.0), ("right", 1.0)):
            line = im[side]
            if line is None:
                continue
            x1, y1, x2, y2 = line
            assert all(isinstance(v, float) for v in line), name
            assert 0 <= min(x1, x2) and max(x1, x2) <= w and 0 <= min(y1, y2) and max(y1, y2) <= h, name
            # the left boundary runs down-left, the right one down-right
            lower, upper = ((x1, y1), (x2, y2)) if y1 > y2 else ((x2, y2), (x1, y1))
            assert np.sign(lower[0] - upper[0]) == sign, (name, side)


@pytest.fixture(scope="module")
def evaluation() -> dict:
    return load_script("eval_yud").evaluate_boundaries(DATA.parent, fast=False, labels=LABELS)


@needs_yud
def test_the_labels_cover_the_nine_hallway_photos(evaluation):
    names = load_script("eval_yud").corridor_names(DATA.parent)
    assert sorted(names) == sorted(json.loads(LABELS.read_text())["images"])
    assert [r["name"] for r in evaluation["rows"]] == names


@needs_yud
def test_theta_m_within_2_degrees_on_8_of_the_9_and_doubtful_when_wrong(evaluation):
    rows = evaluation["rows"]
    assert len(rows) == 9
    right = [r["name"] for r in rows if r["right"]]
    assert len(right) >= 8, right
    for r in rows:
        if r["wrong"]:
            assert r["confidence"] < 0.3, r
    # the photos with both boundaries labelled carry the count: at most one of them misses
    both = [r for r in rows if r["theta_m_label_deg"] is not None]
    assert sum(abs(r["theta_m_err_deg"]) <= 2.0 for r in both if r["theta_m_err_deg"] is not None) >= len(both) - 1
