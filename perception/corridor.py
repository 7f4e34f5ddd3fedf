"""Corridor features from line segments: wall/floor boundaries, theta_m (3.7), rho_m (3.6), x_f,
the corridor width of 4.1.5, a confidence and an explicit "not seen" (3.2.1).

Conventions are those of :mod:`qpctl.features.corridor`: normalised image coordinates
(x right, y down), lines in the normal form x cos(theta) + y sin(theta) = rho with theta in
(-pi/2, pi/2]. A floor line parallel to the corridor at lateral offset o from the camera has
tan(theta) = o / (h cos psi), so the left boundary (o > 0) has theta_l > 0 and runs down-left
from the vanishing point, the right one theta_r < 0 and runs down-right.

The boundary search follows 3.2.1: among the non-vertical segments below the horizon that
contribute to the vanishing point (they lie on a line through it), a boundary is a line
through the vanishing point that gathers many of them and on which the bottom extremities of
vertical lines stand, a vertical line counting only when its bottom end lies within a maximal
distance of the line (which removes false positives such as floor-tile seams far from the
walls) or, since a skirting, a plinth or a locker base lifts the feet of door frames above the
floor, in a narrow band above it. Of the strong lines so found, the floor's edge is the lowest
one (``boundary_lines``): every other wall line (handrail, window sill or frame, joint in the
wall, top of a plinth) lies above it. The chosen line's angle is then the total-least-squares
fit of its segments' end points, so an error on the vanishing point does not tilt it.

Width (4.1.5): W = h cos(psi) |tan(theta_l) - tan(theta_r)| with cos(psi) = 1 / sqrt(1 + x_f^2);
4.1.5 prints W ~ h (tan theta_l + tan theta_r), which measures theta_r with the opposite sign
and drops cos(psi) (exact only for x_f = 0). With a known width (the scenario's, as the
controller's ``CorridorAssist.width``) a boundary hidden by an occluder is recovered from the
other through this relation, at half the confidence.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.camera import PinholeCamera
from perception.lines import Segments, classify
from perception.vanishing import VanishingPoint, forward_vanishing_point
from qpctl.features.corridor import CorridorFeatures, corridor_width, theta_m_from_boundaries

Array = NDArray[np.float64]

# the boundary search of boundary_lines: feet count for a line up to a skirting or plinth of
# PLINTH / (1 + PLINTH) of the camera's height (15 %: 12 cm for the chair's 0.8 m camera), and
# a lower line is preferred when it scores at least PREFER_LOWER of its side's best. Both were
# chosen on the nine labelled YUD hallway photos (scripts/eval_yud.py --boundaries: 8 of 9 right
# for PLINTH 0.12-0.18 with PREFER_LOWER 0.55-0.65), the only labelled real images there are
PLINTH = 0.18
PREFER_LOWER = 0.6


@dataclass(frozen=True)
class Boundary:
    """A wall/floor boundary: normal-form angle ``theta`` (normalised coordinates), the total
    length ``support`` (px) of its segments, the number ``feet`` of vertical lines ending on it,
    and its visible span ``px`` (2 x 2, pixels) for overlays. ``inferred``: recovered from the
    other boundary and a known width, not seen. ``margin`` (0-1]: 1, or, when the boundary is
    a lower line preferred to a longer one on the feet of the verticals alone (a skirting's
    foot below its top, or a floor seam beside the wall: segments cannot tell them apart), its
    support over that line's; it scales the confidence."""

    theta: float
    support: float
    feet: int
    px: Array
    inferred: bool = False
    margin: float = 1.0


