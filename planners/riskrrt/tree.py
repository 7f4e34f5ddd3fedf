"""The Risk-RRT tree's nodes, their probability of success and the best branch (thesis 5.3.3,
Algorithm 1: "trajectory = Choose best trajectory in Tree").

``NodeTable`` records every node the propagator creates (``planners.riskrrt.planner``): its parent,
the commanded velocity of its edge, its time and the slot ends of the edge
(``planners.riskrrt.motion``). Node 0 is the root (the robot now). The risk of new nodes is
evaluated in batches (``evaluate``): one numpy call of ``planners.riskrrt.risk`` costs about as much
for one pose as for a hundred, so a node at a time would cap the tree at a few hundred nodes per
second. A node's probability of collision is

    P_node = 1 - (1 - P_static,slots) (1 - P_risk),

P_risk the risk of its end pose at its time (people, personal and interaction spaces, static
obstacles: ``risk.node_risk``) and P_static,slots 1 when the footprint meets a static obstacle at any
earlier slot end of its edge or halfway between two of its poses (the parent's end, the slot ends),
so that no wall is passed between nodes to within half a slot's motion: with the checks at slot
ends alone (0.1 s apart, 5 cm at 0.5 m/s), the chair's corner clipped the post of a 0.8 m door,
which leaves 5 cm a side (``scripts/eval_doors.py``).
A node whose P_node exceeds ``max_node_risk`` counts as in collision (P_node = 1, ``capped``): with
the default 0.5 and the social weight 1, that is a node inside a personal space (where the model
exceeds half its peak, the space's boundary) or an O-space, which 5.3.3 treats as virtual
obstacles. Its probability of success is its parent's times (1 - P_node) (``risk.child_success``),
so it never grows along a branch; the root's is 1 (where the robot is, it is).

The best branch ends at the node of least

    J = d / d_ref + w_risk (1 - S) + w_soc D + w_rot |theta - theta_goal| / pi,              (J)

d the node's distance to the goal, d_ref = max(the root's distance, the goal tolerance), S its
probability of success, D the discomfort of its branch (the social spaces as a cost, ``risk``; 0
when they count as probabilities): the largest node discomfort along it (``"max"``, as the
reference implementation propagates its occupancy) or its integral over the branch's time,
sum_k D_k (t_k - t_{k-1}) in seconds (``"integral"``: how long the branch keeps someone
uncomfortable, the measure of time in people's zones), the rotation term only for a goal with a
heading. It is the reference
implementation's node weight 1 / (social_weight risk + normalised distance + rotation term) inverted
(``../shared/notes/peers.md``), with the papers' 1 - S ([FSLT10], [RMSL11]) in place of its maximum
occupancy. The defaults (``Weights``): w_rot = 0.5, the reference implementation's rotation weight,
and w_risk = 1, one unit of normalised distance for one unit of failure probability (its social
weight 0.1 multiplies a maximum occupancy along the branch; a product of (1 - P) over 0.3 s nodes
falls much faster, and at 0.1 a branch crossing a personal space would beat a safe one that stops
halfway). Only nodes with S >= ``min_success`` compete; staying is one of them, as the branch that
brakes and stands until the horizon (the planner seeds it), so that staying is judged by its own
risk. With no node alive, the root is chosen (the plan is then a brake).

With a ``lookahead`` (the planner's, some seconds), a branch must also stay alive that long (or end
at the goal): a short branch alive at its end may lead only into nodes in collision (the chair
cannot stop or turn in time), and the cost of its end says nothing of that. With none such, the
branch likeliest to survive the next seconds is chosen (``safest``): among the nodes at least the
lookahead on (the latest, if none is), those whose branch meets its first obstacle node latest
(capped at the lookahead), then with the fewest obstacle nodes, then of the highest S, then of the
least J. Braking where one stands is the worst answer to someone walking into the chair: the people
do not always stop for it. The count matters when every branch meets an obstacle at its first node
(the chair already inside the walls' margin, or a person at arm's length): S is then 0 on all of
them, and the least J alone chose the branch toward the goal, on through the door frame, over the
one that brakes or backs out after one node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from .motion import Slot
from .risk import child_success, combined_collision

Array = NDArray[np.float64]

# (end poses (N, 3), times (N,), poses checked for walls only (N, K, 3)) -> P_node (N,), discomfort D (N,)
RiskOfNodes = Callable[[Array, Array, Array], tuple[Array, Array]]


@dataclass(frozen=True)
class Goal:
    """Where to: ``position`` (2,), ``heading`` (None: any), reached within ``tolerance`` [m]."""

    position: Array
    heading: float | None
    tolerance: float

    @classmethod
    def of(cls, goal, tolerance: float) -> Goal:
        g = np.asarray(goal, dtype=float).reshape(-1)
        if g.size not in (2, 3) or not np.all(np.isfinite(g)):
            raise ValueError("risk-rrt: the goal must be a finite (x, y) or (x, y, theta)")
        return cls(g[:2].copy(), None if g.size == 2 else float(g[2]), float(tolerance))


@dataclass(frozen=True)
class Weights:
    """The weights of (J): ``risk`` w_risk on 1 - S, ``social`` w_soc on D, ``rotation`` w_rot on
    the heading error."""

    risk: float = 1.0
    rotation: float = 0.5
    social: float = 2.0


@dataclass(frozen=True)
class Branch:
    """The chosen branch: node ``times`` (K+1,) from the root, node ``success`` (K+1,), its end's
    ``cost`` J and ``distance`` to the goal; per slot, ``commands`` (n, 2) and ``poses`` (n+1, 3),
    ``node_commands`` (K, 2) the commanded velocity of each edge (what seeding replays)."""

    times: Array
    success: Array
    cost: float
    distance: float
    commands: Array
    poses: Array
    node_commands: Array

    @property
    def depth(self) -> int:
        return int(self.times.size - 1)


class NodeTable:
    """Nodes of one planning cycle (module docstring). Ids are indices; 0 is the root."""

    def __init__(self, root: Slot, slots: int, accumulate: str = "max") -> None:
        if accumulate not in ("max", "integral"):
            raise ValueError("node table: accumulate must be 'max' or 'integral'")
        self.accumulate = accumulate
        self.parent: list[int] = [-1]
        self.command: list[tuple[float, float]] = [(root[3], root[4])]
        self.time: list[float] = [0.0]
        self.ends: list[list[Slot]] = [[root] * slots]
        self.success = np.ones(64)
        self.discomfort = np.zeros(64)
        self.doom = np.full(64, math.inf)  # the time of the first obstacle node on the branch
        self.hits = np.zeros(64)  # how many obstacle nodes the branch has
        self.evaluated = 1

    def __len__(self) -> int:
        return len(self.parent)

    def add(self, parent: int, command: tuple[float, float], time: float, ends: list[Slot]) -> int:
        self.parent.append(parent)
        self.command.append(command)
        self.time.append(time)
        self.ends.append(ends)
        return len(self.parent) - 1

    def known_success(self, node: int) -> float:
        """The node's probability of success, NaN while not evaluated yet."""
        return float(self.success[node]) if node < self.evaluated else math.nan

    def end(self, node: int) -> Slot:
        return self.ends[node][-1]

    def _walls_checked(self, parent: NDArray[np.int64], ends: Array) -> Array:
        """The poses of new nodes' edges tested for walls only (module docstring): the earlier slot
        ends and the poses halfway along each slot, from the parent's end on (heading the short
        way round), (n, 2S - 1, 3)."""
        start = np.array([self.ends[int(p)][-1][:3] for p in parent], dtype=float).reshape(-1, 1, 3)
        path = np.concatenate([start, ends], axis=1)
        a, b = path[:, :-1], path[:, 1:]
        half = np.empty_like(a)
        half[..., :2] = 0.5 * (a[..., :2] + b[..., :2])
        half[..., 2] = a[..., 2] + 0.5 * np.remainder(b[..., 2] - a[..., 2] + np.pi, 2.0 * np.pi) - 0.5 * np.pi
        return np.concatenate([ends[:, :-1], half], axis=1)

    def evaluate(self, risk: RiskOfNodes) -> int:
        """Evaluate the risk of every node added since the last call, in one batch; returns how many."""
        a, b = self.evaluated, len(self.parent)
        if b == a:
            return 0
        ends = np.asarray(self.ends[a:b], dtype=float)  # (n, S, 5)
        times = np.asarray(self.time[a:b])
        parent = np.asarray(self.parent[a:b])
        p_node, discomfort = risk(ends[:, -1, :3], times, self._walls_checked(parent, ends[:, :, :3]))
        if self.success.size < b:
            grow = max(b, 2 * self.success.size) - self.success.size
            self.success = np.concatenate([self.success, np.empty(grow)])
            self.discomfort = np.concatenate([self.discomfort, np.empty(grow)])
            self.doom = np.concatenate([self.doom, np.empty(grow)])
            self.hits = np.concatenate([self.hits, np.empty(grow)])
        known = np.zeros(b, dtype=bool)
        known[:a] = True
        pending = np.ones(b - a, dtype=bool)
        while pending.any():  # a parent is older than its child: one pass per depth inside the batch
            rows = np.flatnonzero(pending & known[parent])
            up = parent[rows]
            self.success[a + rows] = child_success(self.success[up], p_node[rows])
            if self.accumulate == "max":
                self.discomfort[a + rows] = np.maximum(self.discomfort[up], discomfort[rows])
            else:
                spent = times[rows] - np.asarray(self.time)[up]
                self.discomfort[a + rows] = self.discomfort[up] + discomfort[rows] * spent
            hit = p_node[rows] >= 1.0
            self.doom[a + rows] = np.where(hit, np.minimum(self.doom[up], times[rows]), self.doom[up])
            self.hits[a + rows] = self.hits[up] + hit
            known[a + rows] = True
            pending[rows] = False
        self.evaluated = b
        return b - a

    def costs(self, nodes: NDArray[np.int64], goal: Goal, weights: Weights) -> Array:
        """(J) of ``nodes`` (evaluated)."""
        ends = np.array([self.end(int(i)) for i in nodes], dtype=float).reshape(-1, 5)
        d = np.hypot(ends[:, 0] - goal.position[0], ends[:, 1] - goal.position[1])
        root = self.end(0)
        d_ref = max(math.hypot(root[0] - goal.position[0], root[1] - goal.position[1]), goal.tolerance)
        j = d / d_ref + weights.risk * (1.0 - self.success[nodes]) + weights.social * self.discomfort[nodes]
        if goal.heading is not None:
            error = np.abs(np.remainder(ends[:, 2] - goal.heading + np.pi, 2 * np.pi) - np.pi)
            j = j + weights.rotation * error / np.pi
        return j

    def best(self, nodes: NDArray[np.int64], goal: Goal, weights: Weights, min_success: float,
             lookahead: float | None = None) -> int:
        """The node of least (J) among ``nodes`` with S >= ``min_success`` and, with a
        ``lookahead``, at least that many seconds on or at the goal (module docstring); the root
        when none is. Among nodes of equal (J) the oldest wins, whatever the order of ``nodes``
        (OMPL lists its tree in the order of its nearest-neighbour structure, whose pivots it
        draws from a generator seeded by the clock; equal nodes are common: the rtr chains share
        their first turn)."""
        alive = self._eligible(np.unique(np.asarray(nodes, dtype=np.int64)), goal, min_success, lookahead)
        if alive.size == 0:
            return 0
        return int(alive[int(np.argmin(self.costs(alive, goal, weights)))])

    def _eligible(self, nodes: NDArray[np.int64], goal: Goal, min_success: float,
                  lookahead: float | None) -> NDArray[np.int64]:
        alive = nodes[(nodes > 0) & (self.success[nodes] >= min_success)]
        if lookahead is not None and alive.size:
            ends = np.array([self.end(int(i))[:2] for i in alive]).reshape(-1, 2)
            at_goal = np.hypot(*(ends - goal.position).T) <= goal.tolerance
            alive = alive[(np.asarray(self.time)[alive] >= lookahead - 1e-9) | at_goal]
        return alive

    def safest(self, goal: Goal, weights: Weights, lookahead: float) -> int:
        """With no node alive (module docstring): among the evaluated nodes at least ``lookahead``
        seconds on (the latest ones, if none is), those whose first obstacle node comes latest
        (capped at the lookahead), then with the fewest obstacle nodes, then of the highest
        success, then of the least (J); the root when no node is evaluated."""
        n = self.evaluated
        if n <= 1:
            return 0
        times = np.asarray(self.time[1:n])
        nodes = np.flatnonzero(times >= min(lookahead, float(times.max())) - 1e-9) + 1
        survive = np.minimum(self.doom[nodes], lookahead)
        nodes = nodes[survive >= survive.max()]
        hits = self.hits[nodes]
        nodes = nodes[hits <= hits.min()]
        s = self.success[nodes]
        nodes = nodes[s >= s.max()]
        return int(nodes[int(np.argmin(self.costs(nodes, goal, weights)))])

    def chain(self, node: int) -> list[int]:
        """The ids from the root to ``node``."""
        out = [node]
        while out[-1] != 0:
            out.append(self.parent[out[-1]])
        return out[::-1]

    def branch(self, node: int, goal: Goal, weights: Weights) -> Branch:
        ids = self.chain(node)
        slots = [s for i in ids[1:] for s in self.ends[i]]
        root = self.end(0)
        poses = np.array([root[:3]] + [s[:3] for s in slots], dtype=float)
        commands = np.array([s[3:] for s in slots], dtype=float).reshape(-1, 2)
        cost = float(self.costs(np.array([node]), goal, weights)[0])
        end = self.end(node)
        return Branch(times=np.array([self.time[i] for i in ids]), success=self.success[ids].copy(), cost=cost,
                      distance=float(math.hypot(end[0] - goal.position[0], end[1] - goal.position[1])),
                      commands=commands, poses=poses,
                      node_commands=np.array([self.command[i] for i in ids[1:]], dtype=float).reshape(-1, 2))


def node_collision(static_slots: Array, p_risk: Array) -> Array:
    """P_node = 1 - (1 - P_static,slots) (1 - P_risk) (module docstring), (N,)."""
    return combined_collision(static_slots, np.asarray(p_risk, dtype=float)[:, None])


def capped(p_node: Array, cap: float) -> Array:
    """P_node, with 1 where it exceeds ``cap``: such a node is an obstacle (module docstring)."""
    return np.where(np.asarray(p_node) > cap, 1.0, p_node)
