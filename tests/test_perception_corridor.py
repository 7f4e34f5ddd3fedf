"""perception/corridor.py: wall/floor boundaries, theta_m (3.7), rho_m (3.6), width (4.1.5),
not-seen, on exact geometry and on a seeded subset of the rendered-frame evaluation
(scripts/eval_rendered.py runs the full 500 frames)."""

from __future__ import annotations


import numpy as np
import pytest
from evaluation import load_script
from hypothesis import given
from hypothesis import strategies as st

from perception.camera import PinholeCamera
from perception.corridor import (
    Boundary,
    boundary_lines,
    corridor_from_boundaries,
    extract_corridor,
    line_angle,
)
from perception.lines import Segments, classify, detect_segments
from perception.vanishing import VanishingPoint
from qpctl.frames import Mount
from sim import sensors

CORRIDOR = Mount(l=0.4, w=0.32, h=0.8, theta=0.0, fov=np.deg2rad(85.0))


EVAL = load_script("eval_rendered")


def _camera() -> PinholeCamera:
    from sim.camera_sim import render_camera

    return render_camera(CORRIDOR)


def test_line_angle_is_the_normal_form_angle():
    # a line with normal (cos t, sin t) has direction (-sin t, cos t)
    for t in np.linspace(-1.5, 1.5, 13):
        assert line_angle(np.array([-np.sin(t), np.cos(t)])) == pytest.approx(t)
        assert line_angle(-np.array([-np.sin(t), np.cos(t)])) == pytest.approx(t)


@given(y=st.floats(-0.5, 0.5), psi=st.floats(-0.35, 0.35), width=st.floats(1.5, 2.6))
def test_hidden_boundary_is_recovered_from_the_width(y, psi, width):
    """tan(theta_l) - tan(theta_r) = W / (h cos psi): one boundary and W give the other, and
    the width estimate of 4.1.5 (corrected: the difference of the tangents, times cos psi)
    returns W from the two true angles."""
    cam_y = y * width / 1.3
    pose = CORRIDOR_POSE(cam_y, psi)
    f = sensors.corridor_features(pose, CORRIDOR, width)
    tl, tr = sensors.boundary_angles(pose, CORRIDOR, width)
    vp = VanishingPoint(True, np.array([0.0, 0.0]), np.array([f.x_f, 0.0, 1.0]) / np.hypot(f.x_f, 1.0), 1.0)
    both = corridor_from_boundaries(vp, Boundary(tl, 100.0, 2, np.zeros((2, 2))), Boundary(tr, 100.0, 2, np.zeros((2, 2))), CORRIDOR.h)
    assert both.width == pytest.approx(width, rel=1e-9)
    assert both.theta_m == pytest.approx(f.theta_m, abs=1e-9)
    assert both.rho_m == pytest.approx(f.rho_m, abs=1e-9)
    left_only = corridor_from_boundaries(vp, Boundary(tl, 100.0, 2, np.zeros((2, 2))), None, CORRIDOR.h, width)
    assert left_only.valid and left_only.right.inferred
    assert left_only.theta_r == pytest.approx(tr, abs=1e-9)
    assert 0 < left_only.confidence < both.confidence / 2
    # without the width, one boundary is not enough
    assert not corridor_from_boundaries(vp, Boundary(tl, 100.0, 2, np.zeros((2, 2))), None, CORRIDOR.h).valid


def CORRIDOR_POSE(cam_y: float, psi: float) -> np.ndarray:
    return EVAL.robot_pose(CORRIDOR, 2.0, cam_y, psi)


def _floor_line_segment(cam: PinholeCamera, pose, offset_y: float, x0: float, x1: float) -> list[float]:
    px = [cam.pixel(_normalised(sensors.camera_coordinates(pose, CORRIDOR, (x, offset_y)))) for x in (x0, x1)]
    return [*px[0], *px[1]]


def _normalised(p):
    return np.array([p[0] / p[2], p[1] / p[2]])


