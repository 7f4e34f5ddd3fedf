"""The way into a goal that walls leave only narrow approaches to, for Risk-RRT (thesis 5.3.3,
Algorithm 1; ``planner``): the approach lane, its via points, the rotate-translate-rotate seed
chains through them and the node table whose distance to the goal follows the way in.

Rotate-translate-rotate chains (``rtr``). Where walls leave the goal only narrow approaches (a goal
behind a door a little wider than the chair), the tree and the fan do not find the way in: their
steering turns while it drives (v = speed cos e), which sweeps the footprint's front into the
frame, and the in-place turn a differential drive makes there is only drawn by chance, from nodes
that the nearest-neighbour search seldom extends. Each cycle the planner finds the lane along which
the footprint, facing the goal, can slide straight into it from the robot's side (``_lane``): for
``lane_directions`` bearings around the goal, how far back from it the footprint stays clear of the
walls (every ``lane_step`` metres up to the reach); the lane that passes nearest the robot at a
point in the robot's line of sight, and how far back from the goal that is; then the middle of the
run of bearings whose lanes lead back at least as far (for a door, its axis: the run is symmetric
about it). Along that lane, the via points that the footprint reaches straight from the robot
(sampled every ``lane_step``) and where it can turn in place from the heading it arrives with to
the lane's (every ``_TURN_CHECK`` rad), with the footprint grown by the widest margin of
``_VIA_MARGINS`` that leaves some (so the turn keeps what clearance the room gives; on top of the
risk model's ``wall_margin``, which every wall test here keeps), are kept, at
most ``rtr`` of them (the middle of the feasible ones first), and each gives a chain: turn in place
toward the via point (braking first), drive to it arriving at rest, turn in place to face the goal,
drive to the goal pursuing the lane's axis (the rotate-translate-rotate paths of differential
drives). With a lane, a node's distance d in (J) of ``tree`` is the length of the way in
(``WayIn.distance``): straight to the goal from a pose on the lane facing it (or within the goal
tolerance), else to the nearest via point and down the lane; the straight distance would prefer the
dead end beside the door, nearer the goal through the wall, to the via point from which the chair
can turn and enter. None of this is done where steering straight for the goal (the fan's chain
without offset) meets no wall: without walls, or with a clear way; nor when no bearing is blocked
or the run is the whole circle.

The functions take the planner's parts explicitly: its ``RiskRRTConfig``, its slot motion model
(``motion.SlotModel``) and the cycle's sampling ``Window`` (both defined in ``planner``, which
imports this module; here they are types only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from qpctl.robots import Footprint

from .motion import Slot, SlotModel, steer
from .tree import Goal, NodeTable, Weights
from .walls import footprint_hits, segments_cross

if TYPE_CHECKING:
    from .planner import RiskRRTConfig, Window

Array = NDArray[np.float64]

_TURN_CHECK = 0.05  # rad between the in-place turn's poses checked when choosing rtr via points
_RTR_ALIGNED = 0.02  # rad: an rtr turn ends with the point this close to dead ahead
_RTR_REST = 0.02  # m/s and rad/s: ... and the chair this close to rest
_RTR_ARRIVED = 0.01  # m: an rtr drive to a via point ends this close to it
_TURN_FIRST = math.pi / 6  # rad: a goal farther off the heading is faced in place first (turn_drive_chain)
_LANE_LOOKAHEAD = 0.5  # m: the last drive of an rtr chain pursues the lane's axis this far ahead
_VIA_MARGINS = tuple(np.round(np.arange(0.15, -0.001, -0.01), 3))  # m: clearances tried for the via points, widest first
_LANE_ACROSS = 0.05  # m: a pose this close to the lane's axis ...
_LANE_HEADING = 0.1  # rad: ... facing the goal this closely is on the lane


@dataclass(frozen=True)
class WayIn:
    """The way into a goal that walls leave only a lane to (module docstring): the lane's
    ``bearing`` from the goal and ``length``, the ``goal`` (2,) and the rtr chains' ``vias``."""

    bearing: float
    length: float
    goal: Array
    vias: tuple[tuple[float, float], ...]

    def on_lane(self, poses: Array) -> NDArray[np.bool_]:
        """(N,) poses (N, >= 3) on the lane facing the goal: they can drive straight in."""
        u = np.array([math.cos(self.bearing), math.sin(self.bearing)])
        rel = poses[:, :2] - self.goal
        along = rel @ u
        across = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
        heading = np.abs(np.remainder(poses[:, 2] - self.bearing, 2.0 * np.pi) - np.pi)  # from facing the goal
        return (along >= 0.0) & (along <= self.length) & (across <= _LANE_ACROSS) & (heading <= _LANE_HEADING)

    def ahead(self, pose: Slot, lookahead: float) -> tuple[float, float]:
        """The point of the lane's axis ``lookahead`` metres nearer the goal than the pose's
        projection on it (the goal itself at most): what the last drive pursues."""
        ux, uy = math.cos(self.bearing), math.sin(self.bearing)
        along = max((pose[0] - self.goal[0]) * ux + (pose[1] - self.goal[1]) * uy - lookahead, 0.0)
        return float(self.goal[0] + along * ux), float(self.goal[1] + along * uy)

    def distance(self, poses: Array, tolerance: float) -> Array:
        """(N,) the length of the way in from each pose: straight to the goal from the lane (or within
        ``tolerance`` of the goal), else to the nearest via point and from there to the goal."""
        direct = np.hypot(*(poses[:, :2] - self.goal).T)
        vias = np.asarray(self.vias, dtype=float).reshape(-1, 2)
        through = np.min(np.hypot(*(poses[:, None, :2] - vias[None]).transpose(2, 0, 1))
                         + np.hypot(*(vias - self.goal).T)[None, :], axis=1)
        return np.where(self.on_lane(poses) | (direct <= tolerance), direct, np.maximum(through, direct))


