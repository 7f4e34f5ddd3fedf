"""Doorposts on the real hallway photo ../shared/data/corridor/Corridor_1.jpg (no ground truth
published; the photo is absent on CI, where these tests skip).

Read off the image by hand (columns where each door frame's vertical edge meets the floor, at
full resolution; bearings phi_d = arctan((u - c_x) / f_x) of (3.16) with the camera of
configs/cameras/photo_hallway_1920x1080.yaml, c_x = 959.5, f_x = 1700): the open door on the
right wall has its far post, a dark frame 48 px wide between columns 1116 (the moulding's
outer edge, foot at row 823) and 1164 (the jamb's back edge, where the leaf hangs), and its
near post, the near wall's edge at column 1298 (foot at row 1026, under a dark skirting board
whose top meets it at row 992); the closed door on the left wall shows its far frame edge at
column 601 (foot at row 999; its near edge's foot is below the image). Further doors are a
few pixels wide. That is three doorposts a person sees where a door frame meets the floor.
Before the detector required the foot on the corridor's floor boundary it reported ten, all in
and beside the open door (5-15 deg: the leaf's free edge, the bin in the room, the notices on
the wall), with overlapping labels (those are kept apart by perception.doorposts.place_labels,
tested in test_perception_doorposts.py).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from sim.config import CONFIGS
from sim.perceive import load_camera, perceive_image

PHOTO = Path(__file__).resolve().parents[2] / "shared" / "data" / "corridor" / "Corridor_1.jpg"
needs_photo = pytest.mark.skipif(not PHOTO.is_file(), reason="photo not found at ../shared/data/corridor")

# the doorposts read off the photo: name -> (lowest, highest) bearing [deg], the frame's width
# or, for a single edge, +-0.5 deg (about 15 px here) for the reading
FRAMES = {
    "open door, far post": (5.26, 6.86),
    "open door, near post": (11.26 - 0.5, 11.26 + 0.5),
    "left door, far post": (-11.91 - 0.5, -11.91 + 0.5),
}


@pytest.fixture(scope="module")
def perceived():
    cam = load_camera(CONFIGS / "cameras" / "photo_hallway_1920x1080.yaml")
    return perceive_image(cv2.imread(str(PHOTO)), cam)


def _frame_of(phi_deg: float) -> str | None:
    return next((name for name, (lo, hi) in FRAMES.items() if lo - 0.3 <= phi_deg <= hi + 0.3), None)


@needs_photo
def test_doorposts_of_the_photo_are_its_door_frames_one_each(perceived):
    """At most the three doorposts a person sees, each at one of them and none twice, and the
    open door's far post (where the ten detections crowded) among them."""
    row, res, posts, _, _ = perceived
    assert res.valid
    frames = [_frame_of(float(np.rad2deg(p["phi_d"]))) for p in row["doorposts"]]
    assert 1 <= len(frames) <= len(FRAMES)
    assert None not in frames, [np.rad2deg(p["phi_d"]) for p in row["doorposts"]]
    assert len(set(frames)) == len(frames)
    assert "open door, far post" in frames


@needs_photo
def test_doorpost_feet_lie_on_the_floor_boundary(perceived):
    """Every foot on a wall/floor boundary of the corridor found in the photo: within 1 deg of
    its line seen from the vanishing point."""
    _, res, posts, _, _ = perceived
    for p in posts:
        ok = False
        for b in (res.left, res.right):
            d = b.px[1] - b.px[0]
            q = p.foot - b.px[0]
            ok |= abs(np.arctan2(q[0] * d[1] - q[1] * d[0], q @ d)) < np.deg2rad(1.0)
        assert ok, p.foot
