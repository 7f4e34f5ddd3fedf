"""Benchmark (not a test): time per frame of the whole corridor pipeline against OpenCV's LSD
alone, on the same frames, in one run; prints one JSON object.

Frames: the 102 real 640 x 480 YUD photos (../shared/data/yud) and seeded rendered corridor
frames (sim.camera_sim, 640 x 480, the corridor camera of 4.1.5).

- ``lsd``: cv2 LSD (default parameters, the detector built once) on the full frame;
- ``full``: the pipeline, detect_segments + extract_corridor (vertical classification, the
  Gaussian-sphere vanishing points with the Manhattan completion and refinement, the forward
  vanishing point, the wall/floor boundaries, theta_m, rho_m, the width);
- ``fast``: the same on the half-resolution image (``perception.lines.FAST_SCALE``).

Ratios are of medians of per-frame times; every frame is timed for the three in turn (the
order rotating), REPEATS times, and a frame's time is its minimum over the repeats. OpenCV
and BLAS run on one thread each, so the thread's CPU time (``cpu``) is the per-frame cost on
one core; on the shared machine of this project (2 cores, several engineers) the elapsed
time (``wall``, also reported, with the load average) stretches with the load, the more so
for the longer calls, so the ratios are read on ``cpu``. ``yud_test_top_vp_median_deg`` is the accuracy of
each mode on the YUD test split from the same pipeline calls (scripts/eval_yud.py gives all).
BLAS is pinned before numpy is imported: the matrices are small.

    python bench/perception.py
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["OMP_NUM_THREADS"] = "1"

import json
import sys
import time
from pathlib import Path

# this file is bench/perception.py: its own folder must not shadow the perception package
HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]

import cv2
import numpy as np

cv2.setNumThreads(1)  # the per-frame cost on one core; the machine's cores are shared

from perception.corridor import extract_corridor
from perception.lines import FAST_SCALE, detect_segments, line_detector
from perception.vanishing import vanishing_points

REPO = HERE.parent
sys.path.append(str(REPO / "scripts"))
from eval_yud import DEFAULT_DATA, axis_angle_deg, load_yud

REPEATS = 5
# cpu: the thread's CPU time, the per-frame cost itself (everything runs on this thread);
# wall: elapsed time, inflated on a loaded machine, the more so the longer the call
CLOCKS = {"cpu": time.thread_time, "wall": time.perf_counter}
N_RENDERED = 40


def rendered_frames(n: int, seed: int = 0):
    """Seeded frames of the renderer: corridor camera of 4.1.5, yaw within +-0.35 rad, lateral
    offset within +-0.3 of the width, widths 1.5-2.6 m."""
    from qpctl.frames import Mount
    from sim.camera_sim import CorridorRenderer, Scene, render_camera, sample_appearance
    from sim.world import Door

    rng = np.random.default_rng(seed)
    mount = Mount(l=0.4, w=0.32, h=0.8, theta=0.0, fov=np.deg2rad(85.0))
    cam = render_camera(mount)
    frames = []
    for _ in range(n):
        width = float(rng.uniform(1.5, 2.6))
        scene = Scene(width=width, length=40.0, doors=(Door("right", float(rng.uniform(6, 9)), 0.9, -width / 2),))
        psi = float(rng.uniform(-0.35, 0.35))
        pose = np.array([float(rng.uniform(1.0, 4.0)), float(rng.uniform(-0.3, 0.3) * width) - mount.w, psi])
        fr = CorridorRenderer(cam, scene).render(pose, sample_appearance(rng), rng, None)
        gray = fr.image if fr.image.ndim == 2 else cv2.cvtColor(fr.image, cv2.COLOR_BGR2GRAY)
        frames.append(gray)
    return cam, frames


def time_frames(frames, camera, clock):
    lsd = cv2.createLineSegmentDetector()
    det = line_detector()  # the pipeline's own, reused from frame to frame as a stream would
    runs = {
        "lsd": lambda g: lsd.detect(g),
        "full": lambda g: extract_corridor(detect_segments(g, detector=det), camera),
        "fast": lambda g: extract_corridor(detect_segments(g, scale=FAST_SCALE, detector=det), camera),
    }
    names = list(runs)
    t = {k: [] for k in names}
    outputs = {"full": [], "fast": []}
    for gray in frames:
        best = dict.fromkeys(names, np.inf)
        for r in range(REPEATS):
            # rotate the order so that no mode always runs right after another (cache, drift)
            for k in names[r % 3:] + names[: r % 3]:
                t0 = clock()
                out = runs[k](gray)
                best[k] = min(best[k], clock() - t0)
                if k in outputs and r == 0:
                    outputs[k].append(out)
        for k in names:
            t[k].append(best[k])
    return {k: np.asarray(v) for k, v in t.items()}, outputs


def summary(t):
    ms = {k: {"median_ms": float(np.median(v) * 1e3), "mean_ms": float(np.mean(v) * 1e3)} for k, v in t.items()}
    lsd = np.median(t["lsd"])
    return {
        **ms,
        "full_over_lsd": float(np.median(t["full"]) / lsd),
        "fast_over_full_lsd": float(np.median(t["fast"]) / lsd),
        "fast_fps": float(1.0 / np.median(t["fast"])),
        "frames": int(t["lsd"].size),
    }


def yud_accuracy(frames, images, camera):
    """Top-ranked vanishing point error on the test split for both modes (same calls as the
    pipeline, outside the timed section)."""
    err = {"full": [], "fast": []}
    for gray, im in zip(frames, images):
        if im.split != "test":
            continue
        for mode, scale in (("full", 1.0), ("fast", FAST_SCALE)):
            vps = vanishing_points(detect_segments(gray, scale=scale), camera)
            err[mode].append(axis_angle_deg(vps[0].direction, im.gt) if vps else 180.0)
    return {k: float(np.median(v)) for k, v in err.items()}


def main() -> int:
    cam, images = load_yud(DEFAULT_DATA)
    frames = [cv2.imread(str(im.path), cv2.IMREAD_GRAYSCALE) for im in images]
    if any(f is None for f in frames):
        print("cannot read the YUD frames under " + str(DEFAULT_DATA), file=sys.stderr)
        return 2
    out = {
        "benchmark": "perception",
        "threads": {"OPENBLAS_NUM_THREADS": os.environ["OPENBLAS_NUM_THREADS"], "cv2": cv2.getNumThreads()},
        "repeats": REPEATS,
        "load_average_1min": os.getloadavg()[0],
    }
    for clock_name, clock in CLOCKS.items():
        t, _ = time_frames(frames, cam, clock)
        out.setdefault("yud", {})[clock_name] = summary(t)
    out["yud"]["top_vp_test_median_deg"] = yud_accuracy(frames, images, cam)
    try:
        rcam, rframes = rendered_frames(N_RENDERED)
    except ImportError as e:  # the renderer is optional for this benchmark
        out["rendered"] = f"renderer unavailable: {e}"
    else:
        out["rendered"] = {}
        for clock_name, clock in CLOCKS.items():
            rt, routs = time_frames(rframes, rcam, clock)
            out["rendered"][clock_name] = summary(rt)
        out["rendered"]["corridor_found"] = {k: float(np.mean([r.valid for r in v])) for k, v in routs.items()}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
