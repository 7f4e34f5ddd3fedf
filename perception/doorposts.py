"""Doorposts from images and depth: detection, frame-to-frame tracking, phi_d (3.16), r (3.17),
and the depth-image variant of 4.2.5.

Image variant. A level camera (optical axis parallel to the floor, 3.1) images world verticals
as image verticals, so a doorpost is a near-vertical line of the corridor structure whose
bottom end lies on a wall/floor boundary. What tells the doorpost from the other verticals
standing on that boundary (the outer edge of the door frame, wall seams) is that the boundary
*ends* there: on the wall side the floor meets the wall, on the opening side the floor goes on
into the doorway, so the boundary's edge contrast vanishes past the post. The foot D is the
intersection of the post's line with the boundary's line (both fitted over their whole length,
which places D to a fraction of a pixel), and

    phi_d = arctan(x_P)              (3.16)
    r = h / (y_P cos(phi_d))         (3.17)

from its normalised image coordinates P = (x_P, y_P).

The foot is the floor contact. A skirting board (often darker than the wall), a plinth, or the
far edge of the threshold seen through the opening is a wall line that ends at the post like the
floor's edge, above it, and the post's edge may stop there; a foot there would leave phi_d
right and make r too long by h / (h - z) for a line at height z. So the lines ending on the
post's line a little below (up to ``MAX_LIFT``) are feet too, and the floor's edge is the lowest
of those that run along the wall (a floor seam is broken where neighbouring tiles match). The
edges of one frame (its moulding's two edges, the jamb's back edge seen through the opening)
give one doorpost. Given the wall/floor boundaries found by the corridor pipeline (``floor``),
a doorpost is also required to stand on one of them: verticals standing on anything else
(a door leaf's free edge, furniture seen through the doorway, a notice on the wall) are not
where a door frame meets the floor.

Tracking. Each post is followed from frame to frame: detections are associated to the tracks
by the predicted foot (gating), and a track that is not re-detected (the boundary hidden, a
person in front) is followed by a moving-edges search [Bou89]: sample points along the
previous post line, search along its normal for the strongest gradient of the same polarity,
refit the line; its foot keeps the image row of the last foot on the boundary line tracked the
same way.

Odometry. A door camera low on the chair (h = 0.5 m) loses the foot and then the whole
wall/floor boundary below the image at r ~ 0.4 m, while the post is still inside the horizontal
field of view and the chair can still hit it. Given the robot's SE(2) increment since the last
frame, a track that is neither re-detected nor followed is predicted: its foot, a floor point
of F_r (3.15), is moved by the inverse increment and (phi_d, r) recomputed through the mount.
A prediction carries ``predicted=True`` and a lower confidence; it ends when the post leaves
the horizontal field of view or after ``max_predicted`` m of travel, and a detection within
the gate of its predicted foot resumes the measurements.

Depth variant (4.2.5, [ZJX+14]). Holes (0) are filled with the nearest valid depth (0 when
there is none), a bilateral filter smooths the depth while keeping its discontinuities (on the
depth alone: OpenCV's joint colour-depth filter is in the contrib package, which this project
does not use), vertical lines are extracted from the depth image with LSD, a doorpost is a
long vertical depth discontinuity, and its distance is the mean-shift mode of the depth over
5 pixels on the near side of the line: z_d, then r = z_d / cos(phi_d) since z_d = r cos(phi_d)
and phi_d from the line's column by (3.16).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from perception.camera import PinholeCamera
from perception.lines import Segments, classify, detect_segments
from qpctl.features.doorpost import DoorpostFeature, doorpost_from_image
from qpctl.frames import Mount

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Doorpost:
    """A doorpost seen in one image: its foot and top pixels, the boundary it stands on
    (``boundary``: 2 x 2 pixels, its far end first and the foot last), the side of
    the opening in the image (+1: right of the post, -1: left), and the feature (3.16)-(3.17)."""

    foot: Array
    top: Array
    boundary: Array
    opening: int
    feature: DoorpostFeature
    score: float = 0.0


def feature_from_foot(foot_px: Array, camera: PinholeCamera, ident: int = 0, confidence: float = 1.0) -> DoorpostFeature:
    """(phi_d, r) of the foot pixel by (3.16)-(3.17), with the mount's height h."""
    x, y = camera.normalised(np.asarray(foot_px, dtype=float))
    f = doorpost_from_image(float(x), float(y), camera.mount.h, ident)
    return replace(f, confidence=confidence) if f.valid else f


def _intersect(p0: Array, p1: Array, q0: Array, q1: Array) -> Array | None:
    a = np.cross(np.append(p0, 1.0), np.append(p1, 1.0))
    b = np.cross(np.append(q0, 1.0), np.append(q1, 1.0))
    x = np.cross(a, b)
    if abs(x[2]) < 1e-9:
        return None
    return x[:2] / x[2]


