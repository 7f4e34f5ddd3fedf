"""Benchmark (not a test): planners crossing real crowds (issue "Risk-RRT", "Real crowds"). Prints one
JSON object; every figure comes from this one run.

Episodes (``planners.crowds``): the chair (``qpctl.robots.Unicycle``: 1.2 x 0.7 m, v in [-0.3, 1.0]
m/s, omega in [-1, 1] rad/s, 0.6 m/s^2, 2 rad/s^2) crosses replayed ETH/UCY pedestrians (the
original 0.4 s annotations under ``--data``, ``planners.crowds.replay``) on each scene's ``ROUTES``,
from rest, within 3 x the straight drive at 1 m/s + 10 s; control at 20 Hz; every planner plans at
its own period with its own budget, in this process (the plan reaches the tracker ceil(budget / dt)
ticks after its snapshot, as from its own process); every planner runs on the same episodes
(``EPISODES`` per scene, drawn from ``SEED``). The people do not react to the chair.

Scenes: ``hotel`` and ``students03`` are the ones the planners' settings were tuned on
(``--tuning`` runs them); the table reports the other three (``REPORTED``), never tuned on.

Planners (``PLANNERS``, the one registry): ``riskrrt`` (``planners.riskrrt.planner`` defaults:
constant-velocity prediction, social costs), ``riskrrt_no_social`` (its ``RiskModel`` without
personal and interaction spaces), ``riskrrt_no_prediction`` (``prediction="frozen"``),
``geometric`` (``planners.geometric``: OMPL RRTConnect on SE2 with people as static obstacles),
``orca`` (``planners.reactive.orca``, RVO2 through pyrvo) and ``social_force``
(``planners.reactive.social_force``).

Per planner: episodes reached (``success``) and reached with no contact; episodes with a contact,
contact events, those with the chair stopped (|v| <= 0.05 m/s), those with a person the recording
has appear less than 2 s before (next to the chair) and those the chair made (it closed the gap at
least as fast as the person, ``planners.crowds.measures``), with the episodes and the share of
episodes that have one of those; the smallest footprint-to-centre
distance to a person (minimum and median over episodes); the mean shares of time with the nearest
person in the intimate (<= 0.45 m) and personal (0.45-1.2 m) zones and inside a walking group's
O-space; time to goal (median over the episodes reached), path length ratio (mean over those), jerk
(mean), time not moving (mean seconds); planning time per cycle (median, p95, max over all cycles).
``planners.crowds.measures`` defines each.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from ompl import util as ou

from planners.base import Planner
from planners.crowds import Loop, Route, Schedule, crossings, load_scene, measure, run
from planners.geometric import GeometricPlanner
from planners.reactive import OrcaPlanner, SocialForcePlanner
from planners.riskrrt import RiskModel
from planners.riskrrt.planner import RiskRRT, RiskRRTConfig

SEED = 20240612
EPISODES = 17
BUDGET = 0.08  # s per cycle for the sampling planners
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eth_ucy" / "original"

# two given points per scene, across its main flow of people (from the trajectories' extents)
ROUTES: dict[str, Route] = {
    "eth": Route((3.0, 0.0), (3.0, 10.0)),
    "hotel": Route((-1.0, -7.0), (4.0, 2.0)),
    "zara01": Route((-6.5, 13.0), (2.0, 13.0)),
    "zara02": Route((-6.5, -2.5), (2.0, -2.5)),
    "students03": Route((-2.5, -3.0), (5.5, 5.0)),
}
TUNED = ("hotel", "students03")
REPORTED = ("eth", "zara01", "zara02")


@dataclass(frozen=True)
class Entry:
    """A registered planner: how to build it from an episode's seed, and its schedule."""

    build: Callable[[int], Planner]
    schedule: Schedule


def _riskrrt(config: RiskRRTConfig) -> Callable[[int], Planner]:
    return lambda seed: RiskRRT(config, rng=np.random.default_rng(seed))


SAMPLING = Schedule(period=0.3, budget=BUDGET)  # the tree's node step (peers.md: 0.3 s)
REACTIVE = Schedule(period=0.1, budget=0.0)
PLANNERS: dict[str, Entry] = {
    "riskrrt": Entry(_riskrrt(RiskRRTConfig()), SAMPLING),
    "riskrrt_no_social": Entry(_riskrrt(RiskRRTConfig(risk=RiskModel(personal=None, interaction=None))), SAMPLING),
    "riskrrt_no_prediction": Entry(_riskrrt(RiskRRTConfig(prediction="frozen")), SAMPLING),
    "geometric": Entry(lambda seed: GeometricPlanner(), SAMPLING),
    "orca": Entry(lambda seed: OrcaPlanner(), REACTIVE),
    "social_force": Entry(lambda seed: SocialForcePlanner(), REACTIVE),
}


def _round(x, digits: int = 4):
    return None if x is None else round(float(x), digits)


