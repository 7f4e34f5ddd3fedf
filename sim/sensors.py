"""Ideal sensors: exact features from the true pose and the true mount.

Everything here is computed from the actual geometry (the camera's world pose and the
projection of world points), never by integrating a Jacobian, so the simulator can check the
controller's models rather than echo them. The ``mount`` passed in is the *true* one; calibration
errors belong to the controller's model (``Mount.with_errors``), not here.

World conventions: the corridor runs along +x, centred on y = 0, walls at y = +-width/2, floor
z = 0. Robot pose (x, y, theta).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from qpctl.features import CorridorFeatures, DoorpostFeature
from qpctl.frames import Mount

Array = NDArray[np.float64]


def camera_coordinates(pose: ArrayLike, mount: Mount, point: ArrayLike) -> Array:
    """Camera-frame coordinates (x, y, z) of the floor point ``point`` = (X, Y) (world).

    z is the distance along the optical axis (heading psi), x the offset to the right of it
    (x_c = z_c rotated by -pi/2 in the floor plane, (3.1)), y = h because the floor is the plane
    Y = h of the camera frame.
    """
    cx, cy, psi = mount.world_pose(np.asarray(pose, dtype=float))
    dx, dy = np.asarray(point, dtype=float)[:2] - np.array([cx, cy])
    c, s = np.cos(psi), np.sin(psi)
    return np.array([s * dx - c * dy, mount.h, c * dx + s * dy])


def _floor_line_angle(offset: float, h: float, psi: float) -> float:
    """Normal-form angle theta of the image of the floor line parallel to the corridor at
    lateral offset ``offset`` = y_L - y_cam from the camera.

    Such a line projects to x + (offset / (h cos psi)) y = tan(psi), so its normal is
    proportional to (h cos psi, offset). The angle is reduced to (-pi/2, pi/2] (a line's normal
    is defined up to sign), where it equals arctan(offset / (h cos psi)) for cos(psi) > 0.
    """
    t = float(np.arctan2(offset, h * np.cos(psi)))
    if t > np.pi / 2:
        t -= np.pi
    elif t <= -np.pi / 2:
        t += np.pi
    return t


def boundary_angles(pose: ArrayLike, mount: Mount, width: float) -> tuple[float, float]:
    """(theta_l, theta_r): normal-form angles of the images of the left (y = +width/2) and right
    (y = -width/2) wall/floor boundaries.

    Meaningful as measurements only where :func:`corridor_features` is valid.
    """
    _, cy, psi = mount.world_pose(np.asarray(pose, dtype=float))
    half = width / 2.0
    return _floor_line_angle(half - cy, mount.h, psi), _floor_line_angle(-half - cy, mount.h, psi)


def corridor_features(pose: ArrayLike, mount: Mount, width: float) -> CorridorFeatures:
    """The exact corridor features (x_f, theta_m) seen from ``pose``.

    The corridor direction (1, 0, 0) has camera coordinates (sin psi, 0, cos psi), so its
    vanishing point is (x_f, y_f) = (tan psi, 0); the median y = 0 projects with
    tan(theta_m) = -y_cam / (h cos psi) and rho_m = x_f cos(theta_m) (3.6).

    Not seen (``CorridorFeatures.not_seen()``) when the vanishing point is behind the camera
    (cos psi <= 0) or outside the horizontal field of view (|psi| >= fov/2), or when the camera
    is not strictly between the walls.
    """
    _, cy, psi = mount.world_pose(np.asarray(pose, dtype=float))
    if np.cos(psi) <= 0.0 or abs(psi) >= mount.fov / 2 or abs(cy) >= width / 2:
        return CorridorFeatures.not_seen()
    return CorridorFeatures(x_f=float(np.tan(psi)), theta_m=_floor_line_angle(-cy, mount.h, psi), y_f=0.0)


def doorpost_feature(pose: ArrayLike, mount: Mount, point: ArrayLike, ident: int = 0) -> DoorpostFeature:
    """The exact doorpost feature of the floor point ``point`` (the doorpost foot D).

    r = sqrt(x_d^2 + z_d^2) (3.15a), phi_d = atan2(x_d, z_d) (3.15b). Not seen
    (``DoorpostFeature.not_seen(ident)``) when D is not in front of the camera (z_d <= 0) or
    outside the horizontal field of view (|phi_d| > fov/2).
    """
    x_d, _, z_d = camera_coordinates(pose, mount, point)
    phi = float(np.arctan2(x_d, z_d))
    if abs(phi) > mount.fov / 2 or (z_d <= 0.0 and mount.fov < np.pi):
        return DoorpostFeature.not_seen(ident)
    return DoorpostFeature(phi_d=phi, r=float(np.hypot(x_d, z_d)), ident=ident)


def laser_scan(pose: ArrayLike, mount: Mount, max_range: float, segments: ArrayLike,
               resolution: float = np.deg2rad(1.0)) -> Array:
    """The returns of a planar laser at ``mount`` on a robot at ``pose`` from the wall
    ``segments`` (n, 4: x1, y1, x2, y2): one beam every ``resolution`` rad across the field of
    view, each ending on the nearest segment it crosses within ``max_range``. Returns the hit
    points (m, 2) in the robot frame, as the controller's ``Observation.obstacles``."""
    pose = np.asarray(pose, dtype=float)
    S = np.atleast_2d(np.asarray(segments, dtype=float)).reshape(-1, 4)
    if not len(S):
        return np.zeros((0, 2))
    cx, cy, psi = mount.world_pose(pose)
    beams = psi + np.linspace(-mount.fov / 2, mount.fov / 2, int(np.floor(mount.fov / resolution)) + 1)
    d = np.column_stack([np.cos(beams), np.sin(beams)])  # (b, 2)
    p, e = S[:, :2] - np.array([cx, cy]), S[:, 2:] - S[:, :2]  # from the laser; along each segment
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]  # cross(d, e): (b, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p[None, :, 0] * e[None, :, 1] - p[None, :, 1] * e[None, :, 0]) / den  # along the beam
        u = (p[None, :, 0] * d[:, None, 1] - p[None, :, 1] * d[:, None, 0]) / den  # along the segment
    t = np.where((den != 0) & (t > 0) & (u >= 0) & (u <= 1), t, np.inf).min(axis=1)
    hit = t <= max_range
    world = np.array([cx, cy]) + t[hit, None] * d[hit]
    c, s_ = np.cos(pose[2]), np.sin(pose[2])
    return (world - pose[:2]) @ np.array([[c, -s_], [s_, c]])


def camera_image(pose: ArrayLike, mount: Mount, world, rng: np.random.Generator, appearance=None, occluder=None,
                 width: int = 640, height: int = 480):
    """A rendered image (and depth image) of the corridor of ``world`` seen by ``mount`` from
    ``pose``, with the exact ground truth of this module (:mod:`sim.camera_sim`)."""
    from .camera_sim import CorridorRenderer, Scene, render_camera, sample_appearance

    renderer = CorridorRenderer(render_camera(mount, width, height), Scene.from_world(world))
    return renderer.render(pose, appearance if appearance is not None else sample_appearance(rng), rng, occluder)
