"""Group-joining features Z_h, X_h, L_h and their Jacobians, (6.1)-(6.9).

The group sensor (the laser of 7.3.2) has the frame F_s of (6.3): z_s along the sensor's axis
(forward), x_s to the right, y_s down, so a floor point at depth z and lateral offset x has
sensor coordinates (x, 0, z). With the F-formation of :mod:`qpctl.fformation`:

* Z_h, X_h: the z_s and x_s coordinates of the focus point V_i (6.4.2);
* L_h = |X_1 - X_2|: the projection on x_s of the segment joining the two members farthest
  apart (the only pair for two people), 6.4.2;
* the targets Z_h*, X_h* = 0 and L_h* come from :func:`qpctl.fformation.meeting_point`.

Interaction matrix. For a point fixed in the world, seen from a frame moving with the twist
(v_s, w_s), X_dot = -v_s - w_s x X, so on the laser plane (Y = 0)

    L_Zh = [0, 0, -1, 0, X_h, 0],   L_Xh = [-1, 0, 0, 0, -Z_h, 0],

the first two rows of (6.6) as printed. The third printed row,
[A_Z, 0, B_Z, 0, -L_h X_h, 0], is the interaction matrix of the length of a segment in a
perspective image [CH06]; the metric L_h is an orthographic projection onto x_s, whose rate is
L_dot = sign(X_1 - X_2) (X_1_dot - X_2_dot) = -sign(X_1 - X_2) (Z_1 - Z_2) w_y: it has no
translational component at all (translating the sensor moves X_1 and X_2 alike). Both rows are
here (:func:`group_interaction_matrix`, :func:`group_interaction_matrix_printed`); the tests
check them against finite differences of the true geometry, which only the first agrees with.

Task Jacobian J_e = L sW_r rJ_r with sW_r of (6.2)-(6.3) and rJ_r of (6.7)
(:meth:`qpctl.frames.Mount.jacobian`). (6.8) as printed labels its rows J_Zh = L_Xh W J and
J_Xh = L_Zh W J, swapped; :func:`group_jacobian` keeps the rows in the order (Z_h, X_h, L_h) of
(6.4) with each row the derivative of its own feature, (6.9) then takes J_1 = rows 0-1 and
J_2 = row 2.

References
----------
[CH06] F. Chaumette, S. Hutchinson, "Visual servo control, part I: basic approaches", IEEE
Robotics and Automation Magazine 13(4):82-90, 2006.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..fformation import FFormation, MeetingPoint
from ..frames import ROBOT_JACOBIAN, Mount

Array = NDArray[np.float64]

__all__ = [
    "GroupFeatures",
    "sensor_coordinates",
    "group_features",
    "group_interaction_matrix",
    "group_interaction_matrix_printed",
    "group_jacobian",
    "group_jacobian_printed",
    "to_robot_frame",
]


@dataclass(frozen=True)
class GroupFeatures:
    """The group as the sensor sees it (6.4.2), with the targets of its meeting point (6.3).

    Coordinates are (x_s, z_s) pairs in F_s of (6.3).

    Attributes
    ----------
    z_h, x_h : the focus point V_i.
    l_h : |X_1 - X_2| for the farthest pair.
    pair_x, pair_z : (X_1, X_2) and (Z_1, Z_2), the farthest pair, in the formation's order.
    z_star, l_star : Z_h*, L_h* of the meeting point (X_h* = 0).
    meeting : (x, z) of the meeting point (the robot reference point's target).
    o_center : (x, z) of the O-space centre C.
    o_radius : radius of the O-space disc (:mod:`qpctl.fformation`: the largest circle about C
        that no member's body disc enters).
    velocity : (x, z) components of the group's world velocity (a tracker's estimate); zero for
        a standing group.
    valid : False when the group is not seen (the values are then placeholders).
    """

    z_h: float
    x_h: float
    l_h: float
    pair_x: tuple[float, float]
    pair_z: tuple[float, float]
    z_star: float
    l_star: float
    meeting: tuple[float, float]
    o_center: tuple[float, float]
    o_radius: float
    velocity: tuple[float, float] = (0.0, 0.0)
    valid: bool = True

    def as_array(self) -> Array:
        """(Z_h, X_h, L_h), the feature vector of (6.4)."""
        return np.array([self.z_h, self.x_h, self.l_h])

    def error(self) -> Array:
        """e of (6.4): (Z_h - Z_h*, X_h - 0, L_h - L_h*)."""
        return np.array([self.z_h - self.z_star, self.x_h, self.l_h - self.l_star])


def sensor_coordinates(pose: ArrayLike, mount: Mount, points: ArrayLike) -> Array:
    """(x_s, z_s) of world floor points (n, 2) seen by ``mount`` on a robot at ``pose``."""
    cx, cy, psi = mount.world_pose(np.asarray(pose, dtype=float))
    rel = np.atleast_2d(np.asarray(points, dtype=float))[:, :2] - np.array([cx, cy])
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([s * rel[:, 0] - c * rel[:, 1], c * rel[:, 0] + s * rel[:, 1]])


def _sensor_vector(pose: ArrayLike, mount: Mount, vector: ArrayLike) -> tuple[float, float]:
    psi = float(mount.world_pose(np.asarray(pose, dtype=float))[2])
    vx, vy = np.asarray(vector, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    return float(s * vx - c * vy), float(c * vx + s * vy)


def group_features(pose: ArrayLike, mount: Mount, f: FFormation, meeting: MeetingPoint,
                   velocity: ArrayLike = (0.0, 0.0)) -> GroupFeatures:
    """The exact features of the formation ``f`` (world frame) seen from ``pose``.

    Everything is computed from the true geometry: V_i, the members and the meeting point are
    projected into F_s; nothing is integrated.
    """
    i, j = f.farthest
    pts = sensor_coordinates(pose, mount, np.vstack([f.focus, f.members[[i, j], :2], meeting.pose[:2], f.o_center]))
    (x_h, z_h), (x1, z1), (x2, z2), m, c = pts
    return GroupFeatures(
        z_h=float(z_h), x_h=float(x_h), l_h=float(abs(x1 - x2)),
        pair_x=(float(x1), float(x2)), pair_z=(float(z1), float(z2)),
        z_star=meeting.z_star, l_star=meeting.l_star,
        meeting=(float(m[0]), float(m[1])), o_center=(float(c[0]), float(c[1])), o_radius=f.o_radius,
        velocity=_sensor_vector(pose, mount, velocity),
    )


def group_interaction_matrix(f: GroupFeatures) -> Array:
    """3 x 6 interaction matrix of (Z_h, X_h, L_h) in the true geometry (module docstring).

    Rows 1-2 are (6.6) as printed; row 3 is the rate of the metric L_h = |X_1 - X_2|,
    [0, 0, 0, 0, -sign(X_1 - X_2)(Z_1 - Z_2), 0]. At X_1 = X_2 (L_h = 0, the singular start
    of 6.5.1) L_h is not differentiable; the sign is then taken as +1.
    """
    (x1, x2), (z1, z2) = f.pair_x, f.pair_z
    sign = 1.0 if x1 >= x2 else -1.0
    return np.array([
        [0.0, 0.0, -1.0, 0.0, f.x_h, 0.0],
        [-1.0, 0.0, 0.0, 0.0, -f.z_h, 0.0],
        [0.0, 0.0, 0.0, 0.0, -sign * (z1 - z2), 0.0],
    ])


def group_interaction_matrix_printed(f: GroupFeatures) -> Array:
    """(6.6) exactly as printed: row 3 is [A_Z, 0, B_Z, 0, -L_h X_h, 0] with
    A_Z = (Z_1 - Z_2)/(Z_1 Z_2) and B_Z = (Z_1 + Z_2)/(2 Z_1 Z_2) L_h - (Z_1 - Z_2)/(Z_1 Z_2) X_h.
    For comparison only (it is the row of an image segment's length, not of L_h); undefined
    (division by zero) when a member is on the sensor's x_s axis."""
    (z1, z2) = f.pair_z
    a_z = (z1 - z2) / (z1 * z2)
    b_z = (z1 + z2) / (2 * z1 * z2) * f.l_h - a_z * f.x_h
    L = group_interaction_matrix(f)
    L[2] = [a_z, 0.0, b_z, 0.0, -f.l_h * f.x_h, 0.0]
    return L


def group_jacobian(f: GroupFeatures, mount: Mount, twist: Array = ROBOT_JACOBIAN) -> Array:
    """3 x m task Jacobian J_e = L sW_r rJ_r (6.6)-(6.8): rows (Z_h, X_h, L_h), columns u
    ((v, omega) by default; rJ_r is the robot's ``twist`` map).

    For a forward-looking sensor at (l, 0) (theta = 0): J_Zh = [-1, -X_h],
    J_Xh = [0, l + Z_h], J_Lh = [0, sign(X_1 - X_2)(Z_1 - Z_2)]. Zeros for a group not seen.
    """
    if not f.valid:
        return np.zeros((3, twist.shape[1]))
    return group_interaction_matrix(f) @ mount.jacobian(twist)


def group_jacobian_printed(f: GroupFeatures, mount: Mount) -> Array:
    """(6.8) as printed: the first row labelled J_Zh is L_Xh W J and the second, J_Xh, is
    L_Zh W J (labels swapped), the third is the printed row 3 of (6.6). For comparison only."""
    J = group_interaction_matrix_printed(f) @ mount.jacobian()
    return J[[1, 0, 2]]


def to_robot_frame(mount: Mount, xz: ArrayLike) -> Array:
    """Robot-frame (x, y) of sensor-frame floor points (x_s, z_s), shape (..., 2)."""
    p = np.asarray(xz, dtype=float)
    c, s = np.cos(mount.theta), np.sin(mount.theta)
    # z_s points along (cos theta, sin theta) of F_r and x_s along (sin theta, -cos theta)
    x = mount.l + p[..., 1] * c + p[..., 0] * s
    y = mount.w + p[..., 1] * s - p[..., 0] * c
    return np.stack([x, y], axis=-1)


