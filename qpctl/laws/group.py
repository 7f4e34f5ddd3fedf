"""Group joining (chapter 6): (6.13) as printed and corrected, the orbit law, and their QP form."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..activation import group_bearing_activation, group_distance_activation, ramp
from ..checks import non_negative, positive
from ..clearance import DiscClearance
from ..features.group import GroupFeatures, group_jacobian, group_jacobian_printed, to_robot_frame
from ..frames import Mount, wrap_angle
from ..inverse import continuous_pinv, continuous_pinv_projected, damped_pinv

Array = NDArray[np.float64]

# -- group joining (chapter 6) ------------------------------------------------------------------
#
# Three laws on the same sensor features (qpctl.features.group): (6.13) as printed, (6.13) with
# the corrections a true-geometry check asks for, and the default, a heading law that orbits the
# focus point toward the group's axis. ``qpctl.terms.group`` recasts the default as a prioritised
# QP whose first level keeps the social constraints.

OPEN_LOOP_OMEGA = 0.3  # rad/s, the open-loop turns of 6.4.3 and 6.5.1
SINGULAR_L = 0.05  # L_h below this fraction of L_h* is the singular start L_h = 0 of 6.5.1
RAMP_FLOOR = 4.5  # Z_max is raised to this many Z_h*: the ramps of (6.14) exist only for Z_max > 4 Z_h*


@dataclass(frozen=True)
class GroupStackParams:
    """The stack (6.10)-(6.13) and the corrections that can be switched off to get the print.

    ``lam``: gain lambda (0.1 in 6.5.2). ``fov``: the sensor's field of view [rad]; k1 = fov/120
    (in degrees) and k2 = (4/3) k1 (6.4.3, footnote), with X_max >= (4/3) X_min kept for
    fields of view under 90 degrees, where (4/3) k1 < 1 would invert the interval.
    Corrections (True in the default, False in :data:`PRINTED_STACK`):

    * ``plus_sign``: task 2 enters with a plus, u = -lam [J1^(+H) e1 + J2^(P+)(e2 - J2 J1^(+H) e1)]
      [MC07]; the minus of (6.12)-(6.13) drives e2 away from 0;
    * ``true_length_row``: J2 is the rate of the metric L_h (:func:`group_jacobian`), not row 3
      of (6.6) as printed (:func:`group_jacobian_printed`, with its row labels put right);
    * ``damping`` > 0: J2^(P+) = P_H damped_pinv(J2 P_H), bounded by |P_H| / (2 damping); 0 uses
      the eigenbasis form of (6.13) (:func:`qpctl.inverse.continuous_pinv_projected`), unbounded
      where J2 u_k -> 0 for an eigenvector u_k of P_H with a fractional eigenvalue;
    * ``open_loop``: the open-loop moves of 6.4.3 and 6.5.1: turn in place toward a group that
      is behind the sensor (Z_h <= 0, where the X_h row [0, l + Z_h] changes sign and the X_h
      task turns the sensor away, toward X_h = 0 with Z_h < 0) or at the singular start
      (L_h ~ 0), and leave a meeting point behind the group to :func:`group_orbit` until it is
      in front;
    * ``ramp_floor``: Z_max is raised to ``RAMP_FLOOR`` Z_h* (with Z_min = Z_max - Z_h*), since
      the ramps of (6.14) need Z_max > 4 Z_h*; without it the law has no activation there and
      the controller stops with a fault.
    """

    lam: float = 0.1
    fov: float = np.deg2rad(240.0)
    plus_sign: bool = True
    true_length_row: bool = True
    damping: float = 0.05
    open_loop: bool = True
    ramp_floor: bool = True

    def __post_init__(self) -> None:
        if not (positive(self.lam, self.fov) and non_negative(self.damping)):
            raise ValueError("group_stack: lam and fov must be positive, damping non-negative")

    @property
    def k1(self) -> float:
        return float(np.rad2deg(self.fov) / 120.0)

    @property
    def k2(self) -> float:
        return max(4.0 / 3.0 * self.k1, 4.0 / 3.0)


PRINTED_STACK = GroupStackParams(plus_sign=False, true_length_row=False, damping=0.0, open_loop=False,
                                 ramp_floor=False)


@dataclass(frozen=True)
class GroupOrbitParams:
    """The default group-joining law (:func:`group_orbit`); every rate scales with ``lam``.

    ``k_beta`` > 1 makes the bearing around the focus point decay faster than the distance, so
    the robot reaches the group's axis before the meeting radius and arrives facing V_i;
    ``k_heading`` is the heading gain relative to ``lam``; ``nu`` [m] tilts the heading target
    toward V_i so that it is defined at the meeting point, where the desired velocity vanishes;
    ``v_max`` [m/s] caps the desired velocity and ``v_back`` [m/s] the reverse speed; within
    ``align`` [m] of the meeting point the heading target is V_i alone (see :func:`group_orbit`).
    """

    lam: float = 0.1
    k_beta: float = 2.0
    k_heading: float = 10.0
    nu: float = 0.05
    v_max: float = 0.5
    v_back: float = 0.1
    omega_max: float = 1.0
    align: float = 0.02

    def __post_init__(self) -> None:
        if not (positive(self.lam, self.k_beta, self.k_heading, self.nu, self.v_max, self.omega_max, self.align)
                and non_negative(self.v_back)):
            raise ValueError("group_orbit: gains, nu, v_max, omega_max and align must be positive, v_back >= 0")


@dataclass(frozen=True)
class GroupLawOutput:
    """A group law's command and what produced it. ``h``: (h_Zh, h_Xh) (zeros for the orbit);
    ``move``: ``closed_loop`` or the open-loop move taken (``turn_to_group``, ``singular``,
    ``around_group``)."""

    u: Array
    h: Array
    error: Array
    move: str = "closed_loop"
    diagnostics: dict[str, float] = field(default_factory=dict)


def group_activations(f: GroupFeatures, z_max: float | None, params: GroupStackParams) -> Array:
    """H = diag(h_Zh, h_Xh) of (6.14)-(6.15), corrected shapes (qpctl.activation).

    ``z_max`` = sqrt(X_init^2 + Z_init^2) at the first sighting with Z_h > 0 (6.4.3), the
    caller's latch; Z_min = Z_max - Z_h*; X_min = k1 |e2|, X_max = k2 X_min.

    Raises
    ------
    ValueError
        Without ``ramp_floor``, when Z_max <= 4 Z_h* (no ramps exist).
    """
    if z_max is None:  # not sighted with Z_h > 0 yet: h_Zh = 0 (6.4.3)
        h_z = 0.0
    else:
        z_max_eff = max(z_max, RAMP_FLOOR * f.z_star) if params.ramp_floor else z_max
        h_z = group_distance_activation(f.z_h, f.z_star, z_max_eff - f.z_star, z_max_eff)
    x_min = params.k1 * abs(f.l_h - f.l_star)
    # at e2 = 0 the interval collapses: X_h is then regulated as soon as it is not 0
    x_max = max(params.k2 * x_min, x_min + 1e-9)
    h_x = group_bearing_activation(f.x_h, x_min, x_max)
    return np.array([h_z, h_x])


def _rows(f: GroupFeatures, mount: Mount, params: GroupStackParams) -> Array:
    return group_jacobian(f, mount) if params.true_length_row else group_jacobian_printed(f, mount)[[1, 0, 2]]


def _behind_group(f: GroupFeatures, mount: Mount) -> bool:
    """The meeting point is on the far side of the group: the robot's reference point lies
    behind the line through H_12 (midpoint of the farthest pair) across the group's axis."""
    v = to_robot_frame(mount, (f.x_h, f.z_h))
    axis = to_robot_frame(mount, f.meeting) - v
    h12 = to_robot_frame(mount, (0.5 * sum(f.pair_x), 0.5 * sum(f.pair_z)))
    return bool(-h12 @ axis < 0.0)