def _sample(gray: NDArray[np.float32], pts: Array) -> Array:
    m = pts.astype(np.float32).reshape(-1, 1, 2)
    return cv2.remap(gray, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()


def _sides(gray: NDArray[np.float32], start: Array, direction: Array, length: float, offset: float,
           normal: Array | None = None) -> tuple[Array, Array] | None:
    """Intensities at ``offset`` px on either side (+n, -n) of the segment from ``start`` over
    ``length`` px in ``direction``, n = ``normal`` or (-d_y, d_x); None when it is (nearly)
    out of the image."""
    d = direction / np.linalg.norm(direction)
    n = np.array([-d[1], d[0]]) if normal is None else normal / np.linalg.norm(normal)
    t = np.arange(2.0, max(length, 3.0), 1.0)
    p = start + t[:, None] * d
    inside = (p[:, 0] >= 0) & (p[:, 0] <= gray.shape[1] - 1) & (p[:, 1] >= 0) & (p[:, 1] <= gray.shape[0] - 1)
    if inside.sum() < 3:
        return None
    p = p[inside]
    return _sample(gray, p + offset * n), _sample(gray, p - offset * n)


def edge_contrast(gray: NDArray[np.float32], start: Array, direction: Array, length: float, offset: float = 3.0) -> float:
    """Mean |I(p + offset n) - I(p - offset n)| along the segment from ``start`` over
    ``length`` px in ``direction`` (n its normal): the strength of an edge along that line."""
    s = _sides(gray, start, direction, length, offset)
    return float("nan") if s is None else float(np.mean(np.abs(s[0] - s[1])))


def boundary_ends(gray: NDArray[np.float32], foot: Array, far: Array, near: Array, length: float,
                  end_ratio: float, offset: float = 3.0) -> tuple[bool, float]:
    """Whether the wall/floor boundary from ``far`` ends at ``foot`` (a doorpost), and how
    clearly (in [0, 1]). It ends when past the foot either its edge vanishes (the floor goes on
    into the doorway) or the wall side (above the line) changes while the floor side stays
    (the doorway behind the post is not the wall): each side is compared before (ending at
    ``near``) and after ``foot``."""
    d = foot - far
    up = np.array([-d[1], d[0]])
    up = up if up[1] < 0 else -up  # the wall is above a floor line seen below the horizon
    before = _sides(gray, near, -d, length, offset, up)
    after = _sides(gray, foot, d, length, offset, up)
    if before is None or after is None:
        return False, 0.0
    c_before = float(np.mean(np.abs(before[0] - before[1])))
    c_after = float(np.mean(np.abs(after[0] - after[1])))
    if c_before <= 0:
        return False, 0.0
    if c_after <= end_ratio * c_before:
        return True, 1.0 - c_after / c_before
    wall = abs(float(np.median(after[0]) - np.median(before[0])))
    floor = abs(float(np.median(after[1]) - np.median(before[1])))
    if wall > 0.5 * c_before and floor < 0.35 * wall:
        return True, float(min(1.0, wall / c_before) * (1 - floor / wall) * 0.8)
    return False, 0.0


def merge_verticals(segments: Segments, line_tol: float = 1.5, gap_tol: float = 15.0) -> Segments:
    """Join near-vertical segments lying on one image column (within ``line_tol`` px) with gaps
    of at most ``gap_tol`` px: the pieces into which LSD cuts a low-contrast vertical edge. The
    joined segment runs from the top end of its highest piece to the bottom end of its lowest,
    so that a post a little off the vertical (a photo's roll, a lens's residual distortion)
    keeps its bottom end where the image has it. (The general merge of
    :func:`perception.lines.merge_collinear` does this for any direction at a quadratic cost;
    verticals only need a sort by column.)"""
    if len(segments) < 2:
        return segments
    e = segments.endpoints
    u = 0.5 * (e[:, 0] + e[:, 2])
    v0, v1 = np.minimum(e[:, 1], e[:, 3]), np.maximum(e[:, 1], e[:, 3])
    ends = np.where((e[:, 1] <= e[:, 3])[:, None], e, e[:, [2, 3, 0, 1]])  # (top, bottom)
    order = np.lexsort((v0, np.round(u / line_tol)))
    out: list[list] = []  # column (length-weighted), length, top end, bottom end
    for i in order:
        if out and abs(out[-1][0] - u[i]) <= line_tol and v0[i] - out[-1][3][1] <= gap_tol:
            cur = out[-1]
            w = v1[i] - v0[i]
            cur[0] = (cur[0] * cur[1] + u[i] * w) / max(cur[1] + w, 1e-9)
            cur[1] += w
            if v1[i] > cur[3][1]:
                cur[3] = ends[i, 2:]
        else:
            out.append([u[i], v1[i] - v0[i], ends[i, :2], ends[i, 2:]])
    return Segments(np.array([[*top, *bottom] for _, _, top, bottom in out]))


# The highest edge above the floor at which a doorpost's line may stop on the wall: the top of
# a skirting board (5-15 cm), of a plinth, or the far edge of a door's threshold seen through
# the opening. A foot found there is moved down to the floor's edge below it: D is on the
# floor (3.15), and a foot lifted to height z makes r of (3.17) too long by h / (h - z).
MAX_LIFT = 0.2  # [m]
# The widest door frame moulding (casing) on the wall around an opening: 5-10 cm in buildings,
# 7 cm in sim.camera_sim. Two verticals on the wall's foot line closer than this are its edges.
MOULDING = 0.12  # [m]


@dataclass(frozen=True)
class _Lines:
    """The image and the segments the detector works on: the joined verticals first (``n_posts``
    of them), then the non-steep segments the boundaries are taken from."""

    gray: NDArray[np.float32]
    endpoints: Array
    lengths: Array
    n_posts: int


@dataclass(frozen=True)
class _Foot:
    """A candidate foot: the post and boundary segments (indices) it joins, its pixel, the
    boundary's end near the post and far from it, and how clearly the boundary ends there."""

    post: int
    line: int
    px: Array
    near: Array
    far: Array
    clarity: float


def detect_doorposts(
    gray: NDArray,
    segments: Segments,
    camera: PinholeCamera,
    *,
    vertical_tol: float = np.deg2rad(3.0),
    min_post: float = 40.0,
    min_boundary: float = 20.0,
    join: float = 6.0,
    gap: float = 40.0,
    reach: float = 40.0,
    end_ratio: float = 0.35,
    min_height: float = 1.2,
    max_lift: float = MAX_LIFT,
    tau: float = 2.0,
    prefer_lower: float = 0.5,
    floor: Sequence[Array] = (),
    floor_tol: float = np.deg2rad(1.0),
    min_separation: float = 0.3,
) -> list[Doorpost]:
    """Doorposts of one image (the image variant, module docstring).

    Parameters
    ----------
    gray : array (H, W)
        The (rectified) image, for the boundary-end test.
    segments : Segments
        Its LSD segments.
    camera : PinholeCamera
        Intrinsics and the mount (its height h gives r by (3.17)).
    vertical_tol : float
        Orientation tolerance of a post (rad).
    min_post, min_boundary : float
        Shortest post and boundary segment (px).
    join : float
        Largest distance (px) between the post's bottom end and the boundary's line.
    gap : float
        Largest distance (px) from the boundary segment's end to the post (a door frame's
        moulding may interrupt the wall/floor edge just before the post).
    reach : float
        Largest gap (px) between the post segment's bottom end and the boundary, bridged only
        when the edge goes on along the gap with at least half the post's contrast.
    end_ratio : float
        The boundary ends at a doorpost (:func:`boundary_ends`) when its contrast past the
        post is below this share of its contrast before it, or when the wall side changes.
    min_height : float
        A post reaches at least this height (m) above the floor, or the image top.
    max_lift : float
        Height (m) up to which a foot found on a wall line is moved down to a line below it
        that also ends at the post (:func:`_floor_contact`): the floor's edge under a skirting
        board's top.
    tau : float
        A segment counts for the support of a foot's boundary line when its own line passes
        within this distance (px) of the foot (:func:`_support`).
    prefer_lower : float
        A lower line is the floor's edge when its support is at least this share of the best
        of those lines (a floor seam along the wall is a broken line).
    floor : sequence of (2, 2) arrays
        Wall/floor boundaries found otherwise (two pixels on each: the corridor's, from
        :meth:`perception.corridor.CorridorResult.floor_lines`). When given, a doorpost is a
        vertical whose foot lies on one of them where it ends (:func:`_floor_feet`): a door
        frame meeting the floor; verticals standing on nothing else are not doorposts.
    floor_tol : float
        A post's bottom end lies on a floor line within this angle (rad) seen from the line's
        first point (the vanishing point: the line's own angular error), or ``join`` px.
    min_separation : float
        Feet closer than this on the floor (m) are one doorpost (the edges of one frame's
        moulding and jamb): the one nearest the opening is kept (:func:`_one_per_frame`).

    Returns
    -------
    list of Doorpost, by decreasing score, at most one per foot.
    """
    lines = _detector_lines(gray, segments, vertical_tol)
    e, L = lines.endpoints, lines.lengths
    idx = np.arange(len(L))
    bnd = np.flatnonzero((idx >= lines.n_posts) & (L >= min_boundary) & (np.minimum(e[:, 1], e[:, 3]) > camera.cy + 2))
    found: list[tuple[Doorpost, bool, float]] = []
    for i in np.flatnonzero((idx < lines.n_posts) & (L >= min_post)):
        a, b = e[i, :2], e[i, 2:]
        top, bot = (a, b) if a[1] < b[1] else (b, a)
        if bot[1] <= camera.cy + 5:
            continue
        feet = [f for j in bnd if (f := _foot_on(lines, i, int(j), top, bot, camera.cy, join, gap, reach, end_ratio))]
        foot = _floor_contact(lines, feet, bnd, top, bot, camera, max_lift, gap, end_ratio, tau, prefer_lower) if feet else None
        if len(floor) and (foot is None or not _on_floor(foot.px, floor, join, floor_tol)):
            # on the floor lines given, a foot found on the local segments, or else on them
            feet = _floor_feet(lines, i, top, bot, floor, camera, join, max_lift, end_ratio, floor_tol)
            foot = max(feet, key=lambda f: f.clarity) if feet else None
        post = _doorpost(lines, foot, top, camera, min_height) if foot is not None else None
        if post is not None:
            found.append((post, bool(np.hypot(*(foot.px - bot)) <= join), float(np.hypot(*(foot.px - foot.near)))))
    posts = _one_per_frame(sorted(found, key=lambda t: -t[0].score), camera.mount, min_separation)
    kept: list[Doorpost] = []
    for p in posts:
        if all(np.hypot(*(p.foot - k.foot)) > 8.0 for k in kept):
            kept.append(p)
    return kept


def _detector_lines(gray: NDArray, segments: Segments, vertical_tol: float) -> _Lines:
    """The posts (verticals, joined: a low-contrast post comes out of LSD in pieces) and the
    candidate boundaries (the segments far from vertical)."""
    g = (gray if gray.ndim == 2 else cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)).astype(np.float32)
    vertical, _ = classify(segments, vertical_tol=vertical_tol)
    steep = classify(segments, vertical_tol=np.deg2rad(15.0))[0]
    posts = merge_verticals(segments.subset(vertical), line_tol=1.5, gap_tol=15.0)
    segs = Segments(np.concatenate([posts.endpoints, segments.endpoints[~vertical & ~steep]]))
    return _Lines(g, segs.endpoints, segs.lengths, len(posts))