class WayInTable(NodeTable):
    """A node table whose (J) measures the distance to the goal along the way in (``WayIn``)."""

    def __init__(self, root: Slot, slots: int, accumulate: str, way: WayIn) -> None:
        super().__init__(root, slots, accumulate)
        self.way = way

    def costs(self, nodes, goal: Goal, weights: Weights) -> Array:
        """(J) of ``tree`` with d the way in's length in place of the straight distance."""
        ends = np.array([self.end(int(i)) for i in nodes], dtype=float).reshape(-1, 5)
        d = np.hypot(ends[:, 0] - goal.position[0], ends[:, 1] - goal.position[1])
        root = self.end(0)
        d_ref = max(math.hypot(root[0] - goal.position[0], root[1] - goal.position[1]), goal.tolerance)
        return super().costs(nodes, goal, weights) + (self.way.distance(ends, goal.tolerance) - d) / d_ref


# -- finding the way in ----------------------------------------------------------------------


def way_in(c: RiskRRTConfig, motion: SlotModel, window: Window, root: Slot, goal: Goal,
           segments: Array) -> WayIn | None:
    """The lane and the via points of the rtr chains (module docstring): on the lane, those the
    footprint reaches straight from the robot and where it can turn in place from the heading it
    arrives with to the lane's; None without a lane, without a via point, or with the robot
    already on the lane facing the goal."""
    if c.rtr == 0 or segments.shape[0] == 0 or not _steering_blocked(c, motion, window, root, goal, segments):
        return None
    lane = _lane(c, root, goal, segments)
    if lane is None:
        return None
    bearing, length = lane
    way = WayIn(bearing, length, goal.position.copy(), ())
    if way.on_lane(np.array([root[:3]]))[0]:
        return None
    r = np.arange(goal.tolerance, length + 0.5 * c.lane_step, c.lane_step)
    vx, vy = goal.position[0] + r * math.cos(bearing), goal.position[1] + r * math.sin(bearing)
    turning, driving = _via_sweeps(root, vx, vy, bearing, c.lane_step)
    free = _clear_vias(c.risk.walls_footprint, turning, driving, segments)
    if free is None:
        return None
    order = free[np.argsort(np.abs(free - 0.5 * (free[0] + free[-1])), kind="stable")][:c.rtr]
    return replace(way, vias=tuple((float(vx[i]), float(vy[i])) for i in order))


