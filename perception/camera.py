"""The pinhole camera with OpenCV distortion (3.1, 3.4.1).

Conventions (ARCHITECTURE.md, qpctl/frames.py): the camera frame F_c has z along the optical
axis, x to the right in the image and y down. Pixel coordinates are (u, v) = (column, row),
u to the right, v down, with (0, 0) the centre of the top-left pixel (OpenCV's). Normalised
image coordinates are (x, y) = ((u - cx) / fx, (v - cy) / fy) of the *undistorted* point; the
thesis's features x_f, theta_m are expressed in them. ``dist`` holds OpenCV's (k1, k2, p1, p2, k3).

Public API (used by perception.corridor, perception.doorposts, sim and scripts):

- ``PinholeCamera(width, height, fx, fy, cx, cy, dist=(0,)*5, mount=Mount())``
- ``PinholeCamera.from_dict(d)``: a camera file's dict (keys of configs/cameras/*.yaml)
- ``.K``, ``.dist_coeffs``, ``.has_distortion``
- ``.undistort_points(px) -> px`` and its inverse ``.distort_points(px) -> px``
- ``.undistort_image(img) -> img`` (same size and K)
- ``.normalised(px) -> xy`` (undistorts), ``.pixel(xy, distort=True) -> px``
- ``.ray(px) -> unit 3-vectors in F_c``, ``.project(dirs) -> px`` (ideal, undistorted pixels)
- ``.scaled(factor)``: the same camera for an image resized by ``factor`` (fast mode)

Nothing here reads files: sim/ reads the YAML and hands the dict over.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from qpctl.checks import positive
from qpctl.frames import Mount

Array = NDArray[np.float64]

INTRINSIC_KEYS = ("width", "height", "fx", "fy", "cx", "cy")
MOUNT_KEYS = ("l", "w", "h", "theta")


def _points(px: ArrayLike) -> Array:
    p = np.asarray(px, dtype=np.float64)
    if p.shape[-1] != 2:
        raise ValueError(f"points must have a last axis of 2, got shape {p.shape}")
    return p


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera with radial-tangential distortion and its mount on the robot (3.1).

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    fx, fy, cx, cy : float
        Intrinsics in pixels.
    dist : tuple of 5 floats
        OpenCV distortion (k1, k2, p1, p2, k3); zeros for a rectified image (3.4.1).
    mount : qpctl.frames.Mount
        Extrinsics l, w, h, theta of 3.1 (the field of view is the horizontal one of the
        intrinsics unless the dict gives ``fov_deg``).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    dist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    mount: Mount = field(default_factory=Mount)

    def __post_init__(self) -> None:
        if not positive(self.width, self.height, self.fx, self.fy):
            raise ValueError("width, height, fx and fy must be positive")
        if len(self.dist) not in (4, 5, 8, 12, 14):
            raise ValueError(f"dist must hold 4, 5, 8, 12 or 14 OpenCV coefficients, got {len(self.dist)}")
        object.__setattr__(self, "dist", tuple(float(k) for k in self.dist))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PinholeCamera:
        """Build from a camera file's mapping (configs/cameras/*.yaml, ARCHITECTURE.md).

        Missing extrinsics default to those of ``Mount()``; ``fov_deg`` overrides the
        horizontal field of view stored in the mount.
        """
        missing = [k for k in INTRINSIC_KEYS if k not in d]
        if missing:
            raise ValueError(f"camera is missing {', '.join(missing)}")
        width, fx = int(d["width"]), float(d["fx"])
        fov = d.get("fov_deg")
        fov_rad = float(np.deg2rad(fov)) if fov is not None else float(2 * np.arctan(width / (2 * fx)))
        defaults = Mount()
        mount = Mount(**{k: float(d.get(k, getattr(defaults, k))) for k in MOUNT_KEYS}, fov=fov_rad)
        return cls(
            width=width,
            height=int(d["height"]),
            fx=fx,
            fy=float(d["fy"]),
            cx=float(d["cx"]),
            cy=float(d["cy"]),
            dist=tuple(d.get("dist", (0.0,) * 5)),
            mount=mount,
        )

    @property
    def K(self) -> Array:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def K_inv(self) -> Array:
        return np.array(
            [[1.0 / self.fx, 0.0, -self.cx / self.fx], [0.0, 1.0 / self.fy, -self.cy / self.fy], [0.0, 0.0, 1.0]]
        )

    @property
    def dist_coeffs(self) -> Array:
        return np.asarray(self.dist, dtype=np.float64)

    @property
    def has_distortion(self) -> bool:
        return any(k != 0.0 for k in self.dist)

    def _undistorted_xy(self, px: Array) -> Array:
        flat = px.reshape(-1, 1, 2)
        if not self.has_distortion or flat.shape[0] == 0:
            return ((px - [self.cx, self.cy]) / [self.fx, self.fy]).reshape(px.shape)
        # the default 5 iterations of cv2.undistortPoints leave ~1e-3 px with strong distortion
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        xy = cv2.undistortPoints(flat, self.K, self.dist_coeffs, None, None, None, crit)
        return xy.reshape(px.shape)

    def normalised(self, px: ArrayLike) -> Array:
        """Normalised coordinates (x, y) of the undistorted points of pixels ``px`` (..., 2)."""
        return self._undistorted_xy(_points(px))

    def pixel(self, xy: ArrayLike, distort: bool = True) -> Array:
        """Pixels of normalised coordinates ``xy`` (..., 2); ``distort=False`` gives the ideal
        (undistorted-image) pixel, the inverse of ``K``."""
        p = _points(xy)
        if distort and self.has_distortion and p.size:
            pts = np.concatenate([p.reshape(-1, 2), np.ones((p.reshape(-1, 2).shape[0], 1))], axis=1)
            out, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.dist_coeffs)
            return out.reshape(p.shape)
        return p * [self.fx, self.fy] + [self.cx, self.cy]

    def undistort_points(self, px: ArrayLike) -> Array:
        """Pixels of the distorted image -> pixels of the undistorted image (same K)."""
        return self.pixel(self.normalised(px), distort=False)

    def distort_points(self, px: ArrayLike) -> Array:
        """Pixels of the undistorted image -> pixels of the distorted image (same K)."""
        p = _points(px)
        return self.pixel((p - [self.cx, self.cy]) / [self.fx, self.fy], distort=True)

    def undistort_image(self, img: NDArray) -> NDArray:
        """The undistorted image with the same size and K (the rectification of 3.4.1)."""
        if not self.has_distortion:
            return img
        return cv2.undistort(img, self.K, self.dist_coeffs)

    def ray(self, px: ArrayLike) -> Array:
        """Unit direction in F_c (z forward, x right, y down) of each pixel (..., 2)."""
        xy = self.normalised(px)
        r = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        return r / np.linalg.norm(r, axis=-1, keepdims=True)

    def project(self, dirs: ArrayLike) -> Array:
        """Ideal (undistorted) pixels of directions ``dirs`` (..., 3) with z != 0."""
        d = np.asarray(dirs, dtype=np.float64)
        return d[..., :2] / d[..., 2:3] * [self.fx, self.fy] + [self.cx, self.cy]

    def scaled(self, factor: float) -> PinholeCamera:
        """The camera of the image resized by ``factor`` (cv2.resize with INTER_AREA/LINEAR).

        Pixel centres map as u' = factor * (u + 0.5) - 0.5, hence the half-pixel terms.
        """
        if not positive(factor):
            raise ValueError("factor must be positive")
        return replace(
            self,
            width=max(1, int(round(self.width * factor))),
            height=max(1, int(round(self.height * factor))),
            fx=self.fx * factor,
            fy=self.fy * factor,
            cx=factor * (self.cx + 0.5) - 0.5,
            cy=factor * (self.cy + 0.5) - 0.5,
        )