def _foot_on(lines: _Lines, i: int, j: int, top: Array, bot: Array, horizon: float, join: float, gap: float,
             reach: float, end_ratio: float) -> _Foot | None:
    """The foot where post ``i`` (from ``top`` to ``bot``) meets boundary ``j``: their lines'
    intersection, within ``join`` px of the post's bottom end (or up to ``reach`` below it
    when the post's edge goes on there), where the boundary ends (:func:`_ending`)."""
    g, e, L = lines.gray, lines.endpoints, lines.lengths
    foot = _intersect(top, bot, e[j, :2], e[j, 2:])
    if foot is None or foot[1] <= horizon + 2 or abs(foot[0] - bot[0]) > join:
        return None
    drop = float(np.hypot(*(foot - bot)))
    if drop > join and (drop > reach or foot[1] < bot[1]
                        or edge_contrast(g, bot, foot - bot, drop) < 0.5 * edge_contrast(g, top, bot - top, float(L[i]))):
        return None
    return _ending(lines, i, j, foot, gap, end_ratio)


def _ending(lines: _Lines, i: int, j: int, foot: Array, gap: float, end_ratio: float) -> _Foot | None:
    """The foot ``foot`` of post ``i`` on boundary ``j`` when the boundary comes to within
    ``gap`` px of it (a door frame's moulding may interrupt the wall/floor edge just before the
    post), points at it, and ends there (:func:`boundary_ends`)."""
    q0, q1 = lines.endpoints[j, :2], lines.endpoints[j, 2:]
    near, far = (q0, q1) if np.hypot(*(q0 - foot)) < np.hypot(*(q1 - foot)) else (q1, q0)
    if np.hypot(*(foot - near)) > gap or (foot - far) @ (near - far) < 0:
        return None
    length = min(float(np.hypot(*(near - far))), 40.0)
    ends, clarity = boundary_ends(lines.gray, foot, far, near, length, end_ratio)
    return _Foot(i, j, foot, near, far, clarity) if ends else None