def group_joining_stack(f: GroupFeatures, mount: Mount, z_max: float | None,
                        params: GroupStackParams = GroupStackParams()) -> GroupLawOutput:
    """(6.13): u = -lam [J1^(+H) e1 -+ J2^(P+) (e2 - J2 J1^(+H) e1)], P_H = I - J1^(+H) J1.

    e1 = (Z_h - Z_h*, X_h), e2 = L_h - L_h* (6.4), J1 and J2 of (6.9), J1^(+H) the continuous
    inverse (6.11) (:func:`qpctl.inverse.continuous_pinv`) with H of :func:`group_activations`.
    ``params`` selects the print or the corrections (:class:`GroupStackParams`). With every
    correction on, the law is stable but still settles beside the pair from most starts:
    forward speed moves only Z_h, so once h_Zh has faded near Z_h* the heading compromise
    between X_h and L_h curls toward the people's line (tests/test_group_law.py).
    """
    e = f.error()
    if params.open_loop:
        if f.z_h <= 0.0:
            return GroupLawOutput(np.array([0.0, -np.copysign(OPEN_LOOP_OMEGA, f.x_h)]), np.zeros(2), e,
                                  "turn_to_group")
        if f.l_h < SINGULAR_L * f.l_star:
            # toward the focus point's side, as the turn to the group: away from it, the X_h task
            # turns the chair back onto the line and the two alternate without end
            return GroupLawOutput(np.array([0.0, -np.copysign(OPEN_LOOP_OMEGA, f.x_h)]), np.zeros(2), e, "singular")
        if _behind_group(f, mount):
            out = group_orbit(f, mount, GroupOrbitParams(lam=params.lam))
            return GroupLawOutput(out.u, np.zeros(2), e, "around_group", out.diagnostics)
    h = group_activations(f, z_max, params)
    J = _rows(f, mount, params)
    J1, J2 = J[:2], J[2:]
    e1, e2 = e[:2], e[2:]
    J1p = continuous_pinv(J1, h)
    P = np.eye(2) - J1p @ J1
    J2p = continuous_pinv_projected(J2, P) if params.damping == 0 else P @ damped_pinv(J2 @ P, params.damping)
    sign = 1.0 if params.plus_sign else -1.0
    u = -params.lam * (J1p @ e1 + sign * J2p @ (e2 - J2 @ J1p @ e1))
    return GroupLawOutput(u, h, e, "closed_loop", {"h_zh": float(h[0]), "h_xh": float(h[1])})