def test_boundary_is_the_line_through_the_feet_of_the_verticals_not_a_floor_seam():
    """3.2.1's criterion: of two floor lines through the vanishing point with the same support,
    the boundary is the one on which the vertical lines of the wall stand."""
    cam = _camera()
    pose = CORRIDOR_POSE(0.1, 0.1)
    f = sensors.corridor_features(pose, CORRIDOR, 1.8)
    vp_px = cam.pixel(np.array([f.x_f, 0.0]))
    vp = VanishingPoint(True, vp_px, np.array([f.x_f, 0.0, 1.0]) / np.hypot(f.x_f, 1.0), 1.0)
    segs = [
        _floor_line_segment(cam, pose, 0.9, 3.0, 8.0),  # the left wall/floor boundary
        _floor_line_segment(cam, pose, 0.6, 3.0, 8.0),  # a tile seam 0.3 m from the left wall
        _floor_line_segment(cam, pose, -0.9, 3.0, 8.0),  # the right boundary
        _floor_line_segment(cam, pose, -0.6, 3.0, 8.0),
    ]
    for x in (4.0, 5.5, 7.0):  # wall seams standing on the boundaries
        for side in (0.9, -0.9):
            foot = cam.pixel(_normalised(sensors.camera_coordinates(pose, CORRIDOR, (x, side))))
            segs.append([foot[0], foot[1] - 80.0, foot[0], foot[1]])
    seg = Segments(np.array(segs))
    vertical, _ = classify(seg, vertical_tol=np.deg2rad(5.0))
    left, right = boundary_lines(seg, vertical, vp, cam)
    tl, tr = sensors.boundary_angles(pose, CORRIDOR, 1.8)
    assert left.theta == pytest.approx(tl, abs=1e-6) and left.feet == 3
    assert right.theta == pytest.approx(tr, abs=1e-6) and right.feet == 3


def test_a_featureless_image_is_not_seen():
    cam = _camera()
    res = extract_corridor(detect_segments(np.full((480, 640), 128, np.uint8)), cam)
    assert not res.valid
    f = res.features()
    assert not f.valid and f.confidence == 0.0 and np.isfinite(f.x_f)


@pytest.fixture(scope="module")
def rendered_rows():
    rng = np.random.default_rng(20)
    rows = {"clear": [], "occluded": []}
    for label, occluded, n in (("clear", False, 14), ("occluded", True, 8)):
        for _ in range(n):
            scene, _ = EVAL.sample_scene(rng)
            rows[label].append(EVAL.corridor_case(rng, scene, CORRIDOR, occluded)["row"])
    return rows


def test_rendered_frames_meet_the_issue_targets(rendered_rows):
    """A 14-frame subset of the evaluation's clear frames: medians |x_f error| <= 0.01 and
    |theta_m error| <= 1 deg, every frame found."""
    rows = rendered_rows["clear"]
    assert all(r["found"] for r in rows)
    assert np.median([r["x_f"] for r in rows]) <= 0.01
    assert np.median([r["theta_m"] for r in rows]) <= 1.0
    assert np.median([r["width"] for r in rows]) <= 0.03


def test_rendered_frames_with_a_person_are_found(rendered_rows):
    rows = rendered_rows["occluded"]
    assert np.mean([r["found"] for r in rows]) >= 7 / 8
    assert np.median([r["theta_m"] for r in rows if "theta_m" in r]) <= 1.0


@pytest.fixture(scope="module")
def board_frames():
    """14 clear frames per skirting board kind: the scenes and poses of the evaluation, each
    case its own seed, so the kinds see the same corridors."""
    frames = {}
    for kind in ("dark", "light"):
        frames[kind] = []
        for k in range(14):
            rng = np.random.default_rng([20, k])
            scene, _ = EVAL.sample_scene(rng)
            case = EVAL.corridor_case(rng, scene, CORRIDOR, False, kind)
            frames[kind].append((case["row"], case["frame"], detect_segments(case["frame"].image)))
    return frames


@pytest.mark.parametrize("kind", ["dark", "light"])
def test_rendered_frames_with_skirting_boards_meet_the_issue_targets(board_frames, kind):
    """The targets of the clear frames hold with a board along the walls' foot (5-15 cm): the
    boundaries found are the floor's edge, not the board's top."""
    rows = [row for row, _, _ in board_frames[kind]]
    assert all(r["found"] for r in rows)
    assert np.median([r["x_f"] for r in rows]) <= 0.01
    assert np.median([r["theta_m"] for r in rows]) <= 1.0
    assert np.median([r["width"] for r in rows]) <= 0.03


def test_a_dark_board_top_tilts_both_boundaries_unless_the_floor_edge_is_preferred(board_frames):
    """What the board test above guards against: a selection without the plinth band and
    without the preference for the lower line takes the dark board's top, a line at height z
    with tan(theta) = o / ((h - z) cos psi): theta_l too large, theta_r too small, theta_m (3.7)
    off by degrees. The default selection keeps the floor's edge."""
    naive, default = [], []
    for _, fr, seg in board_frames["dark"]:
        for out, kw in ((naive, load_script("eval_skirting").NAIVE), (default, {})):
            res = extract_corridor(seg, fr.camera, width=fr.width, **kw)
            assert res.valid
            out.append(np.rad2deg([res.theta_l - fr.theta_l, res.theta_r - fr.theta_r, res.theta_m - fr.corridor.theta_m]))
    naive, default = np.array(naive), np.array(default)
    assert np.median(naive[:, 0]) > 1.0 and np.median(naive[:, 1]) < -1.0 and np.median(np.abs(naive[:, 2])) > 1.0
    assert np.all(np.median(np.abs(default), axis=0) < 0.2)
