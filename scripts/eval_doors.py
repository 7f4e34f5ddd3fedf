"""Standard doors (issue 12): out of a corridor through a door on Risk-RRT's plan, in the simulator.

Corridors of 1.5, 1.8 and 2.0 m with one door of 0.8, 0.9 or 1.0 m in the left or the right wall,
the goal 1.5 m beyond the door on its axis (outside the corridor), the default chair (1.2 x 0.7 m,
``qpctl.robots.Unicycle``), seeded starts drawn from a numpy Generator (2 to 4 m before the door
along the corridor, a lateral offset and a heading, the footprint at least ``START_CLEARANCE``
from the walls), each run in ``autonomous`` mode (the planner alone) and in the ``qp`` shared mode
with an ideal user driving to the door's axis on the centre line and then to the goal
(``sim/configs/scenarios/door_riskrrt.yaml`` is one such run). The planner block is the scenario
file's (``sim.planning``).

Per (corridor, door, side, mode): runs, goal reached, runs where the footprint touched (clearance
<= 0), the smallest clearance (the footprint polygon's exact distance to the wall segments and the
door frame, ``sim.geometry``, the run's ``clearance`` column: never the planner's own test), and
the median time to pass the door (the first tick with the whole footprint beyond the door's wall
line, runs that pass), and the footprint's smallest distance to the door wall's line taken as
unbroken (``door_wall_line_min``; negative once the chair is through; the largest over the runs,
``door_wall_line_max_of_runs``, shows whether any run crossed it): the ``qp`` mode's wall barrier
sees the corridor's walls from its features, without the door, and holds that at ``wall_safe``.

``feasible``: the manoeuvre the issue names, computed without the planner: the axle stopped on the
door's axis at the best distance from the wall, a turn in place from along the corridor to facing
out of the door, a straight drive out; its smallest clearance (the same polygon distance, the turn
sampled every 0.25 degrees and the drive every 5 mm, the stop depth searched on a 2 cm grid and
then on a 2 mm grid around the best). A run that fails where that manoeuvre keeps a margin fails
because of the planner.

    python scripts/eval_doors.py [--starts 10] [--seed 0] [--jobs 2] [--modes autonomous qp] [--duration 30] [--table]

(the starts depend on ``--seed`` and ``--starts`` only, so a subset of the modes runs on the same starts)

prints one JSON object (``--table``: a markdown table after it).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from qpctl.robots import Footprint
from sim.config import SCENARIOS, Scenario, load_scenario, validate
from sim.geometry import footprint_world, polygon_segment_distance
from sim.runner import prepare, simulate
from sim.world import World

WIDTHS = (1.5, 1.8, 2.0)  # m, corridors
DOORS = (0.8, 0.9, 1.0)  # m, door widths
SIDES = ("left", "right")
MODES = ("autonomous", "qp")  # the two; qp_mpc on request (--modes qp_mpc)
CHOICES = MODES + ("qp_mpc",)
DOOR_AT = 6.0  # m along the corridor
LENGTH = 12.0  # m, corridor
BEYOND = 1.5  # m, goal past the wall line on the door's axis
BEFORE = (2.0, 4.0)  # m, the start's distance before the door along the corridor
HEADING = 0.3  # rad, the start's heading is drawn within +-HEADING of the corridor's axis
START_CLEARANCE = 0.1  # m, the start footprint's clearance to the walls at least
DURATION = 30.0  # s
BASE = "door_riskrrt"  # the scenario file the runs are built from


def base_scenario() -> tuple[dict, Path]:
    scn, base = load_scenario(SCENARIOS / f"{BASE}.yaml")
    return scn.model_dump(), base


def world_of(width: float, door: float, side: str) -> World:
    spec = validate(Scenario, {"name": "doors", "task": "navigation", "world": {"corridor": {
        "width": width, "length": LENGTH, "doors": [{"side": side, "at": DOOR_AT, "width": door}]}}}, "doors").world
    return World.from_spec(spec)


def clearance(world: World, foot: Footprint, pose) -> float:
    poly = footprint_world(np.asarray(pose, dtype=float), foot.corners())
    return min(polygon_segment_distance(poly, s[:2], s[2:]) for s in world.segments)


def starts(world: World, foot: Footprint, n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """``n`` starts (module docstring), drawn with ``rng`` until the footprint is clear."""
    out = []
    while len(out) < n:
        x = DOOR_AT - rng.uniform(*BEFORE)
        y = rng.uniform(-world.width / 2 + foot.width / 2, world.width / 2 - foot.width / 2)
        th = rng.uniform(-HEADING, HEADING)
        if clearance(world, foot, (x, y, th)) >= START_CLEARANCE:
            out.append((float(x), float(y), float(th)))
    return out


def feasible(world: World, foot: Footprint) -> dict:
    """The stop-turn-drive manoeuvre's smallest clearance at its best stop depth (module docstring)."""
    d = world.doors[0]
    out = -1.0 if d.side == "right" else 1.0  # +y out of a left door

    def margin(depth: float, degrees: float, step: float) -> float:
        """The axle ``depth`` m inside the wall line: the turn sampled every ``degrees``, then the
        drive every ``step`` m until the rear is out."""
        y0 = d.wall_y - out * depth
        turning = min(clearance(world, foot, (d.at, y0, th * out))
                      for th in np.deg2rad(np.arange(0.0, 90.0 + 1e-9, degrees)))
        drive = np.arange(0.0, depth + foot.axle_from_rear + step, step)
        driving = min(clearance(world, foot, (d.at, y0 + out * s, d.normal_heading)) for s in drive)
        return min(turning, driving)

    depths = np.arange(0.0, world.width - foot.width / 2, 0.02)
    coarse = [margin(z, 2.0, 0.02) for z in depths]
    best = float(depths[int(np.argmax(coarse))])
    fine = np.arange(max(best - 0.01, 0.0), best + 0.0101, 0.002)
    margins = [margin(z, 0.25, 0.005) for z in fine]
    k = int(np.argmax(margins))
    return {"stop_depth": round(float(fine[k]), 3), "clearance": round(float(margins[k]), 4)}