def _floor_contact(lines: _Lines, feet: list[_Foot], bnd: NDArray[np.int64], top: Array, bot: Array,
                   camera: PinholeCamera, max_lift: float, gap: float, end_ratio: float, tau: float,
                   prefer_lower: float) -> _Foot:
    """The foot of the post on the floor, from its ``feet`` (one per boundary it meets).

    The post's edge may stop at a wall line above the floor that ends at the post like the
    floor's edge: a skirting board's top (a dark board against a dark frame), a plinth's, or
    the far edge of a threshold seen through the opening. So the lines that end on the post's
    line below a foot, up to ``max_lift`` under it (a point at height z on the post's vertical
    has v - c_y = (1 - z / h)(v_floor - c_y), c_y the horizon of the level camera of 3.1), are
    feet too. A floor seam (along the wall or across it) and a threshold's edges are short or
    broken where neighbouring tiles match, while the wall's foot runs along the whole wall:
    the floor's edge is the lowest of the feet whose line's support (:func:`_support`) is at
    least ``prefer_lower`` of the best's."""
    e, L, cy = lines.endpoints, lines.lengths, camera.cy
    cands = {f.line: f for f in feet}
    for f in feet:
        for j in bnd:
            low = _intersect(top, bot, e[j, :2], e[j, 2:])
            if (int(j) in cands or low is None or low[1] <= f.px[1] + 1.0
                    or f.px[1] - cy < (1.0 - max_lift / camera.mount.h) * (low[1] - cy)):
                continue
            if (g := _ending(lines, f.post, int(j), low, gap, end_ratio)) is not None:
                cands[int(j)] = g
    support = {j: _support(e[bnd], L[bnd], f, tau) for j, f in cands.items()}
    best = max(support.values())
    strong = [f for j, f in cands.items() if support[j] >= prefer_lower * best]
    lowest = max(f.px[1] for f in strong)
    # both posts of a doorway stand on the wall's one foot line: of the pieces of that line,
    # the post's own is the one ending nearest it
    return min((f for f in strong if f.px[1] >= lowest - 1.5), key=lambda f: float(np.hypot(*(f.px - f.near))))


def _support(ends: Array, lengths: Array, foot: _Foot, tau: float, angle_tol: float = np.deg2rad(4.0)) -> float:
    """Total length of the segments ``ends`` (n x 4) on the line of ``foot``'s boundary: those
    whose line passes within ``tau`` px of the foot and whose direction is within ``angle_tol``
    of the boundary's (a short piece's own direction is the uncertain one)."""
    d = ends[:, 2:] - ends[:, :2]
    n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    off = np.abs(np.einsum("ij,ij->i", foot.px - ends[:, :2], n))
    b = foot.near - foot.far
    cos = np.abs(d @ b) / np.maximum(np.hypot(d[:, 0], d[:, 1]) * np.hypot(*b), 1e-12)
    return float(lengths[(off <= tau) & (cos >= np.cos(angle_tol))].sum())


def _on_floor(px: Array, floor: Sequence[Array], join: float, floor_tol: float) -> bool:
    """Whether the pixel ``px`` lies on one of the ``floor`` lines, within ``join`` px or the
    angle ``floor_tol`` seen from the line's first point (the vanishing point)."""
    for line in floor:
        p0, p1 = np.asarray(line, dtype=float)
        d = (p1 - p0) / max(float(np.hypot(*(p1 - p0))), 1e-12)
        q = px - p0
        if abs(q[0] * d[1] - q[1] * d[0]) <= max(join, float(np.hypot(*q)) * np.tan(floor_tol)):
            return True
    return False


def _floor_feet(lines: _Lines, i: int, top: Array, bot: Array, floor: Sequence[Array], camera: PinholeCamera,
                join: float, max_lift: float, end_ratio: float, floor_tol: float, length: float = 40.0) -> list[_Foot]:
    """The feet of post ``i`` on the given floor lines: the intersection of the post's line
    with a floor line, the post's bottom end on it (within ``join`` px or the line's angular
    error ``floor_tol`` seen from its first point) or lifted above it by a board or plinth up
    to ``max_lift`` (the relation of :func:`_floor_contact`), where the line ends
    (:func:`boundary_ends`, on whichever side the wall is). Each foot's boundary is ``length``
    px of the floor line on the wall's side, and its ``line`` is -1 - the floor line's index."""
    cy, h = camera.cy, camera.mount.h
    out = []
    for k, line in enumerate(floor):
        p0, p1 = np.asarray(line, dtype=float)
        foot = _intersect(top, bot, p0, p1)
        if foot is None or foot[1] <= cy + 2:
            continue
        # the floor line's own angular error, seen at the foot, or join px
        tol = max(join, float(np.hypot(*(foot - p0))) * np.tan(floor_tol))
        lifted = bot[1] - cy >= (1.0 - max_lift / h) * (foot[1] - cy)
        if bot[1] > foot[1] + tol or (bot[1] < foot[1] - tol and not lifted):
            continue
        d = (p1 - p0) / max(float(np.hypot(*(p1 - p0))), 1e-12)
        for side in (1.0, -1.0):
            far, near = foot - side * length * d, foot - side * d
            ends, clarity = boundary_ends(lines.gray, foot, far, near, length, end_ratio)
            if ends:
                out.append(_Foot(i, -1 - k, foot, near, far, clarity))
                break
    return out


