"""Through a door on the route follower's v_r, no planner (issue 12): the navigation ``qp`` mode's
wall barrier alone decides whether the chair passes or stops short of the frame.

``door_riskrrt`` without its planner block: the ideal user and the route follower drive from
(2, 0, 0) to the door's axis on the centre line, then to the goal 1.5 m beyond the door's wall
line, turning while they drive. Corridors of 1.5, 1.8 and 2.0 m, doors of 0.8, 0.9 and 1.0 m at
x = 5 m in either wall, one run each. Per run: the goal reached, the contacts (the footprint
polygon's exact distance to the wall segments, ``sim.geometry``) and the smallest clearance.

    python scripts/eval_door_route.py [--mode qp]

prints one JSON object.
"""

from __future__ import annotations

import argparse
import itertools
import json

from sim.config import Scenario, load_scenario, validate
from sim.runner import prepare, simulate

WIDTHS = (1.5, 1.8, 2.0)  # m, corridors
DOORS = (0.8, 0.9, 1.0)  # m, door widths
SIDES = ("left", "right")
BEYOND = 1.5  # m past the door's wall line, on its axis


def run(base_data: dict, base, width: float, door: float, side: str, mode: str) -> dict:
    data = {**base_data, "name": f"door_route_{width}_{door}_{side}", "mode": mode, "planner": None}
    data["world"] = {**data["world"], "corridor": {**data["world"]["corridor"], "width": width,
                                                   "doors": [{"side": side, "at": 5.0, "width": door}]}}
    far = width / 2 + BEYOND
    data["user"] = {**data["user"], "goal": [5.0, far if side == "left" else -far]}
    m = simulate(prepare(validate(Scenario, data, "door_route"), base)).result["metrics"]
    return {"corridor": width, "door": door, "side": side, "reached": bool(m["reached_goal"]),
            "collisions": int(m["collisions"]), "min_clearance": round(float(m["min_clearance"]), 4)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", default="qp")
    args = ap.parse_args()
    scn, base = load_scenario("door_riskrrt")
    data = scn.model_dump(mode="json")
    rows = [run(data, base, w, d, s, args.mode) for w, d, s in itertools.product(WIDTHS, DOORS, SIDES)]
    print(json.dumps({"mode": args.mode, "rows": rows, "reached": sum(r["reached"] for r in rows),
                      "touched": sum(r["collisions"] > 0 for r in rows)}))


if __name__ == "__main__":
    main()
