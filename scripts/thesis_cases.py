"""Long evaluation of the thesis's simulated cases (3.2.4, 3.3.4, 4.1, 4.2.3), printed laws
against the corrected defaults, in true geometry. Writes a figure per run into OUT and prints
one JSON object with the figures quoted in the issue notes.

    python scripts/thesis_cases.py [OUT] [--seeds N]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sim.config import CONFIGS
from sim.report import plot
from sim.runner import run_variant

SCENARIOS = CONFIGS / "scenarios"
IDEAL_TRACKER = {"door_right": {"l": 0.0, "w": 0.0, "h": 0.5, "theta": -0.8, "fov_deg": 360}}


def run(name: str, out: Path | None, tag: str, controller=None, user=None, seed=None, robot=None):
    r = run_variant(SCENARIOS / f"{name}.yaml", controller, user, robot, seed)
    if out is not None:
        plot(r, out / f"{name}_{tag}")
    return r


def settle_time(t, ok):
    bad = np.nonzero(~ok)[0]
    if not bad.size:
        return float(t[0])
    return None if bad[-1] + 1 >= len(t) else float(t[bad[-1] + 1])


def corridor_cases(out):
    res = {}
    for name in ("corridor_3_2_4_case1", "corridor_3_2_4_case2", "corridor_3_2_4_case2_calib"):
        for printed in (True, False):
            r = run(name, out, "printed" if printed else "corrected", {"printed_laws": printed}).rows
            ok = (np.abs(r["y"]) <= 0.03) & (np.abs(r["theta"]) <= 0.02)
            res[f"{name}/{'printed' if printed else 'corrected'}"] = {
                "final_offset_m": round(float(r["y"][-1]), 4), "final_heading_rad": round(float(r["theta"][-1]), 4),
                "final_x_f": round(float(r["x_f"][-1]), 4), "final_theta_m": round(float(r["theta_m"][-1]), 4),
                "centred_from_s": settle_time(r["t"], ok),
            }
    return res


def doorway_cases(out):
    res = {}
    for name in ("doorway_3_3_4_case1", "doorway_3_3_4_case2", "doorway_3_3_4_case2_calib"):
        for printed in (True, False):
            run_ = run(name, out, "printed" if printed else "corrected", {"printed_laws": printed})
            r, m = run_.rows, run_.result["metrics"]
            branch = r["circular"] > 0
            marks = [0] + list(np.nonzero(branch[1:] & ~branch[:-1])[0] + 1) + [len(r["t"])]
            err = np.abs(r["phi_error"])
            settle = []
            for a, b in zip(marks[:-1], marks[1:]):
                ts = settle_time(r["t"][a:b], err[a:b] < 0.01)
                settle.append(None if ts is None else round(ts - float(r["t"][a]), 2))
            res[f"{name}/{'printed' if printed else 'corrected'}"] = {
                "door_passed": m["door_passed"], "final_heading_error_rad": round(m["final_heading_error"], 4),
                "min_r_m": round(m["min_r"], 4), "min_door_clearance_m": round(m["min_door_clearance"], 4),
                "collisions": m["collisions"], "switch_s": [round(float(r["t"][i]), 2) for i in marks[1:-1]],
                "error_settles_after_s": settle,
            }
    for name in ("doorway_4_2_3_case1", "doorway_4_2_3_case2"):
        for printed in (True, False):
            run_ = run(name, out, "printed" if printed else "corrected", {"printed_laws": printed},
                       robot={"cameras": IDEAL_TRACKER} if printed else None)
            r, m = run_.rows, run_.result["metrics"]
            res[f"{name}/{'printed' if printed else 'corrected'}"] = {
                "door_passed": m["door_passed"], "min_r_m": round(float(np.nanmin(r["r_true"])), 4),
                "collisions": m["collisions"], "final_alpha": round(float(r["alpha"][-1]), 4),
                "final_alpha_I": round(float(r["alpha_I"][-1]), 4),
                "max_step_v": round(float(np.max(np.abs(np.diff(r["v_blend"])))), 4),
                "max_step_omega": round(float(np.max(np.abs(np.diff(r["omega_blend"])))), 4),
                "final_pose": [round(v, 3) for v in run_.result["final_pose"]],
            }
    return res


def assisted_corridor(out, seeds: int):
    users = [("drift_-0.3", {"model": "drift", "params": {"omega": -0.3}}, 0),
             ("drift_+0.3", {"model": "drift", "params": {"omega": 0.3}}, 0),
             ("drift_-0.8", {"model": "drift", "params": {"omega": -0.8}}, 0)]
    users += [(f"jerky_{s}", {"model": "jerky", "params": {}}, s) for s in range(seeds)]
    variants = {"default": {}, "plain_inverse": {"corridor_assist": {"plain_inverse": True}},
                "euclidean_metric": {"corridor_assist": {"metric": [1.0, 1.0]}},
                "thesis_margins": {"corridor_assist": {"margins_from_footprint": False, "margin_act": 0.3}}}
    res = {}
    for vname, ctrl in variants.items():
        rows = []
        for uname, user, seed in users:
            run_ = run("assisted_corridor_drift", out if vname == "default" and seed < 2 else None, f"{vname}_{uname}",
                       ctrl, user, seed)
            r, m = run_.rows, run_.result["metrics"]
            F = np.hypot(r["f_x"], r["f_y"])
            rows.append({
                "user": uname, "min_clearance_m": round(m["min_clearance"], 4), "collisions": m["collisions"],
                "distance_m": round(float(r["x"][-1] - r["x"][0]), 2),
                "max_correction_step_v": round(float(np.max(np.abs(np.diff(r["v_blend"] - r["v_op"])))), 4),
                "max_correction_step_omega": round(float(np.max(np.abs(np.diff(r["omega_blend"] - r["omega_op"])))), 4),
                "max_command_step_omega": round(float(np.max(np.abs(np.diff(r["omega_blend"])))), 4),
                "max_force_N": round(float(F.max()), 3), "clamped_ticks": m["clamped_ticks"],
            })
        res[vname] = rows
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", nargs="?", type=Path, default=Path("out/thesis_cases"))
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    print(json.dumps({"corridor_3_2_4": corridor_cases(args.out), "doorway": doorway_cases(args.out),
                      "assisted_corridor_4_1": assisted_corridor(args.out, args.seeds)}, indent=1))


if __name__ == "__main__":
    main()
