"""Corridor boundaries and doorpost feet on rendered frames with and without skirting boards.

A skirting board darker than the wall puts a strong edge at its top, a board's height above the
wall/floor line. Taken for the boundary, that edge tilts theta_l and theta_r (both steeper: for a
line at height z, tan(theta) = o / ((h - z) cos psi)) and so theta_m (3.7); taken for a
doorpost's foot, it leaves phi_d (3.16) right and makes r (3.17) too long by h / (h - z).

For each board kind of :data:`sim.camera_sim.SKIRTINGS` (none, dark, light; heights 5-15 cm)
this renders ``--frames`` cases of scripts/eval_rendered.py (the same scenes, poses and cameras;
each case its own seed, so the three kinds see the same corridors) and reports:

* corridor camera: |theta_m error| percentiles (50, 90, 95) [deg], the signed median of the
  theta_l and theta_r errors (a board's top shows as theta_l too large and theta_r too small),
  and the share found;
* door camera: every detection matched to a true doorpost by bearing (within
  ``MATCH_DEG``), the relative r error (r_found - r) / r over the near ones (true r < 6 m):
  median and 90th percentile of its magnitude, and how many are over 5 % (long feet, on a
  board's top), plus the detections matching no doorpost.

``--naive-boundaries`` runs the corridor cameras' boundary search without its plinth band and
its preference for the lower line (perception.corridor.PLINTH, PREFER_LOWER): what a dark
board's top does to a search that takes the strongest line through the vanishing point.
Prints one JSON object.

    OPENBLAS_NUM_THREADS=1 python scripts/eval_skirting.py --frames 100
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np

from sim.camera_sim import SKIRTINGS


def _sibling(name: str):
    """The script ``name`` of this folder as a module (scripts/ is not a package)."""
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
    return sys.modules[name]


ER = _sibling("eval_rendered")

MATCH_DEG = 1.0  # a detection within this bearing of a true doorpost is that doorpost
NEAR = 6.0  # [m] the doorposts the doorway task acts on (the "near" detections)
LONG = 0.05  # a relative r error above this is a foot off the floor


def corridor_row(case: dict) -> dict:
    """The corridor errors of one rendered case (eval_rendered.corridor_case)."""
    fr, res = case["frame"], case["result"]
    row = {"found": bool(res.valid)}
    if res.valid and fr.corridor.valid:
        row.update(theta_m=float(np.rad2deg(res.theta_m - fr.corridor.theta_m)),
                   theta_l=float(np.rad2deg(res.theta_l - fr.theta_l)),
                   theta_r=float(np.rad2deg(res.theta_r - fr.theta_r)))
    return row


def door_rows(case: dict) -> list[dict]:
    """Every detection of one door case, matched to a true doorpost by bearing."""
    fr = case["frame"]
    truth = [(i, f) for i, f in enumerate(fr.doorposts) if f.valid and fr.post_in_view[i]]
    rows = []
    for p in case["posts"]:
        f = p.feature
        cand = [(abs(f.phi_d - g.phi_d), g) for _, g in truth]
        d, g = min(cand, key=lambda t: t[0], default=(np.inf, None))
        if g is None or d > np.deg2rad(MATCH_DEG):
            rows.append({"matched": False, "confidence": f.confidence})
            continue
        rows.append({"matched": True, "r_true": g.r, "r_rel": (f.r - g.r) / g.r,
                     "phi_deg": float(np.rad2deg(f.phi_d - g.phi_d)), "confidence": f.confidence})
    return rows


def _pct(v: list[float], q: float) -> float | None:
    return float(np.percentile(v, q)) if v else None


def summarise(corr: list[dict], door: list[dict], frames: int) -> dict:
    tm = [abs(r["theta_m"]) for r in corr if "theta_m" in r]
    near = [r for r in door if r["matched"] and r["r_true"] < NEAR]
    rel = [abs(r["r_rel"]) for r in near]
    long = [r for r in near if r["r_rel"] > LONG]
    return {
        "corridor_found": float(np.mean([r["found"] for r in corr])),
        "theta_m_abs_err_deg": {"p50": _pct(tm, 50), "p90": _pct(tm, 90), "p95": _pct(tm, 95)},
        "theta_l_median_err_deg": _pct([r["theta_l"] for r in corr if "theta_l" in r], 50),
        "theta_r_median_err_deg": _pct([r["theta_r"] for r in corr if "theta_r" in r], 50),
        "doorpost_near_detections": len(near),
        "doorpost_r_rel_err": {"p50": _pct(rel, 50), "p90": _pct(rel, 90), "max": max(rel) if rel else None},
        "doorpost_near_long_over_5pct": len(long),
        "doorpost_long_median_confidence": _pct([r["confidence"] for r in long], 50),
        "doorpost_phi_abs_err_deg_p90": _pct([abs(r["phi_deg"]) for r in near], 90),
        "doorpost_unmatched": sum(not r["matched"] for r in door),
        "door_frames": frames,
    }


NAIVE = {"plinth": 0.0, "prefer_lower": 1.01}  # no plinth band, never a weaker lower line


def evaluate(frames: int, seed: int, boundary_kw: dict | None = None) -> dict:
    corr_mount, door_mount = ER.load_mount("corridor_4_1_5.yaml"), ER.load_mount("door_right_3_4_1.yaml")
    out = {}
    for kind in SKIRTINGS:
        corr, door = [], []
        for k in range(frames):
            # the same case seed for every kind: the boards are the only difference
            rng = np.random.default_rng([seed, k])
            scene, door_x = ER.sample_scene(rng)
            corr.append(corridor_row(ER.corridor_case(rng, scene, corr_mount, False, kind, **(boundary_kw or {}))))
            door += door_rows(ER.door_case(rng, scene, door_x, door_mount, False, kind))
        out[kind] = summarise(corr, door, frames)
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100, help="cases per board kind")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--naive-boundaries", action="store_true", help="boundary search without plinth band and lower preference")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    result = evaluate(args.frames, args.seed, NAIVE if args.naive_boundaries else None)
    boards = [result[k] for k in SKIRTINGS]
    result["targets"] = {
        "theta_m_p50<=1deg_every_kind": all(r["theta_m_abs_err_deg"]["p50"] <= 1.0 for r in boards),
        "doorpost_near_r_rel_p90<5%_every_kind": all(r["doorpost_r_rel_err"]["p90"] < 0.05 for r in boards),
    }
    result.update(frames=args.frames, seed=args.seed, naive_boundaries=args.naive_boundaries,
                  seconds=time.perf_counter() - t0)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
