"""The synthetic camera (sim/camera_sim.py): its images show the true geometry, so its ground
truth is what sim.sensors computes (the features of (3.6)-(3.7) and (3.15))."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from qpctl.frames import Mount
from sim import sensors
from sim.camera_sim import (
    END,
    FLOOR,
    SKIRT,
    SKIRTING_HEIGHT,
    WALL_L,
    WALL_R,
    CorridorRenderer,
    Scene,
    occluder_for_fraction,
    person_mask,
    render_camera,
    sample_appearance,
)
from sim.world import Door

CORRIDOR = Mount(l=0.4, w=0.32, h=0.8, theta=0.0, fov=np.deg2rad(85.0))  # 4.1.5
DOOR = Mount(l=0.0, w=-0.32, h=0.5, theta=-0.88, fov=np.deg2rad(100.0))  # 3.4.1, camera 2
SCENE = Scene(width=1.8, length=30.0, doors=(Door("right", 5.0, 0.9, -0.9), Door("left", 8.0, 0.9, 0.9)))


def test_render_camera_has_the_mounts_field_of_view():
    cam = render_camera(CORRIDOR)
    assert (cam.width, cam.height) == (640, 480)
    assert 2 * np.arctan(cam.width / 2 / cam.fx) == pytest.approx(CORRIDOR.fov, abs=1e-12)


@pytest.mark.parametrize("pose", [(1.0, 0.0, 0.0), (2.0, -0.3, 0.3), (0.5, 0.2, -0.33)])
def test_floor_and_wall_hits_lie_on_their_planes(pose):
    r = CorridorRenderer(render_camera(CORRIDOR), SCENE)
    pts, z, mat = r.cast(np.array(pose))
    cam = r.camera
    v = np.arange(cam.height)[:, None] * np.ones((1, cam.width))
    floor = mat == FLOOR
    assert floor.any()
    # a floor point at z-depth z lies h below the optical centre: y_n = h / z
    np.testing.assert_allclose(z[floor], CORRIDOR.h / ((v[floor] - cam.cy) / cam.fy), rtol=1e-4)
    np.testing.assert_allclose(pts[..., 2][floor], 0.0, atol=1e-4)
    np.testing.assert_allclose(np.abs(pts[..., 1][(mat == WALL_L) | (mat == WALL_R)]), 0.9, atol=1e-4)


@pytest.mark.parametrize("pose", [(1.0, 0.0, 0.0), (2.0, -0.3, 0.3), (0.5, 0.2, -0.33)])
def test_wall_floor_edges_of_the_image_are_the_true_boundaries(pose):
    """The first floor pixel of each row (from the left, and from the right) lies on the image
    of the wall/floor boundary with angle theta_l (theta_r) through the true vanishing point."""
    pose = np.array(pose)
    r = CorridorRenderer(render_camera(CORRIDOR), Scene(width=1.8, length=30.0))
    _, _, mat = r.cast(pose)
    cam = r.camera
    f = sensors.corridor_features(pose, CORRIDOR, 1.8)
    tl, tr = sensors.boundary_angles(pose, CORRIDOR, 1.8)
    checked = 0
    for row in range(int(cam.cy) + 40, cam.height, 10):
        floor = np.flatnonzero(mat[row] == FLOOR)
        y = (row - cam.cy) / cam.fy
        for col, theta in ((floor[0], tl), (floor[-1], tr)):
            if col in (0, cam.width - 1):
                continue
            x = (col - cam.cx) / cam.fx
            # distance to the line x cos(theta) + y sin(theta) = rho, in pixels
            rho = f.x_f * np.cos(theta) + f.y_f * np.sin(theta)
            assert abs(x * np.cos(theta) + y * np.sin(theta) - rho) * cam.fx < 1.0
            checked += 1
    assert checked >= 10


def test_the_doorpost_foot_pixel_sees_the_doorpost_foot():
    pose = np.array([3.0, 0.1, 0.0])
    r = CorridorRenderer(render_camera(DOOR), SCENE)
    frame = r.render(pose, sample_appearance(np.random.default_rng(0)), np.random.default_rng(1))
    pts, _, mat = r.cast(pose)
    near = 0
    assert frame.post_in_view[near]
    u, v = frame.post_px[near]
    post = SCENE.doorposts()[near]
    # the 3 x 3 pixels around the projected foot hit floor or wall within a pixel's footprint of D
    win = pts[int(v) - 1:int(v) + 2, int(u) - 1:int(u) + 2]
    d = np.hypot(win[..., 0] - post[0], win[..., 1] - post[1])
    footprint = frame.doorposts[near].r / r.camera.fx * 3
    assert d.min() < footprint
    # the frame's moulding is painted on the wall plane: the foot is where wall meets floor
    assert {FLOOR, WALL_R} <= set(np.unique(mat[int(v) - 2:int(v) + 3, int(u) - 2:int(u) + 3]).tolist())
    # and the ground truth is sensors.doorpost_feature of that foot
    exact = sensors.doorpost_feature(pose, DOOR, post)
    assert frame.doorposts[near] == exact


def test_rendering_is_seeded():
    r = CorridorRenderer(render_camera(CORRIDOR), SCENE)
    a = r.render((1.0, 0.0, 0.1), sample_appearance(np.random.default_rng(3)), np.random.default_rng(4))
    b = r.render((1.0, 0.0, 0.1), sample_appearance(np.random.default_rng(3)), np.random.default_rng(4))
    c = r.render((1.0, 0.0, 0.1), sample_appearance(np.random.default_rng(3)), np.random.default_rng(5))
    assert np.array_equal(a.image, b.image) and np.array_equal(a.depth, b.depth)
    assert not np.array_equal(a.image, c.image)


def test_occluder_hides_the_requested_share_of_the_lower_two_thirds():
    rng = np.random.default_rng(0)
    for frac in (0.1, 0.3):
        occ = occluder_for_fraction(640, 480, frac, rng)
        m = person_mask(640, 480, occ)
        assert m[160:].mean() == pytest.approx(frac, abs=0.01)


def test_depth_image_is_the_z_depth_with_holes_at_discontinuities():
    r = CorridorRenderer(render_camera(DOOR), SCENE)
    pose = np.array([3.0, 0.1, 0.0])
    _, z, _ = r.cast(pose)
    frame = r.render(pose, sample_appearance(np.random.default_rng(0)), np.random.default_rng(1))
    valid = frame.depth > 0
    assert 0.9 < valid.mean() < 0.995
    rel = np.abs(frame.depth[valid] - z[valid]) / z[valid]
    assert np.median(rel) < 0.005
    # the jump from the wall to the room behind the doorway has no return on its edge
    u = int(round(frame.post_px[0][0]))
    v = int(round(frame.post_px[0][1])) - 40
    assert np.any(frame.depth[v, u - 3:u + 4] == 0)


def test_skirting_kinds_share_the_scene_and_differ_only_by_the_board():
    """"none" draws what the renderer drew before boards (the board is drawn last), a board's
    height is 5-15 cm, a dark board is darker than the wall, and every board's brightness is
    at least 0.15 from the floor's (the floor's edge stays visible)."""
    for seed in range(40):
        none = sample_appearance(np.random.default_rng(seed))
        assert none.skirting == 0.0
        for kind in ("dark", "light"):
            ap = sample_appearance(np.random.default_rng(seed), kind)
            assert SKIRTING_HEIGHT[0] <= ap.skirting <= SKIRTING_HEIGHT[1]
            np.testing.assert_array_equal(np.delete(ap.albedo, SKIRT, axis=0), np.delete(none.albedo, SKIRT, axis=0))
            assert replace(ap, albedo=none.albedo, skirting=0.0) == replace(none, albedo=none.albedo)
            board, floor = ap.albedo[SKIRT].mean(), ap.albedo[FLOOR].mean()
            assert abs(board - floor) >= 0.15 - 1e-9
            if kind == "dark":
                assert board < ap.albedo[WALL_L].mean() and board < ap.albedo[WALL_R].mean()
    with pytest.raises(ValueError, match="skirting"):
        sample_appearance(np.random.default_rng(0), "oak")


@pytest.mark.parametrize("kind", ["dark", "light"])
def test_a_skirting_board_covers_the_walls_below_its_height_up_to_the_door_frames(kind):
    """Rendered without noise and blur, with and without its board, a frame differs exactly on
    the wall pixels (the cast's own hits) at most the board's height above the floor, outside
    the door frames' moulding (which reaches the floor), and the ground truth is unchanged.
    (The exposure is lowered so that a light board and a light wall do not both saturate.)"""
    r = CorridorRenderer(render_camera(DOOR), SCENE)
    pose = np.array([3.0, 0.1, 0.0])
    ap = replace(sample_appearance(np.random.default_rng(4), kind), noise=0.0, blur=0.0, gain=0.5)
    board = r.render(pose, ap, np.random.default_rng(1))
    bare = r.render(pose, replace(ap, skirting=0.0), np.random.default_rng(1))
    pts, _, mat = r.cast(pose)
    X, Y, Z = pts[..., 0], pts[..., 1], pts[..., 2]
    frame = np.zeros(mat.shape, bool)
    for d in SCENE.doors:
        frame |= ((np.sign(Y) == np.sign(d.wall_y)) & (X >= d.at - d.width / 2 - SCENE.trim)
                  & (X <= d.at + d.width / 2 + SCENE.trim) & (Z <= SCENE.door_height + SCENE.trim))
    expected = np.isin(mat, (WALL_L, WALL_R, END)) & (Z <= ap.skirting) & ~frame
    changed = np.any(board.image != bare.image, axis=2)
    assert expected.sum() > 2000
    assert np.mean(changed[expected]) > 0.99 and not changed[~expected].any()
    assert board.doorposts == bare.doorposts and board.corridor == bare.corridor