def group_orbit(f: GroupFeatures, mount: Mount, params: GroupOrbitParams = GroupOrbitParams()) -> GroupLawOutput:
    """Default group joining: a heading that orbits the focus point toward the group's axis.

    Inputs are the sensor's group features only: V_i = (X_h, Z_h), the meeting point and the
    group's velocity in F_s (:class:`GroupFeatures`), moved to the robot frame by the mount.
    With q the reference point relative to V_i, rho = |q|, beta the signed angle from the
    group's axis a (V_i -> meeting point) to q, rho_g = |meeting point - V_i| (Z_h* plus the
    sensor's offset), the desired velocity of the reference point is

        d = -lam (rho - rho_g) e_rho - k_beta lam rho beta e_beta + v_group,

    so, tracked exactly, rho - rho_g and beta decay as exp(-lam t) and exp(-k_beta lam t): rho
    never falls below rho_g (the robot does not enter the O-space, whose boundary is inside
    rho_g by the meeting point's clearance), and beta reaches 0 first, so the path meets the axis
    radially and the robot arrives facing V_i. d is capped at ``v_max``. The unicycle drives
    v = d . x_r and turns toward the heading of g = (min(d_rho, 0) - nu lam) e_rho + d_beta e_beta
    + v_group, whose radial part always points at V_i: the sensor never has to face away from
    the group, and at the meeting point, where d = 0, the heading target is V_i itself. The turn
    toward g goes the way that sweeps the heading across V_i (a start facing away turns toward
    the group, not through the laser's blind sector).

    Near the meeting point the radial part of g is only nu lam, so a bearing beta left over there
    (a higher-priority constraint of the QP form delayed the approach) would tilt the heading
    target by about atan(k_beta rho beta / nu): 0.001 rad of beta gives 4 degrees, and the
    unicycle, which cannot move sideways, stops there facing past V_i. The tangential part of
    g therefore fades out over the last 2 ``align`` to ``align`` metres to the meeting point,
    where the heading target is V_i itself.

    The law is continuous, so (Brockett) it cannot make the meeting pose a global attractor of
    the unicycle: a robot that overshoots inside rho_g with beta != 0 can stall where d is
    perpendicular to its heading (none of the 312 seeded starts of scripts/group_joining.py
    does).
    """
    lam = params.lam
    v_r = to_robot_frame(mount, (f.x_h, f.z_h))
    m_r = to_robot_frame(mount, f.meeting)
    vel = to_robot_frame(mount, f.velocity) - to_robot_frame(mount, (0.0, 0.0))
    axis = m_r - v_r
    rho_g = float(np.hypot(*axis))
    axis = axis / rho_g
    q = -v_r
    rho = float(np.hypot(*q))
    e_rho = q / rho
    e_beta = np.array([-e_rho[1], e_rho[0]])
    beta = float(np.arctan2(axis[0] * q[1] - axis[1] * q[0], axis @ q))
    d_rho = -lam * (rho - rho_g)
    d_beta = -params.k_beta * lam * rho * beta
    speed = float(np.hypot(d_rho, d_beta))
    scale = min(1.0, params.v_max / speed) if speed > 0 else 1.0
    d = scale * (d_rho * e_rho + d_beta * e_beta) + vel
    near = float(ramp(float(np.hypot(*m_r)), params.align, 2.0 * params.align))  # 0 within align of the meeting point
    g = (min(scale * d_rho, 0.0) - params.nu * lam) * e_rho + near * scale * d_beta * e_beta + vel
    # at the meeting pose V_i is at this bearing in F_r (0 for a sensor on the x axis)
    z_star_point = to_robot_frame(mount, (0.0, f.z_star))
    offset = float(np.arctan2(z_star_point[1], z_star_point[0]))
    # turn the way that sweeps the heading across V_i, not away from it: g points within 90
    # degrees of V_i, so measured from V_i's bearing the turn never puts V_i behind the sensor
    focus = float(wrap_angle(np.arctan2(v_r[1], v_r[0]) - offset))
    heading_error = focus + float(wrap_angle(np.arctan2(g[1], g[0]) - offset - focus))
    v = float(np.clip(d[0], -params.v_back, params.v_max))
    omega = float(np.clip(params.k_heading * lam * heading_error, -params.omega_max, params.omega_max))
    return GroupLawOutput(np.array([v, omega]), np.zeros(2), f.error(), "closed_loop",
                          {"rho": rho, "beta": beta, "heading_error": heading_error})


