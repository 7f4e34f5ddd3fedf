"""Benchmark (not a test): the Risk-RRT planner (``planners.riskrrt.planner``, defaults, social costs
on). Prints one JSON object; every figure comes from this one run (machine-dependent: the tree grows
for a fixed time budget, so node counts measure this machine's speed).

The world: an open area, the chair at the origin at rest, the goal 8 m ahead; people drawn with a
seeded generator in x in [1, 9], y in [-3, 3], half standing, half walking at 0.3-1.2 m/s in any
direction (tracked as ``tracked_people`` does: 0.1 m, 0.2 m/s).

- ``throughput``: with 0, 5 and 20 people, ``CYCLES`` cycles of an 80 ms budget: tree nodes (one per
  0.3 s node step, each with its risk evaluated) and OMPL vertices (edge ends) per second of cycle,
  per cycle, and the cycle's time (median, p95, max) split into growing, evaluating risks and
  reading the tree. ``trivial``: the same planner, propagator and OMPL set-up with a risk of 0
  everywhere (no evaluation, no bound), the issue's reference; ``ratio_5_over_trivial``.
- ``memory``: the resident-set peak before and after ``MEMORY_CYCLES`` more cycles with 5 people.
- ``seeding``: receding-loop episodes (a cycle every 0.3 s of simulated time, 80 ms budget; the chair
  tracks each plan with ``tracking.KanayamaTracker`` at 20 Hz; ``EPISODES`` seeded crowds of 5
  walkers crossing between (0, 0) and (10, 0), replayed at constant velocity). At every cycle of the
  seeded run the same snapshot is also planned without seeding (same budget), so the chosen
  branches compare at the same state: mean J and S of each, and the share of cycles where seeding
  gives the lower J; and where the chosen branch ended (last branch, tree, fan, turn, rtr, stop). Closed-loop
  outcomes of both variants (each its own run): goals reached within 40 s, episodes with a contact
  (footprint within a person's 0.25 m disc; the walkers do not react, so a contact can be theirs),
  those where the chair was moving (|v| > 0.05 m/s) at a contact, time to goal.
- ``process``: RiskRRT in a ``planners.process.PlannerProcess`` under a 20 Hz loop on the real
  clock, a snapshot every 0.1 s: the time from a snapshot's submission to its plan reaching the sink
  (median, p95), and the longest submit or poll call.
"""

from __future__ import annotations

import json
import math
import platform
import resource
import time
from functools import partial

import numpy as np

from planners.process import PlannerProcess
from planners.riskrrt import tracked_people
from planners.riskrrt.planner import RiskRRT, RiskRRTConfig
from planners.riskrrt.tracking import KanayamaTracker
from qpctl.robots import Footprint, Unicycle

SEED = 20240611
BUDGET = 0.08
CYCLES = 15
MEMORY_CYCLES = 500
EPISODES = 6
CYCLE = 0.3  # s of simulated time between plans
TICK = 0.05
GOAL = np.array([10.0, 0.0])


class Trivial(RiskRRT):
    """The same planner with no risk: every node has P_node = 0 and the bound is 1."""

    def _risk(self, scene, poses, times, slots):
        return np.zeros(len(poses)), np.zeros(len(poses))

    def solve(self, state, goal, snapshot, budget, iterations=None):
        return super().solve(state, goal, {"t": snapshot["t"]}, budget, iterations)


def crowd(rng: np.random.Generator, n: int):
    """People in the benchmark area: half standing, half walking (module docstring)."""
    poses = np.column_stack([rng.uniform(1, 9, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n)])
    speed = np.where(np.arange(n) % 2 == 1, rng.uniform(0.3, 1.2, n), 0.0)
    velocities = speed[:, None] * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    return tracked_people(poses, velocities)


def stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"median": round(float(np.median(v)), 4), "p95": round(float(np.percentile(v, 95)), 4),
            "max": round(float(v.max()), 4)}