def _steering_blocked(c: RiskRRTConfig, motion: SlotModel, window: Window, root: Slot, goal: Goal,
                      segments: Array) -> bool:
    """Whether steering straight for the goal at full speed (the fan's chain without offset)
    meets a wall before the goal, the horizon or the window's edge."""
    top = float(c.limits.u_max[0])
    gx, gy = float(goal.position[0]), float(goal.position[1])
    state, t, poses = root, 0.0, []
    while t + c.step <= c.horizon + 1e-9:
        ends = motion.rollout(state, *steer(state, gx, gy, top, c.steer_gain), c.slots)
        poses += [e[:3] for e in ends]
        state, t = ends[-1], t + c.step
        if (math.hypot(gx - state[0], gy - state[1]) <= goal.tolerance
                or not window.contains(state[0], state[1])):
            break
    return bool(footprint_hits(c.risk.walls_footprint, np.array(poses), segments).any())


def _lane(c: RiskRRTConfig, root: Slot, goal: Goal, segments: Array) -> tuple[float, float] | None:
    """The approach lane (module docstring) as (bearing from the goal, length); None without
    walls, when the goal is open all round, or when the lane does not lead back past the
    goal tolerance."""
    if segments.shape[0] == 0:
        return None
    bearings = 2.0 * math.pi * np.arange(c.lane_directions) / c.lane_directions
    length = _lane_lengths(c, goal, bearings, segments)
    if length is None:
        return None
    gx, gy = float(goal.position[0]), float(goal.position[1])
    ux, uy = np.cos(bearings), np.sin(bearings)
    # the lane that comes nearest the robot where it can see the robot, and how far back from the goal that is
    along = np.clip((root[0] - gx) * ux + (root[1] - gy) * uy, 0.0, np.maximum(length, 0.0))
    px, py = gx + along * ux, gy + along * uy
    near = np.hypot(px - root[0], py - root[1])
    seen = ~segments_cross(root[:2], np.column_stack([px, py]), segments)
    if not np.any(seen & (length >= 0.0)):
        return None
    k0 = int(np.argmin(np.where(seen & (length >= 0.0), near, np.inf)))
    depth = float(along[k0])
    if depth <= goal.tolerance:
        return None
    run = _run_around(length >= depth - 1e-9, k0)
    if run is None:
        return None
    k = (run[0] + run[1] // 2) % bearings.size  # the middle of the run of lanes that lead back as far
    return float(bearings[k]), float(length[k])


def _lane_lengths(c: RiskRRTConfig, goal: Goal, bearings: Array, segments: Array) -> Array | None:
    """(B,) for each bearing from the goal, how far back from it the footprint facing the goal
    stays clear of the walls (every ``lane_step`` up to the reach; -1 where it touches one at the
    goal); None when it touches none on any bearing (the goal is open all round)."""
    r = np.arange(0.0, c.reach + 0.5 * c.lane_step, c.lane_step)
    gx, gy = float(goal.position[0]), float(goal.position[1])
    ux, uy = np.cos(bearings), np.sin(bearings)
    poses = np.stack([gx + r[None, :] * ux[:, None], gy + r[None, :] * uy[:, None],
                      np.broadcast_to(bearings[:, None] + math.pi, (bearings.size, r.size))], axis=-1)
    hits = footprint_hits(c.risk.walls_footprint, poses.reshape(-1, 3), segments).reshape(bearings.size, r.size)
    if not hits.any():
        return None
    first = np.where(hits.any(axis=1), hits.argmax(axis=1), r.size)
    return np.where(first > 0, r[np.maximum(first - 1, 0)], -1.0)


def _via_sweeps(root: Slot, vx: Array, vy: Array, bearing: float, step: float) -> tuple[Array, Array]:
    """The poses the footprint passes through for each candidate via point (vx, vy) (V,): turning
    in place there from the heading it arrives with to the lane's, every ``_TURN_CHECK`` rad
    (V, T, 3), and driving straight to it from the robot, every ``step`` m (V, F, 3)."""
    gap = np.hypot(vx - root[0], vy - root[1])
    arrive = np.where(gap > _RTR_ARRIVED, np.arctan2(vy - root[1], vx - root[0]), root[2])
    sweep = np.remainder(bearing - arrive, 2.0 * math.pi) - math.pi  # the in-place turn to face the goal, signed
    fraction = np.linspace(0.0, 1.0, int(math.ceil(np.max(np.abs(sweep)) / _TURN_CHECK)) + 1)
    turns = arrive[:, None] + sweep[:, None] * fraction
    turning = np.stack([np.broadcast_to(vx[:, None], turns.shape), np.broadcast_to(vy[:, None], turns.shape),
                        turns], axis=-1)
    f = np.linspace(0.0, 1.0, int(math.ceil(float(np.max(gap)) / step)) + 1)
    driving = np.stack([root[0] + (vx - root[0])[:, None] * f, root[1] + (vy - root[1])[:, None] * f,
                        np.broadcast_to(arrive[:, None], (vx.size, f.size))], axis=-1)
    return turning, driving


def _clear_vias(footprint: Footprint, turning: Array, driving: Array, segments: Array) -> NDArray[np.intp] | None:
    """The indices of the via points whose turn and drive (``_via_sweeps``) keep clear of the walls
    with the footprint (the planner's walls footprint, already grown by the risk model's wall
    margin) grown by the widest margin of ``_VIA_MARGINS`` that leaves some, down to none; None
    when none does even then."""
    for margin in _VIA_MARGINS:
        fp = footprint.grown(margin)
        blocked = (footprint_hits(fp, turning.reshape(-1, 3), segments).reshape(turning.shape[:2]).any(axis=1)
                   | footprint_hits(fp, driving.reshape(-1, 3), segments).reshape(driving.shape[:2]).any(axis=1))
        free = np.flatnonzero(~blocked)
        if free.size:
            return free
    return None


# -- the chains ------------------------------------------------------------------------------


def rtr_chain(c: RiskRRTConfig, motion: SlotModel, window: Window, table: NodeTable, root: Slot, goal: Goal,
              way: WayIn, via: tuple[float, float]) -> list[int]:
    """A rotate-translate-rotate chain through ``via`` (module docstring), added to ``table`` from
    its root node 0, until the goal, the horizon or the window's edge; the last drive pursues the
    lane's axis (``WayIn.ahead``). Returns the chain's nodes."""
    chain, parent, state, t = [], 0, root, 0.0
    for stop in (True, False):
        for phase in ("turn", "drive"):
            while t + c.step <= c.horizon + 1e-9:
                tx, ty = via if stop else way.ahead(state, _LANE_LOOKAHEAD)
                command = _rtr_command(c, state, tx, ty, phase, stop)
                if command is None:
                    break
                t += c.step
                ends = motion.rollout(state, command[0], command[1], c.slots)
                parent, state = table.add(parent, command, t, ends), ends[-1]
                chain.append(parent)
                if not window.contains(state[0], state[1]):
                    return chain
                if math.hypot(goal.position[0] - state[0], goal.position[1] - state[1]) <= goal.tolerance:
                    return chain
    return chain


def turn_drive_chain(c: RiskRRTConfig, motion: SlotModel, window: Window, table: NodeTable, root: Slot,
                     goal: Goal, segments: Array) -> list[int]:
    """For a goal more than ``_TURN_FIRST`` off the heading, the chain that turns in place to face
    it (braking first) and drives straight to it, stopping there: a differential drive's way to a
    goal beside or behind it, which the fan's steering at full speed misses by orbiting it
    (v = speed cos e keeps the chair moving while it turns, at a radius that need not shrink) and
    the tree draws only by chance. Added to ``table`` from its root node 0, until the goal itself
    (not the edge of its tolerance: (J) prefers the branches that end nearer), the horizon or the
    window's edge; none where its motion meets a wall (``segments``) at any of its poses, the
    turn's every ``_TURN_CHECK`` rad (the tree's own test, at slot ends and halfway, is 0.05 rad
    of a turn at 1 rad/s apart, 4.6 cm of the footprint's corner)."""
    gx, gy = float(goal.position[0]), float(goal.position[1])
    if abs(math.remainder(math.atan2(gy - root[1], gx - root[0]) - root[2], 2.0 * math.pi)) <= _TURN_FIRST:
        return []  # the fan steers there while it drives; braking to turn would only stutter
    steps, state, t = [], root, 0.0
    for phase in ("turn", "drive"):
        while t + c.step <= c.horizon + 1e-9 and window.contains(state[0], state[1]):
            command = _rtr_command(c, state, gx, gy, phase, True)
            if command is None:
                break
            t += c.step
            ends = motion.rollout(state, command[0], command[1], c.slots)
            steps.append((command, t, ends))
            state = ends[-1]
    poses = np.vstack([np.array(root[:3])] + [np.asarray(ends)[:, :3] for _, _, ends in steps])
    if footprint_hits(c.risk.walls_footprint, _dense(poses), segments).any():
        return []
    chain, parent = [], 0
    for command, t, ends in steps:
        parent = table.add(parent, command, t, ends)
        chain.append(parent)
    return chain


def _dense(poses: Array) -> Array:
    """``poses`` (N, 3) with poses between each two, every ``_TURN_CHECK`` rad of heading
    (linear in position and heading; ``np.linspace``'s fractions, in one pass over all pairs)."""
    a, d = poses[:-1], np.diff(poses, axis=0)
    turn = np.array([math.remainder(float(x), 2.0 * math.pi) for x in d[:, 2]])
    n = np.ceil(np.abs(turn) / _TURN_CHECK).astype(np.int64) + (turn == 0.0)  # cuts per pair, at least one
    pair = np.repeat(np.arange(n.size), n)
    j = np.arange(pair.size) - np.repeat(np.cumsum(n) - n, n) + 1  # 1..n within each pair
    f = j * (1.0 / n[pair])
    f[j == n[pair]] = 1.0
    between = np.column_stack([a[pair, :2] + f[:, None] * d[pair, :2], a[pair, 2] + f * turn[pair]])
    return np.vstack([poses[:1], between])


def _rtr_command(c: RiskRRTConfig, s: Slot, tx: float, ty: float, phase: str, stop: bool) -> tuple[float, float] | None:
    """The edge command of an rtr chain's ``phase`` toward (tx, ty), None when the phase is
    over: ``turn`` brakes and turns in place until the point is dead ahead (or, a via point,
    reached already) and the chair at rest; ``drive`` steers toward it at full speed, or, when
    it must ``stop`` there, at the speed from which the rate bound stops it at the point, until
    it is within ``_RTR_ARRIVED`` or behind the axle."""
    lim = c.limits
    dx, dy = tx - s[0], ty - s[1]
    d = math.hypot(dx, dy)
    e = math.remainder(math.atan2(dy, dx) - s[2], 2.0 * math.pi)
    if phase == "turn":
        at_rest = abs(s[3]) <= _RTR_REST and abs(s[4]) <= _RTR_REST
        if at_rest and (abs(e) <= _RTR_ALIGNED or (stop and d <= _RTR_ARRIVED)):
            return None
        # as fast as stopping on it at half the rate bound allows, and no more than covers it in a node step
        return 0.0, math.copysign(min(math.sqrt(float(lim.du_max[1]) * abs(e)), abs(e) / c.step), e)
    ahead = dx * math.cos(s[2]) + dy * math.sin(s[2])
    if stop and (d <= _RTR_ARRIVED or ahead <= 0.0):
        return None
    speed = float(lim.u_max[0])
    if stop:
        gap = max(d - _RTR_ARRIVED, 0.0)
        speed = min(speed, math.sqrt(float(lim.du_max[0]) * gap), gap / c.step)
    return steer(s, tx, ty, speed, c.steer_gain)


def _run_around(flags: NDArray[np.bool_], k: int) -> tuple[int, int] | None:
    """The run of true entries of the circular array ``flags`` that contains entry ``k``, as
    (first index, length); None when every entry is true (no run has a middle)."""
    n = flags.size
    if flags.all() or not flags[k]:
        return None
    lo = k
    while flags[(lo - 1) % n]:
        lo -= 1
    hi = k
    while flags[(hi + 1) % n]:
        hi += 1
    return lo % n, hi - lo + 1