@dataclass(frozen=True)
class SocialConstraintParams:
    """Distances the QP form keeps: the footprint stays ``intimate`` [m] from every person's
    centre (Hall's intimate zone, 0.45 m, 5.3.1) plus ``margin``, and out of the O-space disc;
    ``gamma`` [1/s] is the barrier rate, d_dot >= -gamma (d - d_safe)."""

    intimate: float = 0.45
    margin: float = 0.05
    gamma: float = 1.0
    obstacle: float = 0.05  # m the footprint keeps from the laser's obstacle points (walls)
    obstacle_reach: float = 1.5  # m: obstacle points farther from the footprint give no row

    def __post_init__(self) -> None:
        if not (non_negative(self.intimate, self.margin, self.obstacle) and positive(self.gamma)
                and self.obstacle_reach > self.obstacle):
            raise ValueError("social constraints: intimate, margin and obstacle >= 0, gamma > 0, "
                             "obstacle_reach > obstacle")


@dataclass(frozen=True)
class GroupJoiningParams:
    """Everything the controller's group_joining task needs (configs/controllers/default.yaml).

    ``law``: ``orbit`` (the default, :func:`group_orbit`), ``stack`` ((6.13) corrected) or
    ``printed`` ((6.13) as printed); ``laser``: the controller's model of the group sensor;
    ``reactive``: in the autonomous mode, (d_stop, d_slow) [m] of a reactive slow-down, v scaled
    by a ramp of the smallest footprint clearance to a person ahead (the analytic stand-in for
    the avoidance of 6.5.3); None: off.
    """

    law: str = "orbit"
    laser: Mount = Mount(l=0.8, w=0.0, h=0.35, theta=0.0, fov=np.deg2rad(240.0))
    orbit: GroupOrbitParams = GroupOrbitParams()
    stack: GroupStackParams = GroupStackParams()
    social: SocialConstraintParams = SocialConstraintParams()
    reactive: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.law not in ("orbit", "stack", "printed"):
            raise ValueError(f"group_joining.law: {self.law!r} is not one of orbit, stack, printed")
        if self.reactive is not None and not 0 <= self.reactive[0] < self.reactive[1]:
            raise ValueError("group_joining.reactive: need 0 <= d_stop < d_slow")

    def stack_params(self) -> GroupStackParams:
        return PRINTED_STACK if self.law == "printed" else self.stack


def reactive_speed_scale(people: DiscClearance | None, d_stop: float, d_slow: float) -> float:
    """The reactive slow-down: a ramp from 0 at ``d_stop`` to 1 at ``d_slow`` of the smallest
    footprint-to-centre distance of the people in front of the footprint (the direction from
    their nearest footprint point has a forward component)."""
    if people is None or not people.d.size:
        return 1.0
    ahead = people.normal[:, 0] > 0.0
    if not np.any(ahead):
        return 1.0
    return float(ramp(float(np.min(people.d[ahead])), d_stop, d_slow))