def throughput(planner: RiskRRT, people, cycles: int) -> dict:
    nodes, vertices, total, grow, evaluate, read = [], [], [], [], [], []
    for _ in range(cycles):
        c = planner.solve([0.0, 0.0, 0.0], [8.0, 0.0], {"t": 0.0, "people": people}, BUDGET)
        nodes.append(len(planner._table) - 1)
        vertices.append(c.nodes)
        total.append(c.total_s), grow.append(c.grow_s), evaluate.append(c.evaluate_s), read.append(c.read_s)
    seconds = float(np.sum(total))
    return {"people": people.count, "nodes_per_s": round(float(np.sum(nodes)) / seconds),
            "vertices_per_s": round(float(np.sum(vertices)) / seconds),
            "nodes_per_cycle": stats(nodes), "cycle_s": stats(total),
            "share": {name: round(float(np.sum(part)) / seconds, 3)
                      for name, part in (("grow", grow), ("evaluate", evaluate), ("read", read))}}


def walkers(rng: np.random.Generator, n: int = 5):
    """People crossing the chair's line (0, 0)-(10, 0): start 2-4 m to a side, walk across."""
    x = rng.uniform(2.0, 9.0, n)
    side = rng.choice([-1.0, 1.0], n)
    y = side * rng.uniform(2.0, 4.0, n)
    speed = rng.uniform(0.4, 1.2, n)
    heading = -side * np.pi / 2 + rng.uniform(-0.5, 0.5, n)
    return np.column_stack([x, y, heading]), speed[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])