def _one_per_frame(posts: list[tuple[Doorpost, bool, float]], mount: Mount, min_separation: float,
                   moulding: float = MOULDING, tau: float = 2.0) -> list[Doorpost]:
    """One doorpost of those whose feet are closer than ``min_separation`` m on the floor (F_r,
    by :func:`foot_in_robot`): the edges of one door frame. ``posts`` pairs each with whether
    its vertical reaches its foot (its bottom end within ``join`` px of it, not bridged) and
    the distance (px) from its foot to the end of the boundary segment it ends.

    Of two feet on one wall line (within ``tau`` px of the other's boundary): closer than
    ``moulding`` m, the two edges of a frame's moulding, of which the opening's is the one
    farther along the line from the wall's side; farther apart, the opening's edge and the
    back edge of the jamb, seen through the opening at a grazing angle and standing on the
    line's extension past it: the one whose vertical reaches the line, then the one where the
    line's segment ends. Of a foot on the wall line and one behind it, the nearer, as in
    :func:`nearest_apart`."""
    kept: list[tuple[Doorpost, bool, float, Array]] = []
    for p, reaches, past in posts:
        foot = foot_in_robot(p.feature, mount)
        clash = next((k for k, (*_, f) in enumerate(kept) if np.hypot(*(foot - f)) < min_separation), None)
        if clash is None:
            kept.append((p, reaches, past, foot))
            continue
        q, q_reaches, q_past, q_foot = kept[clash]
        d = (q.foot - q.boundary[0]) / max(float(np.hypot(*(q.foot - q.boundary[0]))), 1e-9)
        off = p.foot - q.foot
        if abs(off[0] * d[1] - off[1] * d[0]) > tau:
            better = p.feature.r < q.feature.r
        elif np.hypot(*(foot - q_foot)) < moulding:
            better = off @ d > 0
        else:
            better = reaches > q_reaches or (reaches == q_reaches and past < q_past)
        if better:
            kept[clash] = (p, reaches, past, foot)
    order = {id(t[0]): k for k, t in enumerate(posts)}
    return sorted((t[0] for t in kept), key=lambda p: order[id(p)])


def _doorpost(lines: _Lines, foot: _Foot, top: Array, camera: PinholeCamera, min_height: float) -> Doorpost | None:
    """The doorpost of ``foot`` (phi_d, r by (3.16)-(3.17)) if the post reaches ``min_height``
    above the floor (or the image top)."""
    z = camera.mount.h / max((foot.px[1] - camera.cy) / camera.fy, 1e-9)
    height = camera.mount.h - (top[1] - camera.cy) / camera.fy * z
    if top[1] > 3 and height < min_height:
        return None
    L = lines.lengths
    feat = feature_from_foot(foot.px, camera, confidence=float(min(1.0, L[foot.post] / 200.0) * foot.clarity))
    if not feat.valid:
        return None
    d = foot.px - foot.far
    return Doorpost(foot.px, top, np.array([foot.far, foot.px]), int(np.sign(d[0])), feat,
                    float(L[foot.post] + np.hypot(*(foot.near - foot.far))))


def moving_edges(gray: NDArray[np.float32], p0: Array, p1: Array, polarity: float, search: int = 6,
                 step: float = 4.0) -> tuple[Array, Array, float] | None:
    """One moving-edges update [Bou89] of the line p0-p1: at sample points along it, the
    strongest gradient of the same ``polarity`` (sign of the gradient along the normal)
    within +-``search`` px along the normal; the total-least-squares line of the matches
    (re-fitted once without the matches farther than 1.5 px from it). Returns the new end
    points (projected from the old ones) and the share of samples matched, or None."""
    d = p1 - p0
    length = float(np.hypot(*d))
    if length < 2 * step:
        return None
    d = d / length
    n = np.array([-d[1], d[0]])
    t = np.arange(step, length - step + 1e-9, step)
    base = p0 + t[:, None] * d
    offs = np.arange(-search, search + 1, dtype=float)
    pts = base[:, None, :] + offs[None, :, None] * n
    plus = _sample(gray, (pts + n).reshape(-1, 2)).reshape(pts.shape[:2])
    minus = _sample(gray, (pts - n).reshape(-1, 2)).reshape(pts.shape[:2])
    grad = (plus - minus) * polarity
    k = np.argmax(grad, axis=1)
    good = grad[np.arange(len(t)), k] > 8.0
    if good.sum() < max(4, 0.3 * len(t)):
        return None
    m = pts[np.arange(len(t)), k][good]
    for _ in range(2):
        c = m.mean(0)
        u = np.linalg.eigh((m - c).T @ (m - c))[1][:, -1]
        r = np.abs((m - c) @ np.array([-u[1], u[0]]))
        if (r <= 1.5).sum() >= 4:
            m = m[r <= 1.5]
    c = m.mean(0)
    u = np.linalg.eigh((m - c).T @ (m - c))[1][:, -1]
    proj = lambda p: c + ((p - c) @ u) * u  # noqa: E731
    return proj(p0), proj(p1), float(good.mean())


def foot_in_robot(f: DoorpostFeature, mount: Mount) -> Array:
    """The foot D of a doorpost feature as a floor point (x, y) of F_r.

    In F_c, D = (r sin phi_d, h, r cos phi_d) (3.15a)-(3.15b); on the floor the optical axis
    is (cos theta, sin theta) in F_r and the image's x axis, to its right, (sin theta, -cos theta)
    (3.1), from the optical centre at (l, w).
    """
    c, s = np.cos(mount.theta), np.sin(mount.theta)
    x_d, z_d = f.r * np.sin(f.phi_d), f.r * np.cos(f.phi_d)
    return np.array([mount.l + z_d * c + x_d * s, mount.w + z_d * s - x_d * c])


def feature_of_floor_point(point: Array, mount: Mount, ident: int = 0, confidence: float = 1.0,
                           predicted: bool = False) -> DoorpostFeature:
    """(phi_d, r) of the floor point ``point`` = (x, y) of F_r seen by ``mount``: the inverse of
    :func:`foot_in_robot`, phi_d = atan2(x_d, z_d), r = hypot(x_d, z_d) (3.15). Not seen when
    the point is outside the horizontal field of view or not in front of the camera."""
    c, s = np.cos(mount.theta), np.sin(mount.theta)
    dx, dy = float(point[0]) - mount.l, float(point[1]) - mount.w
    x_d, z_d = s * dx - c * dy, c * dx + s * dy
    phi = float(np.arctan2(x_d, z_d))
    if abs(phi) > mount.fov / 2 or (z_d <= 0.0 and mount.fov < np.pi):
        return DoorpostFeature.not_seen(ident)
    return DoorpostFeature(phi_d=phi, r=float(np.hypot(x_d, z_d)), confidence=confidence, ident=ident,
                           predicted=predicted)


