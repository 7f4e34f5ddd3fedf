"""A synthetic camera: ray-cast images of the true-geometry corridor with exact ground truth.

The scene is the corridor of :mod:`sim.world` (along +x, centred on y = 0, walls at
y = +-width/2, floor z = 0) closed by a ceiling, with each door a gap in its wall: a trimmed
frame on the wall plane, jambs and a lintel through the wall's thickness, and a dim room
behind. The camera sits where the true :class:`qpctl.frames.Mount` puts it (3.1): optical
centre at height ``h`` above the floor, optical axis horizontal along the sensor heading psi,
so the ground truth is exactly what :func:`sim.sensors.corridor_features`,
:func:`sim.sensors.boundary_angles` and :func:`sim.sensors.doorpost_feature` compute from the
same pose (the features of (3.6)-(3.7) and (3.15)).

Every surface is an axis-aligned rectangle; each pixel's ray is intersected with all of them at
once (numpy), the nearest hit is shaded from its world coordinates (procedural textures,
lighting that falls off down the corridor, per-frame gain, a skirting board along the walls'
foot: none, dark or light, 5-15 cm, ending at the door frames), then a person-shaped occluder,
optical blur and sensor noise are applied. The ground truth stays the wall/floor line and the
doorposts' floor contact: a board's top is an edge the perception must not take for them. The
depth image holds the z-depth along the optical axis (a Kinect's convention, 4.2.5) with
missing pixels (0) at depth edges and grazing angles.
Randomness only through the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.camera import PinholeCamera
from qpctl.features import CorridorFeatures, DoorpostFeature
from qpctl.frames import Mount

from .sensors import boundary_angles, camera_coordinates, corridor_features, doorpost_feature
from .world import Door, World

Array = NDArray[np.float64]

# materials (indices into Appearance.albedo)
FLOOR, CEILING, WALL_L, WALL_R, TRIM, JAMB, ROOM, END, LAMP, SKIRT = range(10)
N_MAT = 10

# the skirting boards of sample_appearance: none, darker than the wall, or light
SKIRTINGS = ("none", "dark", "light")
SKIRTING_HEIGHT = (0.05, 0.15)  # range of a board's height [m]


def render_camera(mount: Mount, width: int = 640, height: int = 480) -> PinholeCamera:
    """The ideal (distortion-free, rectified as in 3.4.1) camera of ``mount`` at ``width`` x
    ``height`` pixels: square pixels, principal point at the centre, and fx chosen so that the
    horizontal field of view is the mount's ``fov`` (the fov that the ground truth of
    :mod:`sim.sensors` uses to decide what is seen)."""
    fx = (width / 2.0) / np.tan(mount.fov / 2.0)
    return PinholeCamera(width=width, height=height, fx=fx, fy=fx, cx=(width - 1) / 2.0,
                         cy=(height - 1) / 2.0, mount=mount)


@dataclass(frozen=True)
class Scene:
    """The corridor geometry: ``doors`` are :class:`sim.world.Door` (gaps in the walls)."""

    width: float
    length: float
    doors: tuple[Door, ...] = ()
    ceiling: float = 2.5
    door_height: float = 2.05
    trim: float = 0.07  # frame moulding around a door, on the wall plane [m]
    wall_thickness: float = 0.15
    room_depth: float = 3.0
    start: float = -3.0  # the corridor's closed rear end [m]

    @classmethod
    def from_world(cls, world: World, **kw) -> "Scene":
        return cls(width=world.width, length=world.length, doors=world.doors, **kw)

    def doorposts(self) -> Array:
        return np.concatenate([d.posts for d in self.doors]) if self.doors else np.zeros((0, 2))

    @cached_property
    def rectangles(self) -> Array:
        """(n, 7) rectangles: axis (0: x, 1: y, 2: z = const), value, bounds (lo, hi) on the
        two other axes in increasing axis order, material."""
        W, H, t = self.width / 2.0, self.ceiling, self.wall_thickness
        x0, x1 = self.start, self.length
        rects = [
            (2, 0.0, x0, x1, -W, W, FLOOR),
            (2, H, x0, x1, -W, W, CEILING),
            (0, x0, -W, W, 0.0, H, END),
            (0, x1, -W, W, 0.0, H, END),
        ]
        for side, y, mat in ((1, W, WALL_L), (-1, -W, WALL_R)):
            gaps = sorted((d.at - d.width / 2, d.at + d.width / 2) for d in self.doors if np.sign(d.wall_y) == side)
            xa = x0
            for a, b in gaps:
                if a > xa:
                    rects += [(1, y, xa, a, 0.0, H, mat), (1, y + side * t, xa, a, 0.0, H, ROOM)]
                rects += [(1, y, a, b, self.door_height, H, mat)]
                xa = max(xa, b)
            if x1 > xa:
                rects += [(1, y, xa, x1, 0.0, H, mat), (1, y + side * t, xa, x1, 0.0, H, ROOM)]
        for d in self.doors:
            a, b = d.at - d.width / 2, d.at + d.width / 2
            y0, y1 = sorted((d.wall_y, d.wall_y + np.sign(d.wall_y) * t))
            r0, r1 = sorted((d.wall_y + np.sign(d.wall_y) * t, d.wall_y + np.sign(d.wall_y) * (t + self.room_depth)))
            back = r1 if d.wall_y > 0 else r0
            span = max(d.width, 1.0) + 1.5
            rects += [
                (0, a, y0, y1, 0.0, self.door_height, JAMB),
                (0, b, y0, y1, 0.0, self.door_height, JAMB),
                (2, self.door_height, a, b, y0, y1, JAMB),
                (2, 0.0, a, b, y0, y1, FLOOR),
                (2, 0.0, d.at - span, d.at + span, r0, r1, ROOM),
                (2, H, d.at - span, d.at + span, r0, r1, ROOM),
                (1, back, d.at - span, d.at + span, 0.0, H, ROOM),
                (0, d.at - span, r0, r1, 0.0, H, ROOM),
                (0, d.at + span, r0, r1, 0.0, H, ROOM),
            ]
        return np.array(rects, dtype=float)


@dataclass(frozen=True)
class Appearance:
    """Textures, lighting and sensor of one frame (see :func:`sample_appearance`)."""

    albedo: Array  # (N_MAT, 3) BGR in [0, 1]
    floor_tile: float  # tile size [m]
    floor_contrast: float  # brightness step between neighbouring tiles
    wall_noise: float  # amplitude of the low-frequency wall texture
    seam_spacing: float  # wall panel seams (vertical lines) every this many metres, 0: none
    lamp_spacing: float  # ceiling lamps every this many metres
    gain: float  # global exposure
    falloff: float  # distance [m] at which the lighting has dropped to half way to ambient
    ambient: float  # share of the lighting that does not fall off
    pool: float  # amplitude of the light pools under the lamps
    noise: float  # sensor noise standard deviation [grey levels]
    blur: float  # optical blur sigma [px], 0: none
    skirting: float = 0.0  # height [m] of the skirting board along the foot of the walls, 0: none


def sample_appearance(rng: np.random.Generator, skirting: str = "none") -> Appearance:
    """A random appearance: wall, floor and frame colours, textures, exposure and noise, and a
    skirting board of kind ``skirting`` (:data:`SKIRTINGS`; its height and colour drawn after
    everything else, so that "none" draws exactly what it drew before boards existed)."""
    if skirting not in SKIRTINGS:
        raise ValueError(f"skirting must be one of {', '.join(SKIRTINGS)}, not {skirting!r}")
    wall = rng.uniform(0.45, 0.9) * np.clip(1 + rng.normal(0, 0.12, 3), 0.6, 1.3)
    floor = rng.uniform(0.15, 0.55) * np.clip(1 + rng.normal(0, 0.2, 3), 0.5, 1.5)
    if abs(floor.mean() - wall.mean()) < 0.2:  # corridors are built with a visible floor/wall edge
        floor = floor * (0.5 if wall.mean() > 0.5 else 1.8)
    trim = rng.choice([rng.uniform(0.08, 0.3), rng.uniform(0.85, 1.0)]) * np.clip(1 + rng.normal(0, 0.2, 3), 0.5, 1.4)
    room = rng.uniform(0.1, 0.35) * np.clip(1 + rng.normal(0, 0.2, 3), 0.5, 1.5)
    if abs(trim.mean() - room.mean()) < 0.15:
        # a frame that cannot be told from the doorway behind it has no visible doorpost
        trim = trim + 0.3
    albedo = np.zeros((N_MAT, 3))
    albedo[FLOOR] = floor
    albedo[CEILING] = rng.uniform(0.7, 0.95)
    albedo[WALL_L] = wall * rng.uniform(0.9, 1.1)
    albedo[WALL_R] = wall * rng.uniform(0.9, 1.1)
    albedo[TRIM] = trim
    albedo[JAMB] = trim * 0.6
    albedo[ROOM] = room
    albedo[END] = wall * rng.uniform(0.6, 0.9)
    albedo[LAMP] = 1.4
    ap = Appearance(
        albedo=np.clip(albedo, 0.02, 1.5),
        floor_tile=float(rng.uniform(0.3, 0.6)),
        floor_contrast=float(rng.uniform(0.0, 0.12)),
        wall_noise=float(rng.uniform(0.0, 0.12)),
        seam_spacing=float(rng.choice([0.0, rng.uniform(1.2, 3.0)])),
        lamp_spacing=float(rng.uniform(2.5, 5.0)),
        gain=float(rng.uniform(0.55, 1.25)),
        falloff=float(rng.uniform(6.0, 25.0)),
        ambient=float(rng.uniform(0.25, 0.6)),
        pool=float(rng.uniform(0.0, 0.25)),
        noise=float(rng.uniform(1.0, 6.0)),
        blur=float(rng.uniform(0.0, 0.9)),
    )
    if skirting == "none":
        return ap
    height = float(rng.uniform(*SKIRTING_HEIGHT))
    albedo = ap.albedo.copy()
    albedo[SKIRT] = np.clip(_skirting_albedo(skirting, float(albedo[FLOOR].mean()), rng), 0.02, 1.5)
    return replace(ap, albedo=albedo, skirting=height)


def _skirting_albedo(kind: str, floor: float, rng: np.random.Generator) -> Array:
    """A board darker than the wall (painted wood, vinyl) or a light one (white paint), its
    mean at least 0.15 from the floor's: as for the wall, a corridor's floor edge is built to be
    seen (a board matching the floor would leave its top as the only edge, which no image of
    that corridor could place lower)."""
    b = rng.uniform(0.05, 0.3) if kind == "dark" else rng.uniform(0.85, 1.1)
    if abs(b - floor) < 0.15:
        b = floor - 0.15 if kind == "dark" and floor >= 0.19 else floor + 0.15
    tint = np.clip(1 + rng.normal(0, 0.1, 3), 0.7, 1.3)
    return b * tint / tint.mean()


@dataclass(frozen=True)
class Occluder:
    """A person-shaped blob in the image: ``centre_u`` its column, ``scale`` its height as a
    share of the image height (feet at the bottom edge), ``depth`` its z-depth [m]."""

    centre_u: float
    scale: float
    depth: float
    bgr: tuple[float, float, float]


def person_mask(width: int, height: int, occ: Occluder) -> NDArray[np.bool_]:
    """Head (disc), torso (ellipse) and legs (two bars) standing on the bottom edge."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    s = occ.scale * height
    top = height - s
    du = u - occ.centre_u
    head = (du / (0.09 * s)) ** 2 + ((v - top - 0.1 * s) / (0.1 * s)) ** 2 <= 1
    torso = (du / (0.2 * s)) ** 2 + ((v - top - 0.42 * s) / (0.24 * s)) ** 2 <= 1
    legs = (v >= top + 0.55 * s) & (((np.abs(du + 0.08 * s)) <= 0.07 * s) | (np.abs(du - 0.08 * s) <= 0.07 * s))
    return head | torso | legs