def contact(pose, people_xy, footprint: Footprint) -> tuple[bool, float]:
    """Whether the footprint meets a 0.25 m body disc, and the smallest footprint-centre distance."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    corners = footprint.corners()
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    rel = people_xy - pose[:2]
    local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
    gap = np.maximum(np.maximum(lo - local, local - hi), 0.0)
    d = np.hypot(gap[:, 0], gap[:, 1])
    return bool(np.any(d < 0.25)), float(d.min()) if d.size else math.inf


def episode(seed: int, seeded: bool, twin: RiskRRT | None = None) -> dict:
    rng = np.random.default_rng(seed)
    p0, vel = walkers(rng)
    planner = RiskRRT(RiskRRTConfig(seed_branch=seeded), rng=np.random.default_rng(seed + 1))
    robot, tracker = Unicycle(), KanayamaTracker()
    pose, u, t = np.zeros(3), np.zeros(2), 0.0
    rows, hit, moving_hit, closest, reached = [], False, False, math.inf, None
    while t < 40.0 and reached is None:
        now = p0[:, :2] + t * vel
        snapshot = {"t": t, "people": tracked_people(np.column_stack([now, p0[:, 2]]), vel)}
        state = np.concatenate([pose, u])
        cycle = planner.solve(state, GOAL, snapshot, BUDGET)
        row = {"J": cycle.branch.cost, "S": float(cycle.branch.success[-1]), "chosen": cycle.chosen}
        if twin is not None:
            other = twin.solve(state, GOAL, snapshot, BUDGET)
            row.update(J_unseeded=other.branch.cost, S_unseeded=float(other.branch.success[-1]))
        rows.append(row)
        tracker.plan = cycle.plan
        for _ in range(int(round(CYCLE / TICK))):
            u = tracker.command(pose, t, u, TICK)[0]
            pose = robot.integrate(pose, u, TICK)
            t += TICK
            touch, d = contact(pose, p0[:, :2] + t * vel, robot.footprint)
            hit, closest = hit or touch, min(closest, d)
            moving_hit = moving_hit or (touch and abs(u[0]) > 0.05)
            if np.hypot(*(pose[:2] - GOAL)) < 0.5:
                reached = t
                break
    return {"rows": rows, "reached": reached, "contact": hit, "moving_contact": moving_hit, "closest": closest}


def seeding() -> dict:
    paired, outcomes = [], {True: [], False: []}
    for k in range(EPISODES):
        twin = RiskRRT(RiskRRTConfig(seed_branch=False), rng=np.random.default_rng(SEED + 7 * k))
        run = episode(SEED + k, True, twin)
        paired += run["rows"]
        outcomes[True].append(run)
        outcomes[False].append(episode(SEED + k, False))
    j, j0 = np.array([r["J"] for r in paired]), np.array([r["J_unseeded"] for r in paired])
    s, s0 = np.array([r["S"] for r in paired]), np.array([r["S_unseeded"] for r in paired])
    chosen = [r["chosen"] for r in paired]

    def outcome(runs):
        times = [r["reached"] for r in runs if r["reached"] is not None]
        return {"reached": len(times), "episodes": len(runs), "with_contact": sum(r["contact"] for r in runs),
                "with_contact_while_moving": sum(r["moving_contact"] for r in runs),
                "time_to_goal_median_s": round(float(np.median(times)), 2) if times else None,
                "closest_m_median": round(float(np.median([r["closest"] for r in runs])), 3)}

    return {"cycles": len(paired),
            "paired": {"J_seeded_mean": round(float(j.mean()), 4), "J_unseeded_mean": round(float(j0.mean()), 4),
                       "S_seeded_mean": round(float(s.mean()), 4), "S_unseeded_mean": round(float(s0.mean()), 4),
                       "seeded_lower_J_share": round(float(np.mean(j < j0 - 1e-9)), 3),
                       "equal_J_share": round(float(np.mean(np.abs(j - j0) <= 1e-9)), 3)},
            "chosen_share": {kind: round(chosen.count(kind) / len(chosen), 3)
                             for kind in ("last branch", "tree", "fan", "turn", "rtr", "stop", "root")},
            "closed_loop": {"seeded": outcome(outcomes[True]), "unseeded": outcome(outcomes[False])}}


def process_latency() -> dict:
    factory = partial(RiskRRT, RiskRRTConfig(), rng=np.random.default_rng(SEED))
    people = crowd(np.random.default_rng(SEED), 5)
    proc = PlannerProcess(factory, "riskrrt", time.monotonic(), max_age=1.0, hang_after=2.0)
    try:
        sent: dict[float, float] = {}
        latency, slowest, k = [], 0.0, 0
        deadline = time.monotonic() + 60.0
        while len(latency) < 30 and time.monotonic() < deadline:
            now = time.monotonic()
            started = time.perf_counter()
            if k % 2 == 0:
                proc.submit(np.zeros(3), [8.0, 0.0], {"t": now, "people": people}, BUDGET, now)
                sent[now] = now
            faults = proc.poll(now)
            slowest = max(slowest, time.perf_counter() - started)
            plan = proc.sink.plan
            if plan is not None and plan.t0 in sent:
                latency.append(time.monotonic() - sent.pop(plan.t0))
            assert not faults, faults
            k += 1
            time.sleep(0.05)
        return {"snapshot_to_plan_s": stats(latency), "samples": len(latency),
                "longest_call_s": round(slowest, 4)}
    finally:
        proc.close()


def maxrss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    rng = np.random.default_rng(SEED)
    config = RiskRRTConfig(seed_branch=False)
    planner = RiskRRT(config, rng=np.random.default_rng(SEED))
    by_people = {n: throughput(planner, crowd(rng, n), CYCLES) for n in (0, 5, 20)}
    trivial = throughput(Trivial(config, rng=np.random.default_rng(SEED)), crowd(rng, 5), CYCLES)
    before = maxrss_mb()
    throughput(planner, crowd(rng, 5), MEMORY_CYCLES)
    report = {
        "benchmark": "riskrrt", "budget_s": BUDGET,
        "throughput": {"people_0": by_people[0], "people_5": by_people[5], "people_20": by_people[20],
                       "trivial": trivial,
                       "ratio_5_over_trivial": round(by_people[5]["nodes_per_s"] / trivial["nodes_per_s"], 3)},
        "memory": {"maxrss_mb_before": round(before, 1), "maxrss_mb_after": round(maxrss_mb(), 1),
                   "cycles": MEMORY_CYCLES},
        "seeding": seeding(),
        "process": process_latency(),
        "python": platform.python_version(), "numpy": np.__version__,
    }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