def in_new_frame(point: Array, increment: Array) -> Array:
    """A point fixed in the world, given in the old robot frame, in the robot frame after the
    robot moved by ``increment`` = (dx, dy, dtheta) (expressed in the old frame): R(-dtheta)(p - t)."""
    c, s = np.cos(increment[2]), np.sin(increment[2])
    q = np.asarray(point, dtype=float) - np.asarray(increment[:2], dtype=float)
    return np.array([c * q[0] + s * q[1], -s * q[0] + c * q[1]])


def predict_feature(f: DoorpostFeature, mount: Mount, increment: Array, confidence: float) -> DoorpostFeature:
    """The feature of a static doorpost after the robot moved by ``increment`` (its SE(2)
    pose change in the old robot frame, e.g. ``Unicycle().integrate(zeros(3), u, dt)``, the exact
    arc of (1.2)): the foot in F_r, moved by the inverse increment, seen again through the mount.
    Marked ``predicted``; not seen once outside the horizontal field of view."""
    point = in_new_frame(foot_in_robot(f, mount), increment)
    return feature_of_floor_point(point, mount, f.ident, confidence, predicted=True)


@dataclass(frozen=True)
class Track:
    """A tracked doorpost: identity, the last :class:`Doorpost` measured (detected or followed),
    the edge polarities of its post and boundary lines, how many frames it has been followed
    without a detection, and, while it is predicted by odometry, the prediction and the
    distance travelled since the last measurement."""

    ident: int
    post: Doorpost
    post_polarity: float
    boundary_polarity: float
    coasted: int = 0
    estimate: DoorpostFeature | None = None
    travelled: float = 0.0

    @property
    def feature(self) -> DoorpostFeature:
        """This frame's feature: the prediction, or else the last measurement."""
        return self.post.feature if self.estimate is None else self.estimate

    def foot_px(self, camera: PinholeCamera) -> Array:
        """Where the foot is expected in the image, for gating: the last measured foot, or the
        pixel of the predicted foot (x_P, y_P) = (tan phi_d, h / (r cos phi_d)), by (3.16)-(3.17)
        inverted (possibly outside the image)."""
        if self.estimate is None:
            return self.post.foot
        f = self.estimate
        return camera.pixel(np.array([np.tan(f.phi_d), camera.mount.h / (f.r * np.cos(f.phi_d))]))


def edge_polarity(gray: NDArray[np.float32], p0: Array, p1: Array) -> float:
    """Sign of the intensity change across the line p0 -> p1 along its normal (-d_y, d_x)."""
    d = (p1 - p0) / max(np.hypot(*(p1 - p0)), 1e-9)
    n = np.array([-d[1], d[0]])
    mid = 0.5 * (p0 + p1)
    return float(np.sign(_sample(gray, np.array([mid + 2 * n]))[0] - _sample(gray, np.array([mid - 2 * n]))[0]) or 1.0)


@dataclass(frozen=True)
class DoorpostTracker:
    """Frame-to-frame doorpost tracking (module docstring). Immutable: :meth:`update` returns
    the new tracker and the features of this frame.

    ``max_predicted`` is the longest travel (m) over which a doorpost that is no longer
    measured is predicted by odometry, and ``predicted_confidence`` the share of its last
    measured confidence that a prediction starts with (falling linearly to 0 at
    ``max_predicted``). Two feet closer than ``min_separation`` m on the floor are one post
    (:func:`nearest_apart`)."""

    camera: PinholeCamera
    tracks: tuple[Track, ...] = ()
    next_ident: int = 0
    gate: float = 40.0
    max_coast: int = 200
    search: int = 10  # px along the edge normal: the motion of an edge between two frames
    max_predicted: float = 1.0
    predicted_confidence: float = 0.5
    min_separation: float = 0.3

    def update(self, gray: NDArray, segments: Segments | None = None,
               motion: Array | None = None) -> tuple["DoorpostTracker", tuple[DoorpostFeature, ...]]:
        """Track the doorposts of one frame.

        Parameters
        ----------
        gray : array (H, W) or (H, W, 3)
            The (rectified) frame.
        segments : Segments, optional
            Its LSD segments (detected here when not given).
        motion : array (3,), optional
            The robot's pose increment (dx, dy, dtheta) since the last frame, in the robot
            frame of the last frame: odometry, e.g. ``Unicycle().integrate(zeros(3), u, dt)``
            for the command u held over dt (the exact arc of (1.2)). Without it a doorpost
            that is neither detected nor followed is dropped; with it, it is predicted
            (:func:`predict_feature`).

        Returns
        -------
        The new tracker, and the features of its tracks (predicted ones marked ``predicted``).
        """
        g = (gray if gray.ndim == 2 else cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)).astype(np.float32)
        if segments is None:
            segments = detect_segments(g.astype(np.uint8))
        dets = detect_doorposts(g, segments, self.camera)
        used: set[int] = set()
        tracks: list[Track] = []
        for tr in self.tracks:
            foot = tr.foot_px(self.camera)
            dist = [np.hypot(*(d.foot - foot)) if k not in used else np.inf for k, d in enumerate(dets)]
            k = int(np.argmin(dist)) if dets else -1
            if k >= 0 and dist[k] <= self.gate:
                used.add(k)
                p = dets[k]
                tracks.append(Track(tr.ident, replace(p, feature=replace(p.feature, ident=tr.ident)),
                                    edge_polarity(g, p.foot, p.top), edge_polarity(g, p.boundary[0], p.boundary[1])))
                continue
            # the image lines of a predicted track are stale: only a detection takes it back
            follow = self._follow(g, tr) if tr.estimate is None else None
            if follow is not None and tr.coasted < self.max_coast:
                tracks.append(follow)
                continue
            predicted = self._predict(tr, motion) if motion is not None else None
            if predicted is not None:
                tracks.append(predicted)
        nid = self.next_ident
        for k, p in enumerate(dets):
            if k in used:
                continue
            tracks.append(Track(nid, replace(p, feature=replace(p.feature, ident=nid)),
                                edge_polarity(g, p.foot, p.top), edge_polarity(g, p.boundary[0], p.boundary[1])))
            nid += 1
        new = replace(self, tracks=nearest_apart(tracks, self.camera.mount, self.min_separation), next_ident=nid)
        return new, tuple(t.feature for t in new.tracks)

    def _predict(self, tr: Track, motion: Array) -> Track | None:
        """The track carried by odometry over ``motion``, or None once it has left the
        horizontal field of view or been predicted over more than ``max_predicted`` m (the
        chord of each increment: odometry drifts with the distance driven)."""
        inc = np.asarray(motion, dtype=float)
        travelled = tr.travelled + float(np.hypot(inc[0], inc[1]))
        if travelled > self.max_predicted:
            return None
        conf = tr.post.feature.confidence * self.predicted_confidence * (1.0 - travelled / self.max_predicted)
        f = predict_feature(tr.feature, self.camera.mount, inc, conf)
        return replace(tr, estimate=f, travelled=travelled) if f.valid else None

    def _follow(self, g: NDArray[np.float32], tr: Track) -> Track | None:
        """Moving edges on the visible parts of the post and of its boundary; the foot is the
        intersection of their lines, also once it has left the image (a doorpost passed at
        close range), so r still follows from (3.17)."""
        p = tr.post
        size = (g.shape[1], g.shape[0])
        post_in = clip_segment(p.foot, p.top, *size)
        bnd_in = clip_segment(p.boundary[0], p.boundary[1], *size)
        if post_in is None or bnd_in is None:
            return None
        post = moving_edges(g, *post_in, tr.post_polarity, search=self.search)
        bnd = moving_edges(g, *bnd_in, tr.boundary_polarity, search=self.search)
        if post is None or bnd is None:
            return None
        foot = _intersect(post[0], post[1], bnd[0], bnd[1])
        if foot is None:
            return None
        conf = p.feature.confidence * min(post[2], bnd[2])
        feat = feature_from_foot(foot, self.camera, tr.ident, conf)
        if not feat.valid:
            return None
        top = post[1] if post[1][1] < post[0][1] else post[0]
        far = bnd[0] if np.hypot(*(bnd[0] - foot)) > np.hypot(*(bnd[1] - foot)) else bnd[1]
        moved = Doorpost(foot, top, np.array([far, foot]), p.opening, feat, p.score)
        return replace(tr, post=moved, coasted=tr.coasted + 1)


