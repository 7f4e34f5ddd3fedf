"""Corridor and doorpost features on seeded rendered frames against their exact ground truth.

Each case draws a corridor (width 1.5-2.6 m, doors on both walls), an appearance (colours,
textures, exposure, noise, blur) and two views of it:

* the corridor camera of 4.1.5 (configs/cameras/corridor_4_1_5.yaml, 640 x 480 at its 85 deg
  field of view): camera yaw within +-0.35 rad, lateral offset within +-0.3 of the width, so the
  vanishing point is inside the image; extract_corridor gives x_f, theta_m (3.6)-(3.7), width;
* the right door camera of 3.4.1 (configs/cameras/door_right_3_4_1.yaml) 0.8-3 m before a door
  of the right wall: detect_doorposts gives (phi_d, r) of (3.16)-(3.17) for the doorpost the
  doorway task servos (the near one, 3.3.2), and the depth variant of 4.2.5 on its depth image.

``--frames`` clear cases, then ``--frames // 2`` cases where a person-shaped blob hides 30 % of
the lower two thirds of each view. Prints one JSON object; ``--figures`` writes a few overlays.

    OPENBLAS_NUM_THREADS=1 python scripts/eval_rendered.py --frames 500
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
import yaml

from perception.corridor import draw_corridor, extract_corridor
from perception.doorposts import detect_doorposts, doorposts_from_depth, draw_doorposts
from perception.lines import detect_segments
from qpctl.frames import Mount
from sim.camera_sim import CorridorRenderer, Scene, occluder_for_fraction, render_camera, sample_appearance
from sim.config import CONFIGS, CameraSpec
from sim.world import Door

GATE_PX = 12.0  # a detected foot farther than this from the true one is not that doorpost


def load_mount(name: str) -> Mount:
    return CameraSpec.model_validate(yaml.safe_load((CONFIGS / "cameras" / name).read_text())).mount()


def robot_pose(mount: Mount, cam_x: float, cam_y: float, psi: float) -> np.ndarray:
    """The robot pose whose mount puts the camera at (cam_x, cam_y) with heading psi."""
    th = psi - mount.theta
    c, s = np.cos(th), np.sin(th)
    return np.array([cam_x - mount.l * c + mount.w * s, cam_y - mount.l * s - mount.w * c, th])


def sample_scene(rng: np.random.Generator) -> tuple[Scene, float]:
    width = float(rng.uniform(1.5, 2.6))
    door_x = float(rng.uniform(6.0, 9.0))
    doors = [Door("right", door_x, float(rng.uniform(0.8, 1.0)), -width / 2)]
    for _ in range(int(rng.integers(1, 4))):
        side = str(rng.choice(["left", "right"]))
        at = float(rng.uniform(door_x + 2.5, 30.0))
        doors.append(Door(side, at, float(rng.uniform(0.8, 1.0)), width / 2 if side == "left" else -width / 2))
    doors.sort(key=lambda d: d.at)
    return Scene(width=width, length=40.0, doors=tuple(doors)), door_x


def corridor_case(rng, scene: Scene, mount: Mount, occluded: bool, skirting: str = "none", **boundary_kw) -> dict:
    """One corridor-camera case; ``boundary_kw`` go to perception.corridor.boundary_lines."""
    cam = render_camera(mount)
    psi = float(rng.uniform(-0.35, 0.35))
    cy = float(rng.uniform(-0.3, 0.3) * scene.width)
    pose = robot_pose(mount, float(rng.uniform(1.0, 4.0)), cy, psi)
    occ = occluder_for_fraction(cam.width, cam.height, 0.3, rng) if occluded else None
    fr = CorridorRenderer(cam, scene).render(pose, sample_appearance(rng, skirting), rng, occ)
    t0 = time.perf_counter()
    res = extract_corridor(detect_segments(fr.image), cam, width=scene.width, **boundary_kw)
    dt = time.perf_counter() - t0
    g = fr.corridor
    row = {"found": bool(res.valid), "ms": dt * 1e3, "truth_valid": bool(g.valid)}
    if res.valid and g.valid:
        row.update(x_f=abs(res.x_f - g.x_f), theta_m=abs(np.rad2deg(res.theta_m - g.theta_m)),
                   width=abs(res.width - scene.width) / scene.width, inferred=bool(res.left.inferred or res.right.inferred))
    return {"row": row, "frame": fr, "result": res}


def door_case(rng, scene: Scene, door_x: float, mount: Mount, occluded: bool, skirting: str = "none") -> dict:
    cam = render_camera(mount)
    near = door_x - 0.45
    cam_x = float(near - rng.uniform(0.8, 3.0))
    psi = float(rng.uniform(-0.35, 0.35)) + mount.theta
    cy = float(rng.uniform(-0.3, 0.3) * scene.width)
    pose = robot_pose(mount, cam_x, cy, psi)
    occ = occluder_for_fraction(cam.width, cam.height, 0.3, rng) if occluded else None
    fr = CorridorRenderer(cam, scene).render(pose, sample_appearance(rng, skirting), rng, occ)
    t0 = time.perf_counter()
    posts = detect_doorposts(fr.image, detect_segments(fr.image), cam)
    dt = time.perf_counter() - t0
    depth = doorposts_from_depth(fr.depth, cam)
    ident = 0  # the door at door_x comes first along the corridor: its posts are 0 (near), 1 (far)
    rows = {}
    for which, i in (("near", ident), ("far", ident + 1)):
        gt = fr.doorposts[i]
        if not fr.post_in_view[i]:
            continue
        best = min(posts, key=lambda p: np.hypot(*(p.foot - fr.post_px[i])), default=None)
        ok = best is not None and np.hypot(*(best.foot - fr.post_px[i])) <= GATE_PX
        row = {"found": bool(ok), "ms": dt * 1e3}
        if ok:
            row.update(phi=abs(np.rad2deg(best.feature.phi_d - gt.phi_d)), r=abs(best.feature.r - gt.r) / gt.r)
        dbest = min(depth, key=lambda f: abs(f.phi_d - gt.phi_d), default=None)
        dok = dbest is not None and abs(dbest.phi_d - gt.phi_d) < np.deg2rad(1.0)
        row["depth_found"] = bool(dok)
        if dok:
            row.update(depth_phi=abs(np.rad2deg(dbest.phi_d - gt.phi_d)), depth_r=abs(dbest.r - gt.r) / gt.r)
        rows[which] = row
    return {"rows": rows, "frame": fr, "posts": posts}


def _median(rows: list[dict], key: str) -> float | None:
    v = [r[key] for r in rows if key in r]
    return float(np.median(v)) if v else None


def _p95(rows: list[dict], key: str) -> float | None:
    v = [r[key] for r in rows if key in r]
    return float(np.percentile(v, 95)) if v else None


def _rate(rows: list[dict], key: str = "found") -> float | None:
    return float(np.mean([r[key] for r in rows])) if rows else None


def summarise(corr: list[dict], door: dict[str, list[dict]]) -> dict:
    out = {
        "frames": len(corr),
        "found": _rate(corr),
        "median_abs_x_f": _median(corr, "x_f"),
        "p95_abs_x_f": _p95(corr, "x_f"),
        "median_abs_theta_m_deg": _median(corr, "theta_m"),
        "p95_abs_theta_m_deg": _p95(corr, "theta_m"),
        "median_width_rel_error": _median(corr, "width"),
        "share_boundary_inferred": _rate([r for r in corr if "inferred" in r], "inferred"),
        "median_ms": _median(corr, "ms"),
    }
    for which, rows in door.items():
        out[f"doorpost_{which}"] = {
            "in_view": len(rows),
            "found": _rate(rows),
            "median_abs_phi_d_deg": _median(rows, "phi"),
            "p95_abs_phi_d_deg": _p95(rows, "phi"),
            "median_r_rel_error": _median(rows, "r"),
            "p95_r_rel_error": _p95(rows, "r"),
            "depth_found": _rate(rows, "depth_found"),
            "depth_median_abs_phi_d_deg": _median(rows, "depth_phi"),
            "depth_median_r_rel_error": _median(rows, "depth_r"),
            "median_ms": _median(rows, "ms"),
        }
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figures", type=Path, default=None, help="write a few overlays into this folder")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    corr_mount, door_mount = load_mount("corridor_4_1_5.yaml"), load_mount("door_right_3_4_1.yaml")
    result, t0 = {}, time.perf_counter()
    for label, n, occluded in (("clear", args.frames, False), ("occluded", args.frames // 2, True)):
        corr, door = [], {"near": [], "far": []}
        for k in range(n):
            scene, door_x = sample_scene(rng)
            c = corridor_case(rng, scene, corr_mount, occluded)
            d = door_case(rng, scene, door_x, door_mount, occluded)
            corr.append(c["row"])
            for which, row in d["rows"].items():
                door[which].append(row)
            if args.figures is not None and k < 4:
                args.figures.mkdir(parents=True, exist_ok=True)
                cv2.imwrite(str(args.figures / f"{label}_{k}_corridor.png"),
                            draw_corridor(c["frame"].image, c["result"], c["frame"].camera))
                cv2.imwrite(str(args.figures / f"{label}_{k}_door.png"), draw_doorposts(d["frame"].image, d["posts"]))
        result[label] = summarise(corr, door)
    c, o = result["clear"], result["occluded"]
    near = c["doorpost_near"]
    result["targets"] = {
        "median_abs_x_f<=0.01": c["median_abs_x_f"] is not None and c["median_abs_x_f"] <= 0.01,
        "median_abs_theta_m<=1deg": c["median_abs_theta_m_deg"] is not None and c["median_abs_theta_m_deg"] <= 1.0,
        "median_abs_phi_d<=0.5deg": near["median_abs_phi_d_deg"] is not None and near["median_abs_phi_d_deg"] <= 0.5,
        "median_r_rel<=3%": near["median_r_rel_error"] is not None and near["median_r_rel_error"] <= 0.03,
        "corridor_found_clear>=98%": c["found"] >= 0.98,
        "corridor_found_occluded>=90%": o["found"] >= 0.90,
    }
    result["seed"] = args.seed
    result["seconds"] = time.perf_counter() - t0
    print(json.dumps(result, default=float))
    return result


if __name__ == "__main__":
    main()
