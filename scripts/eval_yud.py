"""Vanishing points on the York Urban Database (real 640 x 480 photos with ground truth).

For each image, the top-ranked vanishing point of ``perception.vanishing.vanishing_points``
is compared with the nearest ground-truth direction (the ``vp`` of each image, directions
taken as axes); on the hallway images of corridor_like.txt the corridor-following point
(``forward_vanishing_point``) is compared with the ground-truth direction nearest the optical
axis. Parameters were chosen on the authors' training split (ECCV 2008 split, ``split`` in
yud_gt.json); the test split was also run during development, a few times.

The ground-truth ``vp`` of YUD is, to 1e-3 degrees, the unweighted algebraic least squares
(smallest eigenvector of sum n_i n_i^T, unit great-circle normals) of the hand-labelled lines
of each direction. Re-estimated from the LSD segments consistent with it (so with the right
segments), it moves by a median of about 0.5 degrees for the directions near infinity (fixed
by nearly parallel lines) but under 0.2 degrees for points within ~37 degrees of the optical
axis (training split). Hence the ranking of ``vanishing_points`` by predicted accuracy.

Prints one JSON object; ``--overlays DIR`` also draws the segments and vanishing points of
the three corridor photos of ../shared/data/corridor into DIR.

``--boundaries`` evaluates the corridor features instead (``extract_corridor``, its own
vanishing point) on the hallway images against the hand-labelled wall/floor boundaries of
tests/data/yud_floor_boundaries.json (how they were made: its "about"): per image theta_l,
theta_r, theta_m, their errors (detected - label, degrees) and the confidence, and the summary
of the issue's goal: theta_m within 2 degrees of the labels on at least 8 of the 9, a confidence
below 0.3 whenever it is off by more than 5. An image where a boundary is not visible has no
theta_m to compare; it counts as right when the corridor is not seen or its confidence is below
0.3, and as off by more than 5 degrees otherwise. ``--table`` prints the rows as text too.

    OPENBLAS_NUM_THREADS=1 python scripts/eval_yud.py [--data ../shared/data] [--fast]
        [--overlays out/perception]
    OPENBLAS_NUM_THREADS=1 python scripts/eval_yud.py --boundaries [--table] [--fast]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from perception.camera import PinholeCamera
from perception.corridor import extract_corridor, line_angle
from perception.lines import FAST_SCALE, Segments, classify, detect_segments
from perception.vanishing import (
    VanishingPoint,
    forward_vanishing_point,
    vanishing_points,
)

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO.parent / "shared" / "data"
PHOTO_CAMERA = REPO / "configs" / "cameras" / "photo_hallway_1920x1080.yaml"
BOUNDARY_LABELS = REPO / "tests" / "data" / "yud_floor_boundaries.json"
# the goal of the boundary issue: theta_m within GOAL_DEG of the labels on GOAL_COUNT of the
# nine images, a confidence below GOAL_CONFIDENCE whenever it is off by more than WRONG_DEG
GOAL_DEG, GOAL_COUNT, WRONG_DEG, GOAL_CONFIDENCE = 2.0, 8, 5.0, 0.3
# YUD's GT frame has y up; F_c has y down (yud/README.txt: v = K diag(1, -1, 1) d)
Y_FLIP = np.diag([1.0, -1.0, 1.0])


@dataclass(frozen=True)
class YudImage:
    name: str
    split: str
    path: Path
    gt: np.ndarray  # 3 x 3, rows: unit GT directions in F_c


def load_yud(data: Path) -> tuple[PinholeCamera, list[YudImage]]:
    """The YUD camera and images, from yud_gt.json (converted from the authors' .mat files)."""
    root = data / "yud"
    meta = json.loads((root / "yud_gt.json").read_text())
    K = np.asarray(meta["K"])
    w, h = meta["image_size_wh"]
    cam = PinholeCamera(int(w), int(h), K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    images = []
    for im in meta["images"]:
        gt = (Y_FLIP @ np.asarray(im["vp_dirs"])).T  # vp_dirs columns are the directions
        gt = gt / np.linalg.norm(gt, axis=1, keepdims=True)
        images.append(YudImage(im["name"], im["split"], root / "YorkUrbanDB" / im["name"] / f"{im['name']}.jpg", gt))
    return cam, images


def corridor_names(data: Path) -> list[str]:
    text = (data / "yud" / "corridor_like.txt").read_text().splitlines()
    return [t.strip() for t in text if t.strip() and not t.startswith("#")]


def axis_angle_deg(d: np.ndarray, gt: np.ndarray) -> float:
    """Angle between the axis d and the nearest of the axes (rows of gt), in degrees."""
    c = np.clip(np.max(np.abs(gt @ d)), 0.0, 1.0)
    return float(np.degrees(np.arccos(c)))


def segments_of(gray: np.ndarray, fast: bool) -> Segments:
    scale = FAST_SCALE if fast else 1.0
    return detect_segments(gray, scale=scale, min_length=15.0)


def evaluate(data: Path, fast: bool) -> dict:
    cam, images = load_yud(data)
    corridor = set(corridor_names(data))
    rows = []
    for im in images:
        gray = cv2.imread(str(im.path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise SystemExit(f"cannot read {im.path}")
        seg = segments_of(gray, fast)
        vps = vanishing_points(seg, cam)
        err = axis_angle_deg(vps[0].direction, im.gt) if vps else 180.0
        row = {"name": im.name, "split": im.split, "top_err_deg": err}
        if im.name in corridor:
            fwd = forward_vanishing_point(seg, cam)
            axis = im.gt[np.argmax(np.abs(im.gt[:, 2]))]
            row["forward_err_deg"] = (
                float(np.degrees(np.arccos(min(1.0, abs(axis @ fwd.direction))))) if fwd.valid else 180.0
            )
        rows.append(row)
    return summarise(rows, fast)


def summarise(rows: list[dict], fast: bool) -> dict:
    def stats(errs: list[float]) -> dict:
        e = np.asarray(errs)
        return {
            "n": int(e.size),
            "median_deg": float(np.median(e)),
            "mean_deg": float(np.mean(e)),
            "p90_deg": float(np.percentile(e, 90)),
            "max_deg": float(np.max(e)),
            "within_3deg": float(np.mean(e <= 3.0)),
            "within_5deg": float(np.mean(e <= 5.0)),
        }

    by = {s: [r["top_err_deg"] for r in rows if r["split"] == s] for s in ("train", "test")}
    fwd = {r["name"]: r["forward_err_deg"] for r in rows if "forward_err_deg" in r}
    worst = sorted(rows, key=lambda r: -r["top_err_deg"])[:5]
    return {
        "mode": "fast" if fast else "full",
        "lsd_image_scale": FAST_SCALE if fast else 1.0,
        "test": stats(by["test"]),
        "train": stats(by["train"]),
        "all": stats(by["test"] + by["train"]),
        "corridor_forward": {
            "n": len(fwd),
            "max_deg": float(max(fwd.values())) if fwd else None,
            "within_1deg": int(sum(v <= 1.0 for v in fwd.values())),
            "per_image_deg": {k: round(v, 3) for k, v in fwd.items()},
        },
        "worst": [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()} for r in worst],
    }


def label_angle(camera: PinholeCamera, line: list[float] | None) -> float | None:
    """The normal-form angle (rad, normalised coordinates) of a labelled boundary (x1, y1, x2, y2)."""
    if line is None:
        return None
    a, b = camera.normalised(np.asarray(line, dtype=float).reshape(2, 2))
    return line_angle(b - a)


def _angle_diff_deg(a: float, b: float) -> float:
    """a - b for line angles (rad), wrapped to (-90, 90] degrees."""
    d = np.rad2deg(a - b)
    return float(d - 180.0 * np.round(d / 180.0))


def _theta_m(tl: float, tr: float) -> float:
    return float(np.arctan((np.tan(tl) + np.tan(tr)) / 2.0))


def evaluate_boundaries(data: Path, fast: bool, labels: Path = BOUNDARY_LABELS) -> dict:
    """The corridor features of extract_corridor on the labelled hallway images (module docstring)."""
    cam, images = load_yud(data)
    by_name = {im.name: im for im in images}
    marks = json.loads(labels.read_text())["images"]
    rows = []
    for name in corridor_names(data):
        if name not in marks:
            continue
        im = by_name[name]
        gray = cv2.imread(str(im.path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            raise SystemExit(f"cannot read {im.path}")
        res = extract_corridor(segments_of(gray, fast), cam)
        tl0, tr0 = (label_angle(cam, marks[name][k]) for k in ("left", "right"))
        row: dict = {"name": name, "seen": bool(res.valid), "confidence": round(float(res.confidence), 3)}
        if res.vp.valid:
            axis = im.gt[np.argmax(np.abs(im.gt[:, 2]))]
            row["vp_err_deg"] = round(float(np.degrees(np.arccos(min(1.0, abs(axis @ res.vp.direction))))), 3)
        tm0 = _theta_m(tl0, tr0) if tl0 is not None and tr0 is not None else None
        for key, val in (("theta_l", tl0), ("theta_r", tr0), ("theta_m", tm0)):
            row[f"{key}_label_deg"] = None if val is None else round(float(np.rad2deg(val)), 2)
            got = getattr(res, key) if res.valid else None
            row[f"{key}_deg"] = None if got is None else round(float(np.rad2deg(got)), 2)
            row[f"{key}_err_deg"] = None if got is None or val is None else round(_angle_diff_deg(got, val), 2)
        if res.valid:
            # the width in camera heights (YUD gives no camera height): |tan l - tan r| cos(psi)
            row["width_over_h"] = round(float(res.width / cam.mount.h), 2)
        err = row["theta_m_err_deg"]
        if row["theta_m_label_deg"] is None:
            # no two boundaries to find: right when not reported (not seen or doubtful)
            row["right"] = not res.valid or res.confidence < GOAL_CONFIDENCE
            row["wrong"] = not row["right"]
        else:
            row["right"] = err is not None and abs(err) <= GOAL_DEG
            row["wrong"] = err is not None and abs(err) > WRONG_DEG
        rows.append(row)
    return summarise_boundaries(rows, fast)


def summarise_boundaries(rows: list[dict], fast: bool) -> dict:
    labelled = [r for r in rows if r["theta_m_label_deg"] is not None]
    wrong = [{"name": r["name"], "theta_m_err_deg": r["theta_m_err_deg"], "confidence": r["confidence"]}
             for r in rows if r["wrong"]]
    n_right = sum(r["right"] for r in rows)
    return {
        "mode": "fast" if fast else "full",
        "images": len(rows),
        "max_vp_err_deg": max((r["vp_err_deg"] for r in rows if "vp_err_deg" in r), default=None),
        "labelled_both": len(labelled),
        "theta_m_within_2deg": sum(r["right"] for r in labelled),
        "right": n_right,
        "off_over_5deg": wrong,
        "not_seen": [r["name"] for r in rows if not r["seen"]],
        "goal_met": bool(n_right >= GOAL_COUNT and all(w["confidence"] < GOAL_CONFIDENCE for w in wrong)),
        "rows": rows,
    }


def boundary_table(res: dict) -> str:
    """The rows of evaluate_boundaries as text, degrees."""
    def cell(v) -> str:
        return "    -" if v is None else f"{v:+6.1f}"

    out = ["image      seen  theta_l (label, err)     theta_r (label, err)     theta_m (label, err)     conf  right"]
    for r in res["rows"]:
        parts = [f"{r['name']:9s}  {'yes' if r['seen'] else 'no ':3s}"]
        for k in ("theta_l", "theta_r", "theta_m"):
            parts.append(f"{cell(r[k + '_deg'])} ({cell(r[k + '_label_deg'])}, {cell(r[k + '_err_deg'])})")
        parts.append(f"{r['confidence']:.2f}  {'yes' if r['right'] else 'no'}")
        out.append("  ".join(parts))
    out.append(f"right {res['right']} of {res['images']} (theta_m within 2 deg on {res['theta_m_within_2deg']} of the "
               f"{res['labelled_both']} with both boundaries); off by > 5 deg: {res['off_over_5deg']}; goal met: {res['goal_met']}")
    return "\n".join(out)


def photo_camera(width: int) -> PinholeCamera:
    """The corridor photos carry no calibration: the camera file shared with ``asc perceive``
    (configs/cameras/photo_hallway_1920x1080.yaml, a level phone camera), scaled to ``width``."""
    cam = PinholeCamera.from_dict(yaml.safe_load(PHOTO_CAMERA.read_text()))
    return cam.scaled(width / cam.width)


def draw_overlay(img: np.ndarray, seg: Segments, vps: list[VanishingPoint], fwd: VanishingPoint) -> np.ndarray:
    """Segments coloured by the vanishing point they support (grey: none), and the forward
    vanishing point as a red cross with rays to its segments' midpoints (figure 3.4's style)."""
    out = img.copy()
    colours = [(0, 200, 0), (255, 128, 0), (200, 0, 200)]
    owner = np.full(len(seg), -1)
    for k, vp in enumerate(vps):
        owner[vp.support] = k
    for i, (x1, y1, x2, y2) in enumerate(seg.endpoints):
        c = colours[owner[i]] if owner[i] >= 0 else (160, 160, 160)
        cv2.line(out, (int(round(x1)), int(round(y1))), (int(round(x2)), int(round(y2))), c, 2, cv2.LINE_AA)
    if fwd.valid:
        u, v = (int(round(t)) for t in fwd.px)
        cv2.drawMarker(out, (u, v), (0, 0, 255), cv2.MARKER_CROSS, 40, 3)
        for i in fwd.support:
            x, y = seg.midpoints[i]
            cv2.line(out, (int(x), int(y)), (u, v), (0, 0, 255), 1, cv2.LINE_AA)
    return out


def corridor_overlays(data: Path, out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    res = {}
    for path in sorted((data / "corridor").glob("*.jpg")):
        img = cv2.imread(str(path))
        if img is None:
            res[path.name] = "unreadable"
            continue
        small = cv2.resize(img, (640, 360), interpolation=cv2.INTER_AREA)
        cam = photo_camera(640)
        seg = detect_segments(small, min_length=15.0)
        vps = vanishing_points(seg, cam)
        fwd = forward_vanishing_point(seg, cam)
        vertical, _ = classify(seg)
        cv2.imwrite(str(out / f"{path.stem}_vp.png"), draw_overlay(small, seg, vps, fwd))
        res[path.name] = {
            "segments": len(seg),
            "vertical": int(vertical.sum()),
            "forward_vp_px": [round(float(t), 1) for t in fwd.px] if fwd.valid else None,
            "forward_confidence": round(fwd.confidence, 3),
            "overlay": str(out / f"{path.stem}_vp.png"),
        }
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--fast", action="store_true", help="LSD on the half-resolution image")
    ap.add_argument("--overlays", type=Path, default=None, help="write corridor-photo overlays here")
    ap.add_argument("--boundaries", action="store_true",
                    help="corridor features against the labelled wall/floor boundaries of the hallway images")
    ap.add_argument("--labels", type=Path, default=BOUNDARY_LABELS, help="the boundary labels (with --boundaries)")
    ap.add_argument("--table", action="store_true", help="with --boundaries: also the rows as text, on stderr")
    a = ap.parse_args(argv)
    if not (a.data / "yud" / "yud_gt.json").is_file():
        print(f"no YUD data under {a.data}", file=sys.stderr)
        return 2
    if a.boundaries:
        res = evaluate_boundaries(a.data, a.fast, a.labels)
        if a.table:
            print(boundary_table(res), file=sys.stderr)
        print(json.dumps(res))
        return 0
    res = evaluate(a.data, a.fast)
    if a.overlays is not None:
        res["corridor_photos"] = corridor_overlays(a.data, a.overlays)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
