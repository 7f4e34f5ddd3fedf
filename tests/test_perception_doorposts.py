"""perception/doorposts.py: phi_d (3.16), r (3.17) from the doorpost foot, detection and
tracking on rendered door-camera frames, and the depth variant of 4.2.5."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from evaluation import load_script

from perception.doorposts import (
    Doorpost,
    DoorpostTracker,
    Track,
    associate,
    boundary_ends,
    clip_segment,
    detect_doorposts,
    doorposts_from_depth,
    edge_polarity,
    feature_from_foot,
    fill_holes,
    foot_in_robot,
    mean_shift_mode,
    merge_verticals,
    moving_edges,
    nearest_apart,
    place_labels,
    predict_feature,
)
from perception.lines import Segments, detect_segments
from qpctl.features.doorpost import DoorpostFeature
from qpctl.frames import Mount
from qpctl.robots import Unicycle
from sim import sensors
from sim.camera_sim import CorridorRenderer, Scene, render_camera, sample_appearance
from sim.world import Door

DOOR = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88, fov=np.deg2rad(100.0))  # 3.4.1, camera 2


EVAL = load_script("eval_rendered")


@pytest.mark.parametrize("pose", [(3.0, 0.1, 0.0), (2.0, -0.3, 0.3), (3.5, 0.2, -0.2)])
def test_feature_from_the_foot_pixel_is_the_exact_feature(pose):
    """(3.16)-(3.17) invert the projection of the foot: the same (phi_d, r) as sim.sensors."""
    cam = render_camera(DOOR)
    post = np.array([4.55, -0.9])
    x, h, z = sensors.camera_coordinates(np.array(pose), DOOR, post)
    f = feature_from_foot(cam.pixel(np.array([x / z, h / z])), cam)
    exact = sensors.doorpost_feature(np.array(pose), DOOR, post)
    assert f.phi_d == pytest.approx(exact.phi_d, abs=1e-12)
    assert f.r == pytest.approx(exact.r, rel=1e-12)


def test_a_foot_above_the_horizon_is_not_a_doorpost():
    cam = render_camera(DOOR)
    assert not feature_from_foot(np.array([300.0, cam.cy - 10.0]), cam).valid


@pytest.fixture(scope="module")
def door_rows():
    rng = np.random.default_rng(7)
    rows = []
    for _ in range(16):
        scene, door_x = EVAL.sample_scene(rng)
        rows.append(EVAL.door_case(rng, scene, door_x, DOOR, False)["rows"].get("near"))
    return [r for r in rows if r is not None]


def test_rendered_frames_meet_the_doorpost_targets(door_rows):
    """A 16-frame subset of the evaluation: medians |phi_d error| <= 0.5 deg, relative r error
    <= 3 %, for the doorpost the doorway task servos (the near one)."""
    found = [r for r in door_rows if r["found"]]
    assert len(found) >= 0.75 * len(door_rows)
    assert np.median([r["phi"] for r in found]) <= 0.5
    assert np.median([r["r"] for r in found]) <= 0.03


def test_depth_variant_meets_the_doorpost_targets(door_rows):
    found = [r for r in door_rows if r["depth_found"]]
    assert len(found) >= 0.75 * len(door_rows)
    assert np.median([r["depth_phi"] for r in found]) <= 0.5
    assert np.median([r["depth_r"] for r in found]) <= 0.03


def test_fill_holes_takes_the_nearest_valid_depth():
    d = np.array([[1.0, 0.0, 0.0, 0.0, 0.0, 5.0]], dtype=np.float32)
    np.testing.assert_array_equal(fill_holes(d), [[1.0, 1.0, 1.0, 5.0, 5.0, 5.0]])
    np.testing.assert_array_equal(fill_holes(np.array([[np.nan, 2.0]])), [[2.0, 2.0]])
    assert np.all(fill_holes(np.zeros((3, 3))) == 0)


def test_mean_shift_finds_the_majority_mode_not_the_mean():
    rng = np.random.default_rng(0)
    v = np.concatenate([2.0 + 0.01 * rng.standard_normal(60), 3.5 + 0.01 * rng.standard_normal(40)])
    assert mean_shift_mode(v) == pytest.approx(2.0, abs=0.01)
    assert np.isnan(mean_shift_mode(np.zeros(5)))


def _door_view(x: float, seed: int = 0):
    scene = Scene(width=1.8, length=30.0, doors=(Door("right", 5.0, 0.9, -0.9),))
    r = CorridorRenderer(render_camera(DOOR), scene)
    return r.render(np.array([x, 0.1, 0.0]), sample_appearance(np.random.default_rng(11)), np.random.default_rng(seed))


def test_moving_edges_follows_a_shifted_doorpost():
    frame = _door_view(3.0)
    post = next(p for p in detect_doorposts(frame.image, detect_segments(frame.image), frame.camera)
                if np.hypot(*(p.foot - frame.post_px[0])) < 3)
    gray = frame.image.mean(axis=2).astype(np.float32)
    shifted = np.roll(gray, 3, axis=1)
    pol = edge_polarity(gray, post.foot, post.top)
    new = moving_edges(shifted, post.foot, post.top, pol)
    assert new is not None
    assert new[0][0] - post.foot[0] == pytest.approx(3.0, abs=0.5)


def test_tracker_keeps_the_identity_of_the_doorpost_while_the_chair_moves():
    frames = [_door_view(2.6 + 0.05 * k, seed=k) for k in range(6)]
    tracker = DoorpostTracker(frames[0].camera)
    idents, errors = [], []
    for fr in frames:
        tracker, feats = tracker.update(fr.image)
        gt = fr.doorposts[0]
        best = min(feats, key=lambda f: abs(f.phi_d - gt.phi_d))
        idents.append(best.ident)
        errors.append((abs(best.phi_d - gt.phi_d), abs(best.r - gt.r) / gt.r))
    assert len(set(idents)) == 1
    assert max(e[0] for e in errors) < np.deg2rad(0.5) and max(e[1] for e in errors) < 0.03


def test_depth_doorpost_on_a_clean_depth_step():
    """A wall at z = 2 m left of column 300 and the room at 4 m right of it: one doorpost at
    phi_d = arctan((300 - cx) / fx), r = 2 / cos(phi_d)."""
    cam = render_camera(DOOR)
    d = np.full((480, 640), 4.0, np.float32)
    d[:, :300] = 2.0
    d[:100] = 0.0  # no return from the ceiling region
    posts = doorposts_from_depth(d, cam)
    assert len(posts) == 1
    phi = np.arctan((299.5 - cam.cx) / cam.fx)
    assert posts[0].phi_d == pytest.approx(phi, abs=np.deg2rad(0.3))
    assert posts[0].r == pytest.approx(2.0 / np.cos(phi), rel=0.01)


def test_clip_segment_keeps_the_part_inside_the_image():
    a, b = clip_segment(np.array([-10.0, 50.0]), np.array([110.0, 50.0]), 101, 101, margin=0.0)
    np.testing.assert_allclose(a, [0.0, 50.0])
    np.testing.assert_allclose(b, [100.0, 50.0])
    assert clip_segment(np.array([-10.0, -5.0]), np.array([-1.0, 200.0]), 101, 101) is None


def test_associate_keeps_identities_by_bearing():
    prev = (DoorpostFeature(0.30, 1.0, ident=4), DoorpostFeature(-0.5, 2.0, ident=7))
    cur = [DoorpostFeature(-0.49, 1.9), DoorpostFeature(0.31, 0.95), DoorpostFeature(1.0, 3.0)]
    out, nxt = associate(prev, cur, next_ident=8)
    by_phi = {round(f.phi_d, 2): f.ident for f in out}
    assert by_phi == {0.31: 4, -0.49: 7, 1.0: 8} and nxt == 9


def test_tracker_follows_the_doorpost_after_its_foot_leaves_the_image():
    """4.2.3 case I's approach: the foot of the doorpost drops below the image at r ~ 0.45 m;
    moving edges on the post and on the visible part of its boundary keep (phi_d, r)."""
    mount = Mount(l=0.0, w=0.0, h=0.5, theta=-0.8, fov=np.deg2rad(120.0))
    scene = Scene(width=3.0, length=12.0, doors=(Door("right", 2.95, 0.9, -1.5),))
    r = CorridorRenderer(render_camera(mount), scene)
    keys = np.array([(2.02, -0.78, -0.98), (2.12, -0.92, -0.98), (2.18, -1.02, -0.96), (2.24, -1.10, -0.91),
                     (2.27, -1.14, -0.87)])
    poses = np.concatenate([np.linspace(a, b, 5, endpoint=False) for a, b in zip(keys[:-1], keys[1:])] + [keys[-1:]])
    ap = sample_appearance(np.random.default_rng(1000))
    tracker = DoorpostTracker(r.camera)
    for k, pose in enumerate(poses):
        fr = r.render(pose, ap, np.random.default_rng(k))
        tracker, feats = tracker.update(fr.image)
    gt = fr.doorposts[0]
    assert fr.post_px[0][1] > r.camera.height  # the foot is below the image
    best = min(feats, key=lambda f: abs(f.phi_d - gt.phi_d))
    assert abs(best.phi_d - gt.phi_d) < np.deg2rad(0.5)
    assert abs(best.r - gt.r) / gt.r < 0.03


def test_boundary_ends_where_the_wall_gives_way_to_the_doorway_not_at_a_floor_tile():
    """A wall (200) over a floor (60) along row 100; past column 100 the wall side becomes a
    dark doorway (20) in one image, and the floor side a lighter tile (120) in the other."""
    img = np.zeros((200, 200), np.float32)
    img[:100], img[100:] = 200.0, 60.0
    door = img.copy()
    door[:100, 100:] = 20.0
    tile = img.copy()
    tile[100:, 100:] = 120.0
    far, near, foot = np.array([10.0, 99.5]), np.array([99.0, 99.5]), np.array([100.0, 99.5])
    assert boundary_ends(door, foot, far, near, 40.0, 0.35)[0]
    assert not boundary_ends(tile, foot, far, near, 40.0, 0.35)[0]
    assert not boundary_ends(img, foot, far, near, 40.0, 0.35)[0]


# -- odometry fusion: a doorpost no longer measured is predicted from the robot's motion -----
def _blank(cam):
    """A uniform frame: nothing detected, nothing to follow (a post gone from the image)."""
    return np.full((cam.height, cam.width), 128, np.uint8)


def _tracked(cam, feature, ident=3):
    """A tracker holding one track of ``feature`` (its image lines are irrelevant here)."""
    foot = cam.pixel(np.array([np.tan(feature.phi_d), cam.mount.h / (feature.r * np.cos(feature.phi_d))]))
    post = Doorpost(foot, foot - [0.0, 100.0], np.array([foot - [80.0, 10.0], foot]), 1, replace(feature, ident=ident))
    return DoorpostTracker(cam, tracks=(Track(ident, post, 1.0, 1.0),), next_ident=ident + 1)


@pytest.mark.parametrize("u", [(0.3, 0.4), (0.25, 0.0), (-0.1, -0.7), (0.0, 0.3)])
def test_prediction_of_a_static_doorpost_is_the_exact_feature_at_the_new_pose(u):
    """Foot in F_r, moved by the inverse of the exact unicycle arc, seen again through the mount:
    (phi_d, r) of (3.15) at the pose reached, as sim.sensors computes it from the geometry."""
    robot, dt = Unicycle(), 0.1
    pose, post = np.array([3.0, 0.2, 0.1]), np.array([4.2, -0.9])
    cam = render_camera(DOOR)
    tracker = _tracked(cam, sensors.doorpost_feature(pose, DOOR, post))
    for _ in range(5):
        tracker, feats = tracker.update(_blank(cam), motion=robot.integrate(np.zeros(3), np.array(u), dt))
        pose = robot.integrate(pose, np.array(u), dt)
        exact = sensors.doorpost_feature(pose, DOOR, post)
        (f,) = feats
        assert exact.valid and f.valid and f.predicted and f.ident == 3
        assert f.phi_d == pytest.approx(exact.phi_d, abs=1e-9)
        assert f.r == pytest.approx(exact.r, abs=1e-9)
        assert f.confidence < 1.0


def test_predict_feature_inverts_foot_in_robot():
    f = DoorpostFeature(0.4, 1.3, ident=2)
    g = predict_feature(f, DOOR, np.zeros(3), 0.5)
    np.testing.assert_allclose(foot_in_robot(g, DOOR), foot_in_robot(f, DOOR), atol=1e-12)
    assert (g.phi_d, g.r, g.ident, g.confidence, g.predicted) == pytest.approx((0.4, 1.3, 2, 0.5, True))


def test_a_predicted_doorpost_is_dropped_once_it_leaves_the_field_of_view():
    """Turning in place to the left sweeps the post to the right edge of the image: predicted
    while the exact feature is seen, dropped with it."""
    pose, post = np.array([3.0, 0.2, 0.0]), np.array([4.0, -0.9])
    cam = render_camera(DOOR)
    tracker = _tracked(cam, sensors.doorpost_feature(pose, DOOR, post))
    step = np.array([0.0, 0.0, 0.1])
    seen = []
    for _ in range(20):
        tracker, feats = tracker.update(_blank(cam), motion=step)
        pose = pose + step
        exact = sensors.doorpost_feature(pose, DOOR, post)
        assert bool(feats) == exact.valid
        seen.append(exact.valid)
    assert seen[0] and not seen[-1] and not tracker.tracks


def test_a_predicted_doorpost_is_dropped_after_the_maximal_distance():
    pose, post = np.array([0.0, 0.0, 0.0]), np.array([6.0, -0.9])
    cam = render_camera(DOOR)
    tracker = replace(_tracked(cam, sensors.doorpost_feature(pose, DOOR, post)), max_predicted=0.45)
    counts = []
    for _ in range(8):
        tracker, feats = tracker.update(_blank(cam), motion=np.array([0.1, 0.0, 0.0]))
        counts.append(len(feats))
    assert counts == [1, 1, 1, 1, 0, 0, 0, 0]


def test_without_odometry_a_lost_doorpost_is_dropped():
    cam = render_camera(DOOR)
    tracker, feats = _tracked(cam, DoorpostFeature(0.2, 1.5)).update(_blank(cam))
    assert feats == () and not tracker.tracks


def test_measurements_resume_on_the_predicted_track_when_the_post_is_seen_again():
    """Seen, hidden for two frames (predicted by odometry), seen again: the same identity,
    measured (not predicted) and accurate."""
    xs = (2.6, 2.65, 2.7, 2.75)
    frames = [_door_view(x, seed=k) for k, x in enumerate(xs)]
    tracker, feats = DoorpostTracker(frames[0].camera).update(frames[0].image)
    ident = min(feats, key=lambda f: abs(f.phi_d - frames[0].doorposts[0].phi_d)).ident
    for k, fr in enumerate(frames[1:], start=1):
        image = _blank(fr.camera) if k in (1, 2) else fr.image
        tracker, feats = tracker.update(image, motion=np.array([xs[k] - xs[k - 1], 0.0, 0.0]))
        mine = next(f for f in feats if f.ident == ident)
        gt = fr.doorposts[0]
        assert mine.predicted == (k in (1, 2))
        assert abs(mine.phi_d - gt.phi_d) < np.deg2rad(0.5) and abs(mine.r - gt.r) / gt.r < 0.03


def test_a_foot_just_behind_a_nearer_post_is_not_another_doorpost():
    """The threshold seen past the post ends on the post's edge 0.15 m (the wall's thickness)
    behind its foot: dropped; the doorway's other post, a door's width away, is kept."""
    cam = render_camera(DOOR)
    pose = np.array([1.5, 0.0, 0.0])
    feats = [sensors.doorpost_feature(pose, DOOR, p, ident=i)
             for i, p in enumerate(([2.5, -0.9], [2.52, -1.05], [3.4, -0.9]))]
    tracks = [_tracked(cam, f, ident=f.ident).tracks[0] for f in feats]
    assert all(f.valid for f in feats)
    assert [t.ident for t in nearest_apart(tracks[::-1], DOOR, 0.3)] == [2, 0]


# -- skirting boards (sim.camera_sim.SKIRTINGS): the foot is the floor contact --------------
SKIRTING = load_script("eval_skirting")


@pytest.fixture(scope="module")
def board_doors():
    """32 door-camera cases per board kind (each its own seed: the kinds see the same scenes;
    the 90th percentile needs some 50 near detections): the near post's row of the evaluation
    and every detection matched by bearing."""
    out = {}
    for kind in ("dark", "light"):
        near, dets = [], []
        for k in range(32):
            rng = np.random.default_rng([7, k])
            scene, door_x = EVAL.sample_scene(rng)
            case = EVAL.door_case(rng, scene, door_x, DOOR, False, kind)
            if "near" in case["rows"]:
                near.append(case["rows"]["near"])
            dets += SKIRTING.door_rows(case)
        out[kind] = (near, dets)
    return out


@pytest.mark.parametrize("kind", ["dark", "light"])
def test_rendered_frames_with_skirting_boards_meet_the_doorpost_targets(board_doors, kind):
    near, _ = board_doors[kind]
    found = [r for r in near if r["found"]]
    assert len(found) >= 0.75 * len(near)
    assert np.median([r["phi"] for r in found]) <= 0.5
    assert np.median([r["r"] for r in found]) <= 0.03


@pytest.mark.parametrize("kind", ["dark", "light"])
def test_near_detections_have_r_within_5_percent_at_the_90th_percentile(board_doors, kind):
    """Every detection within 1 deg of a doorpost less than 6 m away, not only the one nearest
    the true foot: a foot on a board's top (r too long by h / (h - z), (3.17)), on the far edge
    of the threshold or on a floor seam would count here with its confidence of 0.6-0.98."""
    _, dets = board_doors[kind]
    near = [abs(r["r_rel"]) for r in dets if r["matched"] and r["r_true"] < SKIRTING.NEAR]
    assert len(near) >= 40
    assert np.percentile(near, 90) < 0.05


@pytest.mark.parametrize("seed", [10, 39])
def test_a_post_whose_edge_stops_at_a_dark_board_gets_its_foot_on_the_floor(seed):
    """A dark board against a dark frame: the post's edge in the image stops above the floor,
    at the board's top (which ends at the frame like the floor's edge) or the far edge of the
    threshold. The foot is moved down to the floor's edge below it. The detector before this
    gave r 28 % too long on the first frame, h / (h - hs) for its 11 cm board (the board's
    top), and 22 % on the second."""
    scene = Scene(width=1.8, length=30.0, doors=(Door("right", 5.0, 0.9, -0.9),))
    r = CorridorRenderer(render_camera(DOOR), scene)
    ap = sample_appearance(np.random.default_rng(seed), "dark")
    fr = r.render(np.array([3.0, 0.1, 0.0]), ap, np.random.default_rng(100 + seed))
    gt = fr.doorposts[0]
    posts = [p for p in detect_doorposts(fr.image, detect_segments(fr.image), fr.camera)
             if abs(p.feature.phi_d - gt.phi_d) < np.deg2rad(1.0)]
    assert len(posts) == 1
    assert abs(posts[0].feature.r - gt.r) / gt.r < 0.03


def test_joined_pieces_of_a_tilted_post_keep_its_bottom_end():
    """A post 0.2 deg off the vertical (a photo's roll) in three pieces: one segment from the
    top end of the highest piece to the bottom end of the lowest."""
    top, bottom = np.array([101.0, 10.0]), np.array([102.0, 300.0])
    at = lambda t: top + t * (bottom - top)  # noqa: E731
    pieces = [[*at(0.0), *at(0.3)], [*at(0.65), *at(0.33)], [*at(0.68), *at(1.0)]]
    merged = merge_verticals(Segments(np.array(pieces)))
    assert len(merged) == 1
    np.testing.assert_allclose(merged.endpoints[0], [*top, *bottom])


def test_labels_of_crowded_doorposts_do_not_overlap():
    """Ten labels wanted within 20 px of each other (a doorway's edges): each placed clear of
    the others and inside the image; a lone label stays where it is wanted."""
    rng = np.random.default_rng(0)
    anchors = np.array([300.0, 240.0]) + rng.uniform(-10, 10, (10, 2))
    sizes = np.tile([120.0, 14.0], (10, 1))
    corners = place_labels(anchors, sizes, 640, 480)
    boxes = np.hstack([corners, corners + sizes])
    assert np.all(boxes[:, :2] >= 0) and np.all(boxes[:, 2] <= 639) and np.all(boxes[:, 3] <= 479)
    for i in range(10):
        for j in range(i):
            a, b = boxes[i], boxes[j]
            assert a[0] >= b[2] or a[2] <= b[0] or a[1] >= b[3] or a[3] <= b[1]
    np.testing.assert_allclose(place_labels(anchors[:1], sizes[:1], 640, 480)[0], anchors[0] - [0.0, 14.0])