@dataclass(frozen=True)
class CorridorResult:
    """The corridor seen in one image; ``valid`` False is the explicit not-seen answer."""

    valid: bool
    vp: VanishingPoint
    x_f: float = 0.0
    y_f: float = 0.0
    theta_l: float = 0.0
    theta_r: float = 0.0
    theta_m: float = 0.0
    width: float = float("nan")
    confidence: float = 0.0
    left: Boundary | None = None
    right: Boundary | None = None

    @property
    def rho_m(self) -> float:
        """rho_m = x_f cos(theta_m) + y_f sin(theta_m), (3.6)."""
        return float(self.x_f * np.cos(self.theta_m) + self.y_f * np.sin(self.theta_m))

    def floor_lines(self) -> tuple[Array, ...]:
        """The wall/floor boundaries seen (not inferred) as (2, 2) pixel arrays, the vanishing
        point first: where door frames meet the floor (:func:`perception.doorposts.detect_doorposts`)."""
        if not self.valid:
            return ()
        return tuple(b.px for b in (self.left, self.right) if b is not None and not b.inferred)

    def features(self) -> CorridorFeatures:
        """The controller's :class:`CorridorFeatures` (not seen when invalid)."""
        if not self.valid:
            return CorridorFeatures.not_seen()
        return CorridorFeatures(x_f=self.x_f, theta_m=self.theta_m, y_f=self.y_f, confidence=self.confidence)

    @classmethod
    def not_seen(cls, vp: VanishingPoint | None = None) -> "CorridorResult":
        return cls(valid=False, vp=vp if vp is not None else VanishingPoint.not_seen())


def line_angle(direction: Array) -> float:
    """Normal-form angle theta in (-pi/2, pi/2] of a line with ``direction`` (dx, dy)."""
    dx, dy = float(direction[0]), float(direction[1])
    if dy < 0 or (dy == 0 and dx < 0):
        dx, dy = -dx, -dy
    return float(np.arctan2(-dx, dy)) if dy > 0 else float(np.pi / 2)


def _tls_direction(points: Array, weights: Array) -> Array:
    c = (points * weights[:, None]).sum(0) / weights.sum()
    q = points - c
    cov = (q * weights[:, None]).T @ q
    return np.linalg.eigh(cov)[1][:, -1]