def scenario(base: dict, width: float, door: float, side: str, mode: str, start, seed: int,
             duration: float = DURATION) -> Scenario:
    wall_y = width / 2 if side == "left" else -width / 2
    goal = (DOOR_AT, wall_y + (BEYOND if side == "left" else -BEYOND))
    data = {**base, "name": f"doors_{width}_{door}_{side}", "mode": mode, "seed": seed, "duration": duration,
            "world": {"corridor": {"width": width, "length": LENGTH,
                                   "doors": [{"side": side, "at": DOOR_AT, "width": door}]}},
            "robot": {**base["robot"], "start": start},
            "user": {**base["user"], "goal": goal, "route": [(DOOR_AT, 0.0)]},
            "controller": base["controller"]}
    return validate(Scenario, data, "doors")


def time_to_pass(rows: dict, world: World, foot: Footprint) -> float | None:
    """The first time the whole footprint is beyond the door's wall line (out of the corridor)."""
    d = world.doors[0]
    out = 1.0 if d.side == "left" else -1.0
    for t, x, y, th in zip(rows["t"], rows["x"], rows["y"], rows["theta"]):
        corners = footprint_world(np.array([x, y, th]), foot.corners())
        if np.all(out * (corners[:, 1] - d.wall_y) > 0.0):
            return float(t)
    return None


def wall_line_clearance(rows: dict, world: World, foot: Footprint) -> float:
    """The smallest distance of the footprint's corners to the door wall's line, taken as an
    unbroken wall (positive inside the corridor): a chair held at the door's wall line keeps this
    positive."""
    d = world.doors[0]
    inward = -1.0 if d.side == "left" else 1.0
    out = np.inf
    for x, y, th in zip(rows["x"], rows["y"], rows["theta"]):
        corners = footprint_world(np.array([x, y, th]), foot.corners())
        out = min(out, float(np.min(inward * (corners[:, 1] - d.wall_y))))
    return out


