"""Group joining (chapter 6) in true geometry: Table 6.1 again and the robustness runs of 6.5.

Prints one JSON object:

* ``table_6_1``: 12 seeded starts 3-6 m from the O-space centre (not behind the group, any
  heading) around a two-person side-by-side group, for the default law (orbit), (6.13) with
  the corrections (stack) and (6.13) as printed (printed): per law the number that join (final
  reference point within 0.1 m of the meeting point, facing V_i within 5 degrees), the mean /
  low / high / std of the final |Z_h - Z_h*|, |X_h - X_h*|, |L_h - L_h*| next to the thesis's,
  O-space entries, whether the group stayed in the laser's view after the initial turn, runs
  that diverged (ended farther from C than they started) and runs the printed ramps cannot run;
* ``starts_100``: 100 seeded starts for 2-, 3- and 4-person groups (default law): success rate
  and the distribution of final errors and path lengths;
* ``gains``: lambda = 0.01, 0.1, 1 from case I's start (6.5.2), time to join;
* ``moving_group``: 6.5.3's group walking at 0.1 m/s at -135 degrees, final distance to the
  moving meeting point;
* ``walkers``: 6.5.3's second scenario on seeded variants (walkers' phases, chair's start):
  the QP form with distance constraints against the autonomous law with a reactive slow-down;
* ``by_wall``: the pair facing a wall 3.25 m away (group_by_wall.yaml), from seeded starts
  inside the 6.5 m hall: the autonomous law against the QP form with the laser's wall rows,
  runs that touch a wall, that join, and the smallest wall clearance.

    OPENBLAS_NUM_THREADS=1 python scripts/group_joining.py [--quick]

``--quick`` runs 2 of the 12 starts, 5 of the 100, 2 walker seeds and 2 starts by the wall (a smoke
test).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from qpctl.fformation import fformation, meeting_point
from sim.config import CONFIGS, load_laser, load_robot, load_scenario
from sim.geometry import footprint_world
from sim.humans import join_clearance, starts_around
from sim.runner import Run, prepare, simulate

SCENARIOS = CONFIGS / "scenarios"
THESIS_TABLE_6_1 = {"z": 0.091, "x": 0.066, "l": 0.089}  # mean final errors [m], Table 6.1


def run(name: str, start=None, law: str = "orbit", lam: float = 0.1, mode: str = "autonomous",
        duration: float | None = None, people=None, controller: dict | None = None) -> Run:
    scn, base = load_scenario(SCENARIOS / f"{name}.yaml")
    gj = {**scn.controller.get("group_joining", {}), "law": law, "lam": lam, **(controller or {})}
    update: dict = {"mode": mode, "controller": {**scn.controller, "group_joining": gj}}
    if start is not None:
        update["robot"] = scn.robot.model_copy(update={"start": tuple(float(s) for s in start)})
    if duration is not None:
        update["duration"] = duration
    if people is not None:
        update["world"] = scn.world.model_copy(update={"people": people})
    return simulate(prepare(scn.model_copy(update=update), base))


def group_starts(name: str, n: int, seed: int) -> np.ndarray:
    """Seeded starts around the scenario's group (sim.humans.starts_around)."""
    scn, base = load_scenario(SCENARIOS / f"{name}.yaml")
    robot, *_ = load_robot(scn.robot, base)
    laser, _ = load_laser(scn.robot, base)
    f = fformation(np.array(scn.world.groups[0].members))
    mp = meeting_point(f, clearance=join_clearance(robot.footprint), mount=laser)
    return starts_around(f, mp, np.random.default_rng(seed), n)


def stats(values) -> dict | None:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if not v.size:
        return None
    return {"mean": float(v.mean()), "low": float(v.min()), "high": float(v.max()), "std": float(v.std()),
            "p50": float(np.median(v)), "p90": float(np.percentile(v, 90))}


def summary(runs: list[Run], starts: np.ndarray, centre: np.ndarray) -> dict:
    m = [r.result["metrics"] for r in runs]
    faults = [r.result["faults"] for r in runs]
    ran = [k for k, f in enumerate(faults) if "group_ramps_undefined" not in f]
    final = np.array([r.result["final_pose"][:2] for r in runs])
    start_d = np.hypot(*(starts[:, :2] - centre).T)
    final_d = np.hypot(*(final - centre).T)
    return {
        "runs": len(runs),
        "joined": int(sum(x["joined"] for x in m)),
        "success_rate": float(np.mean([x["joined"] for x in m])),
        "ramps_undefined": len(runs) - len(ran),
        "diverged": int(sum(final_d[k] > start_d[k] for k in ran)),
        "z_error": stats(m[k]["z_error"] for k in ran),
        "x_error": stats(m[k]["x_error"] for k in ran),
        "l_error": stats(m[k]["l_error"] for k in ran),
        "meeting_error": stats(m[k]["meeting_error"] for k in ran),
        "facing_error_deg": stats(m[k]["facing_error_deg"] for k in ran),
        "path_length": stats(m[k]["path_length"] for k in ran),
        "time_to_join": stats(x["time_to_join"] for x in m),
        "o_space_entries": int(sum(x["o_space_entries"] for x in m)),
        "intimate_entries": int(sum(x["intimate_entries"] for x in m)),
        "collisions": int(sum(x["collisions"] for x in m)),
        "in_view_after_turn": int(sum(x["in_view_after_turn"] for x in m)),
    }


def centre_of(name: str) -> np.ndarray:
    scn, _ = load_scenario(SCENARIOS / f"{name}.yaml")
    return fformation(np.array(scn.world.groups[0].members)).o_center