def summary(rows: list[dict], plan_seconds: list[float]) -> dict:
    n = len(rows)
    reached = [r for r in rows if r["reached"]]
    times = [r["time_to_goal"] for r in reached]
    ratios = [r["path_length_ratio"] for r in reached if r["path_length_ratio"] is not None]
    mins = [r["min_distance"] for r in rows]
    secs = np.asarray(plan_seconds, dtype=float)
    return {
        "episodes": n,
        "success": len(reached), "success_rate": _round(len(reached) / n, 3),
        "success_without_collision": sum(r["reached"] and r["collisions"] == 0 for r in rows),
        "episodes_with_collision": sum(r["collisions"] > 0 for r in rows),
        "collision_rate": _round(sum(r["collisions"] > 0 for r in rows) / n, 3),
        "collision_events": sum(r["collisions"] for r in rows),
        "collision_events_chair_stopped": sum(r["stopped_collisions"] for r in rows),
        "collision_events_person_appeared": sum(r["sudden_collisions"] for r in rows),
        "episodes_with_collision_while_moving": sum(r["collisions"] > r["stopped_collisions"] for r in rows),
        "collision_events_chair_made": sum(r["chair_collisions"] for r in rows),
        "episodes_with_collision_chair_made": sum(r["chair_collisions"] > 0 for r in rows),
        "collision_rate_chair_made": _round(sum(r["chair_collisions"] > 0 for r in rows) / n, 3),
        "min_distance_m": {"min": _round(min(mins), 3), "median": _round(np.median(mins), 3)},
        "intimate_share_mean": _round(np.mean([r["intimate_share"] for r in rows])),
        "personal_share_mean": _round(np.mean([r["personal_share"] for r in rows])),
        "ospace_share_mean": _round(np.mean([r["ospace_share"] for r in rows])),
        "time_to_goal_s_median": _round(np.median(times), 2) if times else None,
        "path_length_ratio_mean": _round(np.mean(ratios), 3) if ratios else None,
        "jerk_m_s3_mean": _round(np.mean([r["jerk"] for r in rows]), 3),
        "time_not_moving_s_mean": _round(np.mean([r["time_not_moving"] for r in rows]), 2),
        "plan_s_per_cycle": {"median": _round(np.median(secs), 4), "p95": _round(np.percentile(secs, 95), 4),
                             "max": _round(secs.max(), 4), "cycles": int(secs.size)},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA, help="the ETH/UCY original/ folder")
    parser.add_argument("--episodes", type=int, default=EPISODES, help="episodes per scene")
    parser.add_argument("--tuning", action="store_true", help="run the tuning scene(s) instead of the reported")
    parser.add_argument("--scenes", default=None, help="comma-separated scenes (default: the reported ones)")
    parser.add_argument("--planners", default=",".join(PLANNERS), help="comma-separated planners")
    parser.add_argument("--rows", type=Path, default=None, help="also write each episode's measures here (JSON)")
    args = parser.parse_args(argv)
    scenes = args.scenes.split(",") if args.scenes else list(TUNED if args.tuning else REPORTED)
    names = args.planners.split(",")
    bad = [s for s in scenes if s not in ROUTES] + [p for p in names if p not in PLANNERS]
    if bad or args.episodes < 1 or not args.data.is_dir():
        print(f"crowds: unknown scene/planner {bad}, episodes < 1 or no data folder {args.data}", file=sys.stderr)
        return 2
    ou.RNG.setSeed(SEED)  # OMPL's own generator (the geometric planner's), once, before any planning
    loop = Loop()
    started = time.perf_counter()
    rows: dict[str, list[dict]] = {p: [] for p in names}
    seconds: dict[str, list[float]] = {p: [] for p in names}
    per_scene: dict[str, dict] = {}
    for k, scene in enumerate(scenes):
        replay = load_scene(args.data, scene)
        episodes = crossings(replay, ROUTES[scene], args.episodes, np.random.default_rng(SEED + k), loop)
        per_scene[scene] = {p: {"success": 0, "with_collision": 0} for p in names}
        for episode in episodes:
            for name in names:
                entry = PLANNERS[name]
                trace = run(entry.build(episode.seed), entry.schedule, replay, episode, loop)
                m = measure(trace, replay, loop.robot.footprint, tolerance=loop.tolerance)
                rows[name].append({**m.__dict__, "scene": scene, "seed": episode.seed, "t0": episode.t0,
                                   "start": episode.start, "goal": episode.goal})
                seconds[name] += list(trace.plan_seconds)
                per_scene[scene][name]["success"] += int(m.reached)
                per_scene[scene][name]["with_collision"] += int(m.collisions > 0)
        for name in names:
            per_scene[scene][name]["episodes"] = len(episodes)
    report = {
        "benchmark": "crowds", "scenes": scenes, "tuned_on": list(TUNED), "episodes_per_scene": args.episodes,
        "budget_s": BUDGET, "schedules": {p: PLANNERS[p].schedule.__dict__ for p in names},
        "planners": {p: summary(rows[p], seconds[p]) for p in names}, "per_scene": per_scene,
        "wall_s": round(time.perf_counter() - started, 1), "python": platform.python_version(),
    }
    if args.rows is not None:
        args.rows.write_text(json.dumps(rows))
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