def nearest_apart(tracks: list[Track] | tuple[Track, ...], mount: Mount, min_separation: float) -> tuple[Track, ...]:
    """The tracks whose feet (on the floor, F_r) are at least ``min_separation`` m from the
    foot of every nearer track (smaller r), in their original order.

    The posts of a doorway are a door's width apart; a foot closer than that to a nearer one
    is a corner of the same post's jamb, or the end of a line behind the post that the post
    hides (the threshold of the doorway seen past it, where the post's own edge meets it): not
    another doorpost. The nearer foot is the post, since the camera looks from the corridor.
    """
    kept: list[tuple[Track, Array]] = []
    for tr in sorted(tracks, key=lambda t: t.feature.r):
        foot = foot_in_robot(tr.feature, mount)
        if all(np.hypot(*(foot - k)) >= min_separation for _, k in kept):
            kept.append((tr, foot))
    ids = {id(t) for t, _ in kept}
    return tuple(t for t in tracks if id(t) in ids)


def clip_segment(p0: Array, p1: Array, width: int, height: int, margin: float = 3.0) -> tuple[Array, Array] | None:
    """The part of the segment p0-p1 inside the image shrunk by ``margin`` px (Liang-Barsky),
    or None when none of it is."""
    d = p1 - p0
    t0, t1 = 0.0, 1.0
    for k, lo, hi in ((0, margin, width - 1 - margin), (1, margin, height - 1 - margin)):
        if abs(d[k]) < 1e-12:
            if not lo <= p0[k] <= hi:
                return None
            continue
        a, b = (lo - p0[k]) / d[k], (hi - p0[k]) / d[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    if t1 - t0 <= 1e-9:
        return None
    return p0 + t0 * d, p0 + t1 * d


# -- depth variant (4.2.5) ---------------------------------------------------------------------
def fill_holes(depth: NDArray) -> NDArray[np.float32]:
    """Each hole pixel (0 or not finite) takes the depth of the nearest valid pixel; 0 when the
    image has none (4.2.5)."""
    d = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
    holes = d <= 0
    if not holes.any():
        return d
    if holes.all():
        return np.zeros_like(d)
    idx = ndimage.distance_transform_edt(holes, return_distances=False, return_indices=True)
    return d[idx[0], idx[1]]


def mean_shift_mode(values: Array, bandwidth: float = 0.05, iterations: int = 30) -> float:
    """The mode of 1-D ``values`` by mean shift with a Gaussian kernel, started at the median."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return float("nan")
    x = float(np.median(v))
    for _ in range(iterations):
        w = np.exp(-0.5 * ((v - x) / bandwidth) ** 2)
        nx = float((w * v).sum() / max(w.sum(), 1e-300))
        if abs(nx - x) < 1e-6:
            break
        x = nx
    return x


def doorposts_from_depth(
    depth: NDArray,
    camera: PinholeCamera,
    *,
    max_depth: float = 8.0,
    min_length: float = 60.0,
    min_jump: float = 0.15,
    band: int = 5,
    vertical_tol: float = np.deg2rad(3.0),
) -> list[DoorpostFeature]:
    """Doorposts of a depth image (z-depth in m, 0 for no return), the variant of 4.2.5.

    A vertical line of the processed depth image whose near side is at least ``min_jump`` m
    closer than its far side is a doorpost; r is the mean-shift depth over ``band`` px on the
    near side (per column, extrapolated to the line) divided by cos(phi_d), phi_d = arctan(x_P)
    (3.16) of the line's column.
    Returned nearest first, idents in that order.
    """
    d = fill_holes(depth)
    d = cv2.bilateralFilter(d, 5, 0.1, 3.0)
    img = np.clip(d / max_depth * 255.0, 0, 255).astype(np.uint8)
    seg = detect_segments(img, min_length=min_length)
    vertical, _ = classify(seg, vertical_tol=vertical_tol)
    out: list[tuple[float, float]] = []
    H, W = d.shape
    for x1, y1, x2, y2 in seg.endpoints[vertical]:
        u = 0.5 * (x1 + x2)
        v0, v1 = int(max(min(y1, y2), 0)), int(min(max(y1, y2), H - 1))
        ui = int(round(u))
        if ui - band - 2 < 0 or ui + band + 2 >= W:
            continue
        cols_l = np.arange(ui - band - 1, ui - 1)
        cols_r = np.arange(ui + 2, ui + band + 2)
        zl = np.array([mean_shift_mode(d[v0:v1, c]) for c in cols_l])
        zr = np.array([mean_shift_mode(d[v0:v1, c]) for c in cols_r])
        if not (np.all(np.isfinite(zl)) and np.all(np.isfinite(zr))) or abs(np.median(zl) - np.median(zr)) < min_jump:
            continue
        # the near side is a wall seen obliquely: its depth varies across the band, so the
        # per-column modes are extrapolated linearly to the line's column
        cols, zs = (cols_l, zl) if np.median(zl) < np.median(zr) else (cols_r, zr)
        z = float(np.polyval(np.polyfit(cols.astype(float), zs, 1), u))
        x_p = (u - camera.cx) / camera.fx
        phi = float(np.arctan(x_p))
        if any(abs(phi - p) < np.deg2rad(1.0) for p, _ in out):
            continue
        out.append((phi, float(z / np.cos(phi))))
    out.sort(key=lambda t: t[1])
    return [DoorpostFeature(phi_d=p, r=r, ident=i) for i, (p, r) in enumerate(out)]


def draw_doorposts(image: NDArray, posts: list[Doorpost] | tuple[Doorpost, ...]) -> NDArray:
    """A copy of ``image`` (BGR) with each doorpost's line (yellow), its boundary (purple) and
    its foot D (red), as in figure 3.14's doorpost views, and its (r, phi_d) label, placed
    clear of the other labels (:func:`place_labels`) with a leader line when moved off its
    foot."""
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    k = max(out.shape[1] / 640.0, 1.0)
    t = int(round(2 * k))
    font, scale, thick = cv2.FONT_HERSHEY_SIMPLEX, 0.45 * k, max(1, t // 2)
    pt = lambda q: (int(round(q[0])), int(round(q[1])))  # noqa: E731
    texts = [f"r={p.feature.r:.2f} phi={np.rad2deg(p.feature.phi_d):.1f}" for p in posts]
    boxes = [cv2.getTextSize(s, font, scale, thick) for s in texts]
    sizes = np.array([(w, h + b) for (w, h), b in boxes], dtype=float)
    anchors = np.array([p.foot for p in posts], dtype=float).reshape(-1, 2) + [6 * k, -6 * k]
    corners = place_labels(anchors, sizes, out.shape[1], out.shape[0], gap=2 * k)
    for p in posts:
        cv2.line(out, pt(p.foot), pt(p.top), (0, 220, 255), t, cv2.LINE_AA)
        cv2.line(out, pt(p.boundary[0]), pt(p.boundary[1]), (200, 0, 160), t, cv2.LINE_AA)
        cv2.circle(out, pt(p.foot), int(5 * k), (0, 0, 255), t, cv2.LINE_AA)
    for p, s, (w, h), (ax, ay), (x, y), ((_, th), _) in zip(posts, texts, sizes, anchors, corners, boxes):
        if np.hypot(x - ax, y - (ay - h)) > 1.0:
            cv2.line(out, pt(p.foot), pt((x, y + h / 2)), (0, 0, 255), max(1, t // 2), cv2.LINE_AA)
        cv2.putText(out, s, pt((x, y + th)), font, scale, (0, 0, 255), thick, cv2.LINE_AA)
    return out


def place_labels(anchors: Array, sizes: Array, width: int, height: int, gap: float = 2.0,
                 steps: int = 40) -> Array:
    """Top-left corners of labels of ``sizes`` (n x 2: width, height, px) that overlap neither
    each other nor the image border: each label, in turn, at its ``anchors`` (the bottom-left
    corner it is wanted at), else the nearest free place stepping up or down by its height
    plus ``gap`` (then on the left of the anchor), up to ``steps`` steps each way; where none
    is free, at the anchor."""
    placed: list[Array] = []
    out = np.zeros((len(anchors), 2))
    for i, ((ax, ay), (w, h)) in enumerate(zip(np.asarray(anchors, float), np.asarray(sizes, float))):
        tries = [(x0, ay - h + sign * n * (h + gap)) for n in range(steps + 1) for sign in (-1, 1)
                 for x0 in (ax, ax - w - 2 * gap)]
        free = [c for c in tries if _label_fits(np.array([c[0], c[1], c[0] + w, c[1] + h]), placed, width, height, gap)]
        x, y = free[0] if free else (ax, ay - h)
        out[i] = x, y
        placed.append(np.array([x, y, x + w, y + h]))
    return out


def _label_fits(box: Array, placed: list[Array], width: int, height: int, gap: float) -> bool:
    """Whether ``box`` (x0, y0, x1, y1) lies inside the image and ``gap`` px clear of every
    box in ``placed``."""
    if box[0] < 0 or box[1] < 0 or box[2] > width - 1 or box[3] > height - 1:
        return False
    return all(box[0] >= b[2] + gap or box[2] + gap <= b[0] or box[1] >= b[3] + gap or box[3] + gap <= b[1]
               for b in placed)


def associate(previous: tuple[DoorpostFeature, ...], current: list[DoorpostFeature], next_ident: int,
              gate: float = np.deg2rad(4.0)) -> tuple[tuple[DoorpostFeature, ...], int]:
    """Frame-to-frame identities for doorposts measured without image tracks (the depth
    variant): each current doorpost takes the identity of the nearest previous one in phi_d
    within ``gate`` (each previous identity used once), the others new identities. Returns the
    features with their identities and the next free identity."""
    out, used = [], set()
    for f in sorted(current, key=lambda f: f.r):
        cands = [p for p in previous if p.valid and p.ident not in used and abs(p.phi_d - f.phi_d) <= gate]
        if cands:
            ident = min(cands, key=lambda p: abs(p.phi_d - f.phi_d)).ident
        else:
            ident, next_ident = next_ident, next_ident + 1
        used.add(ident)
        out.append(replace(f, ident=ident))
    return tuple(out), next_ident