def boundary_lines(
    segments: Segments,
    vertical: NDArray[np.bool_],
    vp: VanishingPoint,
    camera: PinholeCamera,
    *,
    tau: float = 2.0,
    max_foot_distance: float = 4.0,
    foot_weight: float = 40.0,
    min_support: float = 25.0,
    horizon_margin: float = 3.0,
    plinth: float = PLINTH,
    prefer_lower: float = PREFER_LOWER,
) -> tuple[Boundary | None, Boundary | None]:
    """The left and right wall/floor boundaries through the vanishing point ``vp`` (3.2.1).

    Every non-vertical segment below the horizon that lies on a line through the vanishing
    point proposes that line; its score is the length of the segments on it plus
    ``foot_weight`` per vertical line standing on it or on the wall just above it: a
    skirting, a plinth or a locker base lifts the feet of door frames and lockers above the
    floor's edge, so a foot counts for every line whose |tan(theta)| is within a factor
    1 + ``plinth`` below the foot's (a lift of up to plinth / (1 + plinth) of the camera's
    height). Lines sharing most of their segments are one line, kept at its best score.

    The floor's edge is the lowest of the strong lines (the one nearest the image's vertical
    through the vanishing point): for a line at height z on a wall at lateral offset o,
    tan(theta) = o / ((h - z) cos psi), so every wall line (a handrail, a window sill or
    frame, a joint, the top of a plinth) lies above the wall's foot, and the lines below it
    are floor lines, weaker than the wall's foot when the floor is plain (a seam of a tiled
    floor, a reflection on a polished one). A line lower than the side's best-scoring one is
    preferred when it scores at least ``prefer_lower`` of it and is as much a wall's foot:
    the best line's feet stand on it too (at least half of them: the bottom of a skirting
    whose top holds the feet), or it is longer. When the lower line is the shorter, segments
    alone cannot tell a skirting's bottom from a floor seam beside the wall: its ``margin``
    (its support over the best line's) lowers the confidence.

    Parameters
    ----------
    segments : Segments
        LSD segments in pixels of the (rectified) image.
    vertical : bool array
        Which segments are vertical (:func:`perception.lines.classify`).
    vp : VanishingPoint
        The corridor's vanishing point (finite, in front of the camera).
    tau : float
        A segment contributes to the vanishing point when both its end points lie within
        ``tau`` px of the line through the vanishing point and its midpoint.
    max_foot_distance : float
        The maximal distance (px) between a vertical line's bottom end and a boundary (on the
        floor side; on the wall side, this plus the plinth band).
    foot_weight : float
        Score of one vertical foot, in px of segment length.
    min_support : float
        Least total length (px) of segments for a boundary.
    horizon_margin : float
        Segments must lie this many px below the vanishing point's row (floor lines do).
    plinth : float
        Relative band of tan(theta) above a line in which vertical feet still count for it.
    prefer_lower : float
        Share of the side's best score a lower line needs to be preferred.

    Returns
    -------
    (left, right) : Boundary or None each
    """
    if not vp.valid or not np.all(np.isfinite(vp.px)) or len(segments) == 0:
        return None, None
    f = vp.px
    e = segments.endpoints
    p1, p2 = e[:, :2], e[:, 2:]
    mid = 0.5 * (p1 + p2)
    below = (np.minimum(p1[:, 1], p2[:, 1]) > f[1] + horizon_margin) & ~vertical
    ray = mid - f
    dist = np.hypot(*ray.T)
    u = ray / np.maximum(dist, 1e-9)[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    off = np.maximum(np.abs(np.einsum("ij,ij->i", p1 - f, n)), np.abs(np.einsum("ij,ij->i", p2 - f, n)))
    cand = np.flatnonzero(below & (off <= tau))
    lengths = segments.lengths
    vert = segments.endpoints[vertical]
    feet = np.where((vert[:, 3] > vert[:, 1])[:, None], vert[:, 2:], vert[:, :2]) if len(vert) else np.zeros((0, 2))
    out = []
    for side in (-1.0, 1.0):
        lines = _side_lines(cand[np.sign(u[cand, 0]) == side], p1, p2, u, n, f, lengths, feet, tau,
                            max_foot_distance, foot_weight, plinth)
        if not lines:
            out.append(None)
            continue
        best = max(lines, key=lambda ln: ln.score)
        # a lower line is the floor's edge below the best when it scores nearly as well and is
        # as much a wall's foot: the feet stand on it too (a skirting's bottom) or it is longer
        eligible = [ln for ln in lines if ln.support >= min_support and (ln is best or (
            ln.score >= prefer_lower * best.score and (ln.feet >= 0.5 * best.feet or ln.support >= best.support)))]
        if not eligible:
            out.append(None)
            continue
        chosen = min(eligible, key=lambda ln: ln.slope)
        b = _fit(segments, chosen.members, chosen.feet, f, camera)
        out.append(replace(b, margin=min(1.0, chosen.support / best.support)))
    return out[0], out[1]


@dataclass(frozen=True)
class _Line:
    """A candidate boundary: its segments, their length, the feet counted for it, its score
    and |tan| of its angle at the vanishing point (px; smaller is lower)."""

    members: NDArray[np.int64]
    support: float
    feet: int
    score: float
    slope: float


def _side_lines(
    idx: NDArray[np.int64],
    p1: Array,
    p2: Array,
    u: Array,
    n: Array,
    f: Array,
    lengths: Array,
    feet: Array,
    tau: float,
    max_foot_distance: float,
    foot_weight: float,
    plinth: float,
) -> list[_Line]:
    """The distinct candidate lines of one side, each at its best-scoring member set."""
    cands = []
    for i in idx:
        # every candidate proposes the line through the VP and its midpoint
        ni = n[i]
        d_seg = np.maximum(np.abs((p1[idx] - f) @ ni), np.abs((p2[idx] - f) @ ni))
        members = idx[d_seg <= tau]
        support = float(lengths[members].sum())
        slope = abs(u[i, 0]) / max(abs(u[i, 1]), 1e-12)
        nf = 0
        if len(feet):
            wall = ni if ni[1] < 0 else -ni  # the normal towards the horizon: the wall's side
            s = (feet - f) @ wall
            along = (feet - f) @ u[i]
            # the plinth band: from the line up to the line whose tan is (1 + plinth) times its own
            band = np.tan(np.arctan(slope * (1.0 + plinth)) - np.arctan(slope))
            nf = int(np.sum((s >= -max_foot_distance) & (s <= max_foot_distance + band * along) & (along > 0)))
        cands.append((members, support, nf, slope))
    lines: list[_Line] = []
    taken = np.zeros(len(lengths), dtype=bool)
    scores = np.array([c[1] + foot_weight * c[2] for c in cands])
    for k in np.argsort(-scores, kind="stable"):
        members, support, nf, slope = cands[k]
        # a line sharing most of its length with a stronger one is that line
        if lengths[members[taken[members]]].sum() > 0.5 * support:
            continue
        taken[members] = True
        lines.append(_Line(members, support, nf, float(scores[k]), slope))
    return lines


def _fit(segments: Segments, members: NDArray[np.int64], nf: int, f: Array, camera: PinholeCamera) -> Boundary:
    e = segments.endpoints[members]
    pts_px = e.reshape(-1, 2)
    pts = camera.normalised(pts_px)
    w = np.repeat(segments.lengths[members], 2)
    span = float(np.ptp((pts_px - f) @ _tls_direction(pts_px, w)))
    if span >= 40.0:
        d = _tls_direction(pts, w)
    else:
        # too short to fix its own direction: constrained through the vanishing point
        fn = camera.normalised(f)
        q = pts - fn
        d = np.linalg.eigh((q * w[:, None]).T @ q)[1][:, -1]
    along = (pts_px - f) @ (pts_px.mean(0) - f) / max(np.linalg.norm(pts_px.mean(0) - f), 1e-9)
    far = pts_px[np.argmax(along)]
    return Boundary(theta=line_angle(d), support=float(segments.lengths[members].sum()), feet=nf,
                    px=np.array([f, far]))


def corridor_from_boundaries(
    vp: VanishingPoint,
    left: Boundary | None,
    right: Boundary | None,
    h: float,
    width: float | None = None,
    support_scale: float = 150.0,
) -> CorridorResult:
    """x_f, theta_m (3.7), rho_m (3.6), the width and a confidence from a vanishing point and
    the boundaries; not seen without a vanishing point or without both boundaries (one is
    enough when ``width`` is known). The confidence is the vanishing point's support share
    blended with the boundaries' support (their harmonic mean: the weaker one bounds it),
    times their ``margin`` (a doubtful choice between a skirting's foot and a floor seam),
    halved for an inferred boundary."""
    if not vp.valid or not np.all(np.isfinite(vp.xy)):
        return CorridorResult.not_seen(vp)
    x_f, y_f = (float(v) for v in vp.xy)
    k = h / np.sqrt(1.0 + x_f**2)  # h cos(psi)
    if left is not None and right is not None and not (left.theta > 0 > right.theta):
        # both on one side of the camera: not the two walls of a corridor it stands in
        left, right = (left, None) if left.support >= right.support else (None, right)
    if (left is None or right is None) and (width is None or (left is None and right is None)):
        return CorridorResult.not_seen(vp)
    if left is None:
        left = Boundary(float(np.arctan(np.tan(right.theta) + width / k)), 0.0, 0, right.px, inferred=True)
    if right is None:
        right = Boundary(float(np.arctan(np.tan(left.theta) - width / k)), 0.0, 0, left.px, inferred=True)
    theta_m = theta_m_from_boundaries(left.theta, right.theta)
    seen = [b for b in (left, right) if not b.inferred]
    # the weaker boundary bounds the confidence: the harmonic mean of the two supports (a
    # short line on one side is a doubtful choice there, whatever the other side shows); an
    # inferred boundary counts as none (half the seen one's support, then half the confidence)
    if len(seen) == 2:
        sup = 2.0 * left.support * right.support / max(left.support + right.support, 1e-9)
    else:
        sup = 0.5 * seen[0].support
    conf = float(np.clip(vp.confidence, 0, 1) ** 0.25 * sup / (sup + support_scale)) * (len(seen) / 2.0)
    conf *= float(np.prod([b.margin for b in seen]))
    return CorridorResult(
        valid=True, vp=vp, x_f=x_f, y_f=y_f, theta_l=left.theta, theta_r=right.theta, theta_m=theta_m,
        width=corridor_width(left.theta, right.theta, h, x_f), confidence=conf, left=left, right=right,
    )


def corridor_vanishing_point(segments: Segments, camera: PinholeCamera, **kw) -> VanishingPoint:
    """The forward vanishing point of :func:`perception.vanishing.forward_vanishing_point`;
    when the voting finds none (a plain corridor may show little more than its two
    wall/floor boundaries), the same search accepting two supporting lines, the least a
    corridor offers. A spurious two-line point does not survive :func:`boundary_lines`,
    which needs a boundary on each side of it (or one and a known width)."""
    vp = forward_vanishing_point(segments, camera, **kw)
    if vp.valid:
        return vp
    return forward_vanishing_point(segments, camera, **{**kw, "min_support": 2})


def extract_corridor(
    segments: Segments,
    camera: PinholeCamera,
    *,
    vp: VanishingPoint | None = None,
    width: float | None = None,
    vertical_tol: float = np.deg2rad(5.0),
    **kw,
) -> CorridorResult:
    """The whole corridor pipeline on one image's segments: verticals (3.2.1), the forward
    vanishing point (:func:`corridor_vanishing_point`, unless ``vp`` is given, e.g. filtered
    by (3.8)), the boundaries and the
    features. ``kw`` go to :func:`boundary_lines`."""
    vertical, _ = classify(segments, vertical_tol=vertical_tol)
    if vp is None:
        vp = corridor_vanishing_point(segments, camera)
    left, right = boundary_lines(segments, vertical, vp, camera, **kw)
    return corridor_from_boundaries(vp, left, right, camera.mount.h, width)


def _ray_to_border(camera: PinholeCamera, start_px: Array, direction: Array) -> Array:
    """The image-border point reached from ``start_px`` along ``direction`` (pixels)."""
    d = direction / max(np.linalg.norm(direction), 1e-12)
    ts = []
    for k, size in ((0, camera.width - 1), (1, camera.height - 1)):
        if abs(d[k]) > 1e-12:
            ts += [(0 - start_px[k]) / d[k], (size - start_px[k]) / d[k]]
    t = min([t for t in ts if t > 0], default=0.0)
    return start_px + t * d


def draw_corridor(image: NDArray, result: CorridorResult, camera: PinholeCamera) -> NDArray:
    """A copy of ``image`` (BGR) drawn as figures 3.4 and 3.14: the vanishing point (red
    cross), the median line (red), the wall/floor boundaries (purple; dashed when inferred
    from the width), the desired vanishing point x_f* = 0 (green) and the feature values."""
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    pt = lambda q: (int(round(q[0])), int(round(q[1])))  # noqa: E731
    k = max(out.shape[1] / 640.0, 1.0)  # line widths and text grow with the image
    t = int(round(2 * k))
    centre = np.array([camera.cx, camera.cy])
    cv2.drawMarker(out, pt(centre), (0, 200, 0), cv2.MARKER_CROSS, int(18 * k), t, cv2.LINE_AA)
    if not result.valid:
        cv2.putText(out, "corridor not seen", (10, int(24 * k)), cv2.FONT_HERSHEY_SIMPLEX, 0.6 * k, (0, 0, 255), t, cv2.LINE_AA)
        if result.vp.valid and np.all(np.isfinite(result.vp.px)):
            cv2.drawMarker(out, pt(result.vp.px), (0, 0, 255), cv2.MARKER_CROSS, int(24 * k), t, cv2.LINE_AA)
        return out
    f = result.vp.px
    for theta, b, colour in ((result.theta_l, result.left, (200, 0, 160)), (result.theta_r, result.right, (200, 0, 160)),
                             (result.theta_m, None, (0, 0, 255))):
        # line direction in normalised coordinates (-sin theta, cos theta), pointing down
        xy = camera.normalised(f) + 0.1 * np.array([-np.sin(theta), np.cos(theta)])
        end = _ray_to_border(camera, f, camera.pixel(xy, distort=False) - f)
        if b is not None and b.inferred:
            for s in np.linspace(0, 1, 16)[::2]:
                cv2.line(out, pt(f + s * (end - f)), pt(f + (s + 1 / 16) * (end - f)), colour, t, cv2.LINE_AA)
        else:
            cv2.line(out, pt(f), pt(end), colour, t, cv2.LINE_AA)
    cv2.drawMarker(out, pt(f), (0, 0, 255), cv2.MARKER_CROSS, int(24 * k), t, cv2.LINE_AA)
    text = f"x_f={result.x_f:+.3f} theta_m={np.rad2deg(result.theta_m):+.1f}deg W={result.width:.2f}m c={result.confidence:.2f}"
    cv2.putText(out, text, (10, int(24 * k)), cv2.FONT_HERSHEY_SIMPLEX, 0.55 * k, (0, 0, 255), t, cv2.LINE_AA)
    return out