def occluder_for_fraction(width: int, height: int, fraction: float, rng: np.random.Generator,
                          depth: float | None = None) -> Occluder:
    """An occluder hiding ``fraction`` of the lower two thirds of the view (bisection on the
    scale), at a random column and colour."""
    centre = float(rng.uniform(0.2, 0.8) * width)
    bgr = tuple(float(c) for c in rng.uniform(0.05, 0.8) * np.clip(1 + rng.normal(0, 0.3, 3), 0.3, 1.7))
    d = float(depth if depth is not None else rng.uniform(0.8, 2.0))
    lo, hi = 0.05, 3.0
    # the bisection runs on a quarter-resolution mask: the area share is scale-free
    w4, h4 = max(width // 4, 1), max(height // 4, 1)
    for _ in range(14):
        mid = (lo + hi) / 2
        m = person_mask(w4, h4, Occluder(centre / 4, mid, d, bgr))
        if m[h4 // 3:].mean() < fraction:
            lo = mid
        else:
            hi = mid
    return Occluder(centre, hi, d, bgr)


@dataclass(frozen=True)
class Frame:
    """One rendered frame and its exact ground truth.

    ``doorposts`` holds the exact (phi_d, r) of every doorpost of the scene (``ident`` is its
    index in :meth:`Scene.doorposts`); ``post_px`` their foot pixels (NaN behind the camera);
    ``post_in_view`` whether the foot is inside the image and not behind the occluder.
    """

    image: NDArray[np.uint8]
    depth: NDArray[np.float32]
    camera: PinholeCamera
    pose: Array
    corridor: CorridorFeatures
    theta_l: float
    theta_r: float
    width: float
    doorposts: tuple[DoorpostFeature, ...]
    post_px: Array
    post_in_view: NDArray[np.bool_]
    occluded: NDArray[np.bool_] | None = None


@dataclass(frozen=True)
class CorridorRenderer:
    """Renders :class:`Scene` through ``camera`` (its ``mount`` is the true mount)."""

    camera: PinholeCamera
    scene: Scene
    rays_cam: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = self.camera
        u, v = np.meshgrid(np.arange(c.width, dtype=np.float32), np.arange(c.height, dtype=np.float32))
        xy = np.stack([(u - c.cx) / c.fx, (v - c.cy) / c.fy], axis=-1)
        if c.has_distortion:
            xy = c.normalised(np.stack([u, v], axis=-1).astype(np.float64)).astype(np.float32)
        object.__setattr__(self, "rays_cam", xy)

    def cast(self, pose: ArrayLike) -> tuple[Array, Array, NDArray[np.int8]]:
        """Nearest hit of every pixel's ray: world points (H, W, 3), z-depth (H, W), material.

        Each rectangle is only tested on the pixels of its projected bounding box (all of
        them when it reaches behind the camera), which keeps a frame at a few tens of ms.
        """
        mount = self.camera.mount
        cx, cy, psi = mount.world_pose(np.asarray(pose, dtype=float))
        c, s = np.float32(np.cos(psi)), np.float32(np.sin(psi))
        x, y = self.rays_cam[..., 0], self.rays_cam[..., 1]
        # camera x (right) = (sin psi, -cos psi, 0), y (down) = (0, 0, -1), z = (cos psi, sin psi, 0)
        d = (x * s + c, -x * c + s, -y)
        o = (np.float32(cx), np.float32(cy), np.float32(mount.h))
        best = np.full(x.shape, np.inf, dtype=np.float32)
        mat = np.full(x.shape, -1, dtype=np.int8)
        with np.errstate(divide="ignore", invalid="ignore"):
            for rect in self.scene.rectangles:
                win = self._window(rect, (cx, cy, mount.h), float(c), float(s))
                if win is None:
                    continue
                a = int(rect[0])
                b1, b2 = [k for k in range(3) if k != a]
                t = (np.float32(rect[1]) - o[a]) / d[a][win]
                p1 = o[b1] + t * d[b1][win]
                p2 = o[b2] + t * d[b2][win]
                bw = best[win]
                hit = (t > 1e-4) & (t < bw) & (p1 >= rect[2]) & (p1 <= rect[3]) & (p2 >= rect[4]) & (p2 <= rect[5])
                bw[hit] = t[hit]
                mat[win][hit] = int(rect[6])
        best = np.where(np.isfinite(best), best, np.float32(1e3))
        pts = np.stack([o[k] + best * d[k] for k in range(3)], axis=-1)
        return pts, best, mat

    def _window(self, rect: Array, origin, c: float, s: float):
        """Pixel window (row slice, column slice) that can see ``rect``; None if none can."""
        a = int(rect[0])
        b1, b2 = [k for k in range(3) if k != a]
        corners = np.zeros((4, 3))
        corners[:, a] = rect[1]
        corners[:, b1] = [rect[2], rect[3], rect[2], rect[3]]
        corners[:, b2] = [rect[4], rect[4], rect[5], rect[5]]
        rel = corners - np.asarray(origin)
        zc = rel[:, 0] * c + rel[:, 1] * s
        if np.all(zc <= 1e-6):
            return None
        cam = self.camera
        if np.any(zc <= 1e-6) or cam.has_distortion:
            return (slice(None), slice(None))
        xc = rel[:, 0] * s - rel[:, 1] * c
        yc = -rel[:, 2]
        u, v = cam.fx * xc / zc + cam.cx, cam.fy * yc / zc + cam.cy
        u0, u1 = int(max(np.floor(u.min()) - 1, 0)), int(min(np.ceil(u.max()) + 2, cam.width))
        v0, v1 = int(max(np.floor(v.min()) - 1, 0)), int(min(np.ceil(v.max()) + 2, cam.height))
        if u0 >= u1 or v0 >= v1:
            return None
        return (slice(v0, v1), slice(u0, u1))

    def render(self, pose: ArrayLike, appearance: Appearance, rng: np.random.Generator,
               occluder: Occluder | None = None) -> Frame:
        """Render the view from robot pose ``pose`` = (x, y, theta) with its ground truth."""
        pose = np.asarray(pose, dtype=float)
        pts, depth, mat = self.cast(pose)
        img = self._shade(pts, depth, mat, appearance, rng, self.camera.mount.world_pose(pose))
        occ_mask = None
        depth_img = _depth_sensor(depth, mat, rng)
        if occluder is not None:
            occ_mask = person_mask(self.camera.width, self.camera.height, occluder)
            tex = 1 + 0.15 * rng.standard_normal(occ_mask.shape).astype(np.float32)
            tex = cv2.GaussianBlur(tex, (0, 0), 3.0)
            img = np.where(occ_mask[..., None], np.asarray(occluder.bgr, np.float32) * tex[..., None], img)
            depth_img = np.where(occ_mask & (depth_img > 0), np.minimum(depth_img, occluder.depth), depth_img)
        if appearance.blur > 0:
            img = cv2.GaussianBlur(img, (0, 0), appearance.blur)
        img = img * 255.0 + rng.normal(0.0, appearance.noise, img.shape).astype(np.float32)
        image = np.clip(img, 0, 255).astype(np.uint8)
        return self._truth(pose, image, depth_img.astype(np.float32), occ_mask)

    def _shade(self, pts: Array, depth: Array, mat: NDArray[np.int8], ap: Appearance,
               rng: np.random.Generator, cam_pose: Array) -> Array:
        X, Y, Z = pts[..., 0], pts[..., 1], pts[..., 2]
        scene = self.scene
        mat = mat.copy()
        W = scene.width / 2
        wall = (mat == WALL_L) | (mat == WALL_R)
        # door frame moulding on the wall plane around each gap
        for d in scene.doors:
            a, b = d.at - d.width / 2, d.at + d.width / 2
            on = wall & (np.sign(Y) == np.sign(d.wall_y))
            around = on & (X >= a - scene.trim) & (X <= b + scene.trim) & (Z <= scene.door_height + scene.trim)
            mat[around] = TRIM
        if ap.skirting > 0:
            # painted on the wall plane, ending at the door frames' moulding (which reaches the
            # floor); a real board stands 1-2 cm proud of the wall, which changes tan(theta) of
            # its top by 1-2 cm over the wall's lateral offset (~1-2 %), against h / (h - hs)
            # (~6-23 %) for its height
            board = np.isin(mat, (WALL_L, WALL_R, END)) & (Z <= ap.skirting)
            mat[board] = SKIRT
        ceil = mat == CEILING
        lamp = ceil & (np.mod(X, ap.lamp_spacing) < 0.6) & (np.abs(Y) < 0.3)
        mat[lamp] = LAMP
        wall = (mat == WALL_L) | (mat == WALL_R)
        base = ap.albedo[np.clip(mat, 0, N_MAT - 1)].astype(np.float32)
        tex = np.ones(depth.shape, dtype=np.float32)
        floor = mat == FLOOR
        if ap.floor_contrast > 0:
            ij = np.floor(X[floor] / ap.floor_tile).astype(np.int64) * 7919 + np.floor(Y[floor] / ap.floor_tile).astype(np.int64) * 104729
            tex[floor] = 1 + ap.floor_contrast * (np.mod(ij, 7) / 3.0 - 1.0)
        if ap.wall_noise > 0:
            grid = rng.standard_normal((16, 64)).astype(np.float32)
            along = np.where(wall, X, 0.0) * 2.0
            up = np.where(wall, Z, 0.0) * 3.0
            noise = cv2.remap(grid, np.mod(along, 63).astype(np.float32), np.clip(up, 0, 15).astype(np.float32), cv2.INTER_LINEAR)
            tex = np.where(wall, 1 + ap.wall_noise * noise, tex)
        if ap.seam_spacing > 0:
            seam = wall & (np.mod(X, ap.seam_spacing) < 0.015)
            tex[seam] *= 0.7
        dist = np.hypot(X - cam_pose[0], Y - cam_pose[1])
        light = ap.gain * (ap.ambient + (1 - ap.ambient) / (1 + (dist / ap.falloff) ** 2))
        light = light * (1 + ap.pool * np.cos(2 * np.pi * X / ap.lamp_spacing) * np.exp(-(Y / W) ** 2))
        light = np.where(mat == LAMP, ap.gain * 1.2, light).astype(np.float32)
        return np.clip(base * (tex * light)[..., None], 0, 1.2)

    def _truth(self, pose: Array, image, depth, occ_mask) -> Frame:
        mount, cam, scene = self.camera.mount, self.camera, self.scene
        f = corridor_features(pose, mount, scene.width)
        tl, tr = boundary_angles(pose, mount, scene.width)
        posts = scene.doorposts()
        feats, px, inview = [], np.full((len(posts), 2), np.nan), np.zeros(len(posts), bool)
        for i, p in enumerate(posts):
            feats.append(doorpost_feature(pose, mount, p, ident=i))
            xd, hd, zd = camera_coordinates(pose, mount, p)
            if zd > 1e-6:
                px[i] = cam.pixel(np.array([xd / zd, hd / zd]), distort=True)
                u, v = px[i]
                inview[i] = bool(feats[-1].valid and 0 <= u <= cam.width - 1 and 0 <= v <= cam.height - 1)
                if inview[i] and occ_mask is not None:
                    inview[i] = not bool(occ_mask[int(round(v)), int(round(u))])
        return Frame(image=image, depth=depth, camera=cam, pose=pose, corridor=f, theta_l=tl, theta_r=tr,
                     width=scene.width, doorposts=tuple(feats), post_px=px, post_in_view=inview, occluded=occ_mask)


def _depth_sensor(depth: Array, mat: NDArray[np.int8], rng: np.random.Generator) -> Array:
    """A Kinect-like depth image: z-depth with noise growing as z^2, no return beyond 8 m or
    from lamps, and holes (0) along depth discontinuities (the shadow of the projector)."""
    z = depth * (1 + 0.0015 * depth * rng.standard_normal(depth.shape).astype(np.float32))
    z = np.where((depth > 8.0) | (mat == LAMP) | (mat < 0), 0.0, z)
    edge = np.abs(cv2.Sobel(depth.astype(np.float32), cv2.CV_32F, 1, 0, ksize=3)) > 0.8
    holes = cv2.dilate(edge.astype(np.uint8), np.ones((1, 3), np.uint8)).astype(bool)
    holes |= rng.random(depth.shape) < 0.01
    return np.where(holes, 0.0, z).astype(np.float32)