def one(job) -> dict:
    base_dir, scn = job
    setup = prepare(scn, Path(base_dir))
    run = simulate(setup)
    m, rows = run.result["metrics"], run.rows
    faults = run.result["faults"]
    return {"reached": bool(m["reached_goal"]), "touched": bool(np.any(rows["clearance"] <= 0.0)),
            "min_clearance": float(np.min(rows["clearance"])),
            "time_to_pass": time_to_pass(rows, setup.world, setup.robot.footprint),
            "violations": int(m["bound_violations"]), "final_pose": run.result["final_pose"],
            "wall_line": wall_line_clearance(rows, setup.world, setup.robot.footprint),
            "faults": faults}


def evaluate(n: int, seed: int, jobs: int, modes: tuple[str, ...] = MODES, duration: float = DURATION) -> dict:
    base, base_dir = base_scenario()
    foot = Footprint()
    rng = np.random.default_rng(seed)
    cases, work = [], []
    for width, door, side in itertools.product(WIDTHS, DOORS, SIDES):
        world = world_of(width, door, side)
        s = starts(world, foot, n, rng)
        for mode in modes:
            cases.append((width, door, side, mode, world if mode == modes[0] else None))
            work += [(str(base_dir), scenario(base, width, door, side, mode, st, seed + i, duration))
                     for i, st in enumerate(s)]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        worlds = [c[4] for c in cases if c[4] is not None]
        manoeuvres = dict(zip(map(id, worlds), pool.map(feasible, worlds, [foot] * len(worlds))))
        results = list(pool.map(one, work, chunksize=1))
    rows, feas = [], {}
    for c, (width, door, side, mode, f) in enumerate(cases):
        if f is not None:
            feas[f"{width}/{door}/{side}"] = manoeuvres[id(f)]
        rs = results[c * n:(c + 1) * n]
        passes = [r["time_to_pass"] for r in rs if r["time_to_pass"] is not None]
        faults: dict[str, int] = {}
        for r in rs:
            for k, v in r["faults"].items():
                faults[k] = faults.get(k, 0) + v
        rows.append({"corridor": width, "door": door, "side": side, "mode": mode, "runs": len(rs),
                     "reached": sum(r["reached"] for r in rs), "touched": sum(r["touched"] for r in rs),
                     "min_clearance": round(min(r["min_clearance"] for r in rs), 4),
                     "passed": len(passes),
                     "time_to_pass_median": round(float(np.median(passes)), 2) if passes else None,
                     "bound_violations": sum(r["violations"] for r in rs), "fault_ticks": faults,
                     "door_wall_line_min": round(min(r["wall_line"] for r in rs), 4),
                     "door_wall_line_max_of_runs": round(max(r["wall_line"] for r in rs), 4)})
    return {"starts": n, "seed": seed, "duration": duration, "planner": base["planner"], "feasible": feas, "rows": rows}


def table(out: dict) -> str:
    head = ("| corridor | door | side | mode | runs | reached | touched | min clearance [m] | "
            "passed | time to pass [s] | manoeuvre clearance [m] | footprint to the door's wall line [m] |")
    lines = [head, "|" + "---|" * 12]
    for r in out["rows"]:
        f = out["feasible"][f"{r['corridor']}/{r['door']}/{r['side']}"]
        lines.append(f"| {r['corridor']} | {r['door']} | {r['side']} | {r['mode']} | {r['runs']} | {r['reached']} | "
                     f"{r['touched']} | {r['min_clearance']:.3f} | {r['passed']} | {r['time_to_pass_median']} | "
                     f"{f['clearance']:.3f} | {r['door_wall_line_max_of_runs']:.3f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--modes", nargs="+", choices=CHOICES, default=list(MODES))
    ap.add_argument("--duration", type=float, default=DURATION, help="seconds a run may take")
    ap.add_argument("--table", action="store_true")
    args = ap.parse_args()
    if args.starts < 1 or args.jobs < 1 or args.seed < 0 or not args.duration > 0:
        ap.error("--starts and --jobs must be >= 1, --seed >= 0 and --duration > 0")
    out = evaluate(args.starts, args.seed, args.jobs, tuple(args.modes), args.duration)
    print(json.dumps(out))
    if args.table:
        print(table(out))


if __name__ == "__main__":
    main()