def table_6_1(n: int) -> dict:
    starts = group_starts("group_pair", 12, seed=61)[:n]
    c = centre_of("group_pair")
    out = {"starts": starts.round(3).tolist(), "thesis_mean": THESIS_TABLE_6_1,
           "o_space_radius": "largest circle about C that no member's 0.25 m body disc enters (qpctl.fformation)"}
    for law in ("orbit", "stack", "printed"):
        runs = [run("group_pair", s, law=law, duration=120.0) for s in starts]
        out[law] = summary(runs, starts, c)
        out[law]["per_run"] = [{k: r.result["metrics"][k] for k in ("joined", "meeting_error", "facing_error_deg",
                                                                   "z_error", "x_error", "l_error", "o_space_entries")}
                               | {"faults": sorted(r.result["faults"])} for r in runs]
    o = out["orbit"]
    out["half_thesis_met"] = bool(all(o[f"{k}_error"]["mean"] <= THESIS_TABLE_6_1[k] / 2 for k in "zxl"))
    return out


def starts_100(n: int) -> dict:
    out = {}
    for name, label in (("group_pair", "2"), ("group_three", "3"), ("group_four", "4")):
        starts = group_starts(name, 100, seed=100 + int(label))[:n]
        runs = [run(name, s, duration=120.0) for s in starts]
        out[label] = summary(runs, starts, centre_of(name))
    return out


def gains() -> dict:
    out = {}
    for lam, duration in ((0.01, 1000.0), (0.1, 150.0), (1.0, 60.0)):
        m = run("group_pair", lam=lam, duration=duration).result["metrics"]
        out[str(lam)] = {k: m[k] for k in ("joined", "time_to_join", "meeting_error", "facing_error_deg",
                                           "o_space_entries", "path_length")}
    return out


def moving_group() -> dict:
    m = run("group_moving").result["metrics"]
    return {k: m[k] for k in ("meeting_error", "facing_error_deg", "o_space_entries", "min_distance_people",
                              "collisions", "path_length")} | {"below_0_3_m": m["meeting_error"] < 0.3}


def walker_variant(seed: int) -> tuple[list, list]:
    """The walkers of group_walkers.yaml with their paths shifted along themselves by up to
    +-2 m (their timing), and the chair's start moved by up to +-1 m sideways."""
    scn, _ = load_scenario(SCENARIOS / "group_walkers.yaml")
    rng = np.random.default_rng(seed)
    people = []
    for p in scn.world.people:
        path = np.array(p.path)
        d = (path[1] - path[0]) / np.hypot(*(path[1] - path[0]))
        people.append(p.model_copy(update={"path": [tuple(q) for q in path + rng.uniform(-2.0, 2.0) * d]}))
    start = np.array(scn.robot.start) + [rng.uniform(-1.0, 1.0), 0.0, 0.0]
    return people, start.tolist()


def walkers(n: int) -> dict:
    out = {}
    for mode in ("qp", "autonomous"):
        res = []
        for seed in range(n):
            people, start = walker_variant(seed)
            m = run("group_walkers", start, mode=mode, people=people).result["metrics"]
            res.append({k: m[k] for k in ("collisions", "intimate_entries", "min_distance_people",
                                          "social_encroachments", "joined", "meeting_error", "o_space_entries")})
        out["qp (distance constraints)" if mode == "qp" else "autonomous + reactive slow-down"] = {
            "collisions": sum(r["collisions"] for r in res),
            "intimate_entries": sum(r["intimate_entries"] for r in res),
            "min_distance_people": min(r["min_distance_people"] for r in res),
            "social_encroachments": sum(r["social_encroachments"] for r in res),
            "joined": sum(r["joined"] for r in res),
            "per_seed": res,
        }
    return out


def hall_starts(n: int, seed: int, margin: float = 0.1) -> np.ndarray:
    """Seeded starts around group_by_wall's pair whose footprint is inside the hall, ``margin``
    from both walls."""
    scn, base = load_scenario(SCENARIOS / "group_by_wall.yaml")
    robot, *_ = load_robot(scn.robot, base)
    half = scn.world.corridor.width / 2
    starts = group_starts("group_by_wall", 20 * n, seed)
    inside = [s for s in starts if np.all(np.abs(footprint_world(s, robot.footprint.corners())[:, 1]) <= half - margin)]
    return np.array(inside[:n])


def by_wall(n: int) -> dict:
    starts = hall_starts(n, seed=65)
    out = {"starts": starts.round(3).tolist()}
    for mode in ("autonomous", "qp"):
        m = [run("group_by_wall", s, mode=mode, duration=120.0).result["metrics"] for s in starts]
        out[mode] = {"runs": len(m), "touch_a_wall": int(sum(x["min_clearance"] <= 0.0 for x in m)),
                     "joined": int(sum(x["joined"] for x in m)),
                     "min_clearance": float(min(x["min_clearance"] for x in m)),
                     "time_to_join": stats(x["time_to_join"] for x in m),
                     "o_space_entries": int(sum(x["o_space_entries"] for x in m)),
                     "per_run": [{k: x[k] for k in ("joined", "min_clearance", "time_to_join", "collisions")} for x in m]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    q = args.quick
    result = {
        "table_6_1": table_6_1(2 if q else 12),
        "starts_100": starts_100(5 if q else 100),
        "gains": gains(),
        "moving_group": moving_group(),
        "walkers": walkers(2 if q else 10),
        "by_wall": by_wall(2 if q else 20),
    }
    print(json.dumps(result, default=float))


if __name__ == "__main__":
    main()
