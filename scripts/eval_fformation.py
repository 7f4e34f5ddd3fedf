"""F-formation detection on real data: Cocktail Party and SALSA (poster session).

Prints one JSON object: per data set (and per orientation cue for SALSA) the precision,
recall and F1 of perception.people.detect_groups under GCFF's criterion
(|G n GT| / max(|G|, |GT|) >= 2/3, singletons removed, per-frame P and R averaged, F1 from
the means), on the tuning frames (the first 20 % of each set), on the rest, and on all
frames, beside GCFF's energy re-implemented and tuned the same way (GCFF's published tables
could not be retrieved here: see GCFF_PUBLISHED_NOTE).

Parameters are tuned on the first 20 % of each set's annotated frames only, by a grid search
that maximises F1 there (``--no-tune`` uses TUNED and GCFF_TUNED below, found that way).

    OPENBLAS_NUM_THREADS=1 /tmp/venv/bin/python scripts/eval_fformation.py [--no-tune]
        [--data ../shared/data/fformation] [--figure out/fformation/held_out.png]

A missing or malformed data file ends in one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from perception.people import (
    GroupingParams,
    Person,
    Scores,
    aggregate,
    candidate_centres,
    detect_groups,
    score_frame,
    solve_facility_location,
)

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "fformation"
TUNE_FRACTION = 0.2

# GCFF's published tables (Setti et al., PLoS ONE 10(5) e0123783, 2015) could not be read
# here: the stored copies of the paper that `search` reaches (journals.plos.org,
# pubmed.gov/25996922, 123dok.org) return only their opening pages, and no public repository
# in the index quotes the tables. The figures stay None rather than quoted from memory;
# GCFF's energy re-implemented on the same frames and splits (gcff_labels) is the baseline.
GCFF_PUBLISHED: dict[str, dict[str, float] | None] = {"cocktail_party": None, "salsa_ps": None}
GCFF_PUBLISHED_NOTE = (
    "not retrievable from the stored copies of Setti et al. 2015 (only their openings are "
    "indexed); see gcff_reimplemented for GCFF's energy on the same frames"
)

# Values found by the grid search on the tuning frames (printed by a tuning run).
TUNED: dict[str, GroupingParams] = {
    "cocktail_party": GroupingParams(stride=0.5, mdl=3.0, vis_weight=0.5, face_weight=0.5),
    "salsa_ps_body": GroupingParams(stride=0.5, mdl=4.0, vis_weight=0.5, face_weight=0.5),
    "salsa_ps_head": GroupingParams(stride=0.6, mdl=2.5, vis_weight=0.0, face_weight=0.5),
}
GCFF_TUNED: dict[str, dict[str, float]] = {
    "cocktail_party": {"stride": 0.6, "mdl": 2.5},
    "salsa_ps_body": {"stride": 0.6, "mdl": 5.0},
    "salsa_ps_head": {"stride": 0.8, "mdl": 3.0},
}

# stride and M on the same values for both methods; ours also has the visibility and facing
# weights (strides of 0.3 and 0.4 were tried too: they never won on the tuning frames, and
# they lower GCFF's held-out F1 on Cocktail Party)
GRID = {
    "stride": (0.5, 0.6, 0.7, 0.8, 0.9),
    "mdl": (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0),
    "vis_weight": (0.0, 0.25, 0.5, 1.0, 2.0),
    "face_weight": (0.0, 0.5, 1.0),
}
GCFF_GRID = {"stride": GRID["stride"], "mdl": GRID["mdl"]}


@dataclass(frozen=True)
class Frame:
    """One annotated frame: the tracked people and the ground-truth groups (ids)."""

    time: float
    people: tuple[Person, ...]
    truth: tuple[frozenset[int], ...]


class DataError(Exception):
    """A data file is missing or malformed."""


def load_cocktail_party(root: Path = DATA / "cocktailparty_gcff") -> list[Frame]:
    """The 320 GT frames of Cocktail Party (head orientation; cm converted to m).

    Read from cocktailparty_gt_frames.csv, whose groups are groundtruth.mat's GTgroups
    restricted to the people tracked in the frame (tests/test_fformation_data.py checks it).
    """
    path = root / "cocktailparty_gt_frames.csv"
    try:
        return _cocktail_frames(list(csv.DictReader(path.open())))
    except (OSError, KeyError, ValueError) as e:
        raise DataError(f"cannot read {path}: {e!r}") from e


def _cocktail_frames(rows: list[dict[str, str]]) -> list[Frame]:
    """Frames from the CSV rows. ``group_id`` is the index of the person's group in the frame
    (0, 1, ...) or -1 for a person in no group: each -1 row is a singleton of its own, never
    a group with the other -1 rows of its frame (groundtruth.mat has no such groups)."""
    frames: dict[int, list[dict[str, str]]] = {}
    for r in rows:
        frames.setdefault(int(r["gt_index"]), []).append(r)
    out = []
    for k in sorted(frames):
        rs = frames[k]
        people = tuple(
            Person(
                int(r["person_id"]),
                float(r["x_cm"]) / 100.0,
                float(r["y_cm"]) / 100.0,
                float(r["orientation_rad"]),
            )
            for r in rs
        )
        groups: dict[int, set[int]] = {}
        alone: list[frozenset[int]] = []
        for r in rs:
            gid, pid = int(r["group_id"]), int(r["person_id"])
            if gid == -1:
                alone.append(frozenset((pid,)))
            elif gid >= 0:
                groups.setdefault(gid, set()).add(pid)
            else:
                raise ValueError(f"frame {k}: group_id {gid} (expected -1 or an index >= 0)")
        truth = tuple(map(frozenset, groups.values())) + tuple(alone)
        out.append(Frame(int(rs[0]["timestamp_us"]) * 1e-6, people, truth))
    return out


def load_salsa_ps(cue: str, root: Path = DATA / "salsa_ps") -> list[Frame]:
    """The 645 annotated frames of SALSA's poster session, with ``cue`` = 'body' or 'head'
    (head = body + relative head pose, per the SALSA README). Every person in a frame's
    ground truth is used, also where the annotation's validity flag is 0 (56 of the 11 610
    rows, used as given). Three frames list a person in two groups; they are kept as given."""
    if cue not in ("body", "head"):
        raise ValueError("cue must be 'body' or 'head'")
    tracks: dict[int, dict[str, tuple[float, float, float]]] = {}
    try:
        for f in sorted((root / "geometryGT").glob("*.csv")):
            pid = int(f.stem)
            track = {}
            for r in csv.reader(f.open()):
                t, x, y, _, body, rel = (float(v) for v in r[:6])
                track[f"{t:.1f}"] = (x, y, body if cue == "body" else body + rel)
            tracks[pid] = track
        truth: dict[str, set[frozenset[int]]] = {}
        for line in (root / "fformationGT.csv").read_text().splitlines():
            parts = [p.strip() for p in line.split(",") if p.strip()]
            if len(parts) < 2:
                continue
            key = f"{float(parts[0]):.1f}"
            truth.setdefault(key, set()).add(frozenset(int(float(p)) for p in parts[1:]))
    except (OSError, ValueError) as e:
        raise DataError(f"cannot read SALSA poster session under {root}: {e!r}") from e
    if not tracks:
        raise DataError(f"no geometryGT/*.csv under {root}")
    out = []
    for key in sorted(truth, key=float):
        ids = sorted({i for g in truth[key] for i in g})
        missing = [i for i in ids if key not in tracks.get(i, {})]
        if missing:
            raise DataError(f"SALSA t={key}: no geometry for persons {missing}")
        people = tuple(Person(i, *tracks[i][key]) for i in ids)
        out.append(Frame(float(key), people, tuple(sorted(truth[key], key=min))))
    return out


def evaluate(frames: Sequence[Frame], params: GroupingParams) -> Scores:
    return aggregate(
        [
            score_frame(
                [g.members for g in detect_groups(f.people, params, geometry=False)], f.truth
            )
            for f in frames
        ]
    )


def gcff_labels(people: Sequence[Person], stride: float, mdl: float) -> np.ndarray:
    """GCFF's own energy as its published code builds it (gc.m, franzsetti/GCFF), re-expressed
    in metres, as the baseline measured on the same frames and splits.

    Differences from perception.people: the visibility term is GCFF's (a person k farther
    from a centre than a person j, within an angular sector of cosine 0.75 seen from the
    centre, both with vote cost below M, pays 100^(cos * d_k / d_j) cm^2, i.e. 1e-4 times that
    in m^2); the candidate labels after the first pass are only the current groups' centres
    (labels can merge, nobody can leave to be alone again); and alpha-expansion, GCFF's
    optimiser, is replaced by the same facility-location local search (the energy has no
    pairwise terms, so both minimise the same unary-plus-label-cost function).
    """
    pos = np.array([[p.x, p.y] for p in people], dtype=float)
    th = np.array([p.theta for p in people], dtype=float)
    votes = candidate_centres(pos, th, stride)
    labels = np.arange(len(people))
    for _ in range(10):
        ids = np.unique(labels)
        means = np.vstack([votes[labels == g].mean(axis=0) for g in ids])
        unary = ((votes[:, None, :] - means[None, :, :]) ** 2).sum(axis=2)
        for f, mu in enumerate(means):
            mask = np.flatnonzero(unary[:, f] < mdl)
            disp = pos - mu
            dist = np.linalg.norm(disp, axis=1)
            for j, k in itertools.product(mask, mask):
                if dist[k] > dist[j] > 0:
                    cos = disp[k] @ disp[j] / (dist[k] * dist[j])
                    if cos > 0.75:
                        with np.errstate(over="ignore"):  # a blocker at the centre: +inf
                            unary[k, f] += 1e-4 * 100.0 ** (cos * dist[k] / dist[j])
        open_ = solve_facility_location(unary, mdl, range(len(ids)))
        new = np.asarray(open_)[np.argmin(unary[:, list(open_)], axis=1)]
        if np.array_equal(new, labels):
            break
        labels = new
    return labels


def evaluate_gcff(frames: Sequence[Frame], stride: float, mdl: float) -> Scores:
    scores = []
    for f in frames:
        labels = gcff_labels(f.people, stride, mdl)
        det = [[p.id for p, l in zip(f.people, labels) if l == g] for g in np.unique(labels)]
        scores.append(score_frame(det, f.truth))
    return aggregate(scores)


def tune_gcff(frames: Sequence[Frame]) -> tuple[dict[str, float], Scores]:
    """The same grid search for the GCFF baseline (its two parameters, stride and M)."""
    best: tuple[dict[str, float], Scores] | None = None
    for stride, mdl in itertools.product(GCFF_GRID["stride"], GCFF_GRID["mdl"]):
        sc = evaluate_gcff(frames, stride, mdl)
        if best is None or sc.f1 > best[1].f1 + 1e-12:
            best = ({"stride": stride, "mdl": mdl}, sc)
    assert best is not None
    return best


def split(frames: Sequence[Frame]) -> tuple[list[Frame], list[Frame]]:
    n = max(1, round(TUNE_FRACTION * len(frames)))
    return list(frames[:n]), list(frames[n:])


def tune(frames: Sequence[Frame]) -> tuple[GroupingParams, Scores]:
    """Grid search maximising F1 on ``frames`` (ties: the first in grid order)."""
    best: tuple[GroupingParams, Scores] | None = None
    for stride, mdl, vis, face in itertools.product(*GRID.values()):
        p = GroupingParams(stride=stride, mdl=mdl, vis_weight=vis, face_weight=face)
        s = evaluate(frames, p)
        if best is None or s.f1 > best[1].f1 + 1e-12:
            best = (p, s)
    assert best is not None
    return best


def datasets(root: Path = DATA) -> dict[str, list[Frame]]:
    return {
        "cocktail_party": load_cocktail_party(root / "cocktailparty_gcff"),
        "salsa_ps_body": load_salsa_ps("body", root / "salsa_ps"),
        "salsa_ps_head": load_salsa_ps("head", root / "salsa_ps"),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-tune", action="store_true", help="use TUNED and GCFF_TUNED")
    ap.add_argument("--data", type=Path, default=DATA, help="the fformation data folder")
    ap.add_argument("--figure", type=Path, help="also draw the held-out figures to this PNG")
    args = ap.parse_args(argv)
    try:
        data = datasets(args.data)
    except DataError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    result: dict[str, object] = {
        "criterion": "|G n GT|/max(|G|,|GT|) >= 2/3, singletons removed, "
        "per-frame P and R averaged, F1 = 2PR/(P+R) of the means (GCFF ff_evalgroups.m)",
        "tuning": f"grid search maximising F1 on the first {TUNE_FRACTION:.0%} of each set's "
        "annotated frames; held_out = the rest, all = every annotated frame",
        "orientation": "cocktail_party: head (the only one annotated); salsa_ps: body and head",
        "gcff_published": GCFF_PUBLISHED,
        "gcff_published_note": GCFF_PUBLISHED_NOTE,
        "datasets": {},
    }
    for name, frames in data.items():
        tune_frames, test_frames = split(frames)
        if args.no_tune:
            params, gcff = TUNED[name], GCFF_TUNED[name]
        else:
            params, gcff = tune(tune_frames)[0], tune_gcff(tune_frames)[0]
        ours: dict[str, object] = {"params": asdict(params)}
        default: dict[str, object] = {"params": asdict(GroupingParams())}
        base: dict[str, object] = {"params": gcff}
        for part, fr in (("tuning", tune_frames), ("held_out", test_frames), ("all", frames)):
            ours[part] = asdict(evaluate(fr, params))
            default[part] = asdict(evaluate(fr, GroupingParams()))
            base[part] = asdict(evaluate_gcff(fr, **gcff))
        result["datasets"][name] = {
            "o_space_voting": ours,
            "o_space_voting_defaults": default,
            "gcff_reimplemented": base,
        }
    print(json.dumps(result, indent=1))
    if args.figure is not None:
        draw(result["datasets"], args.figure)
    return 0


def draw(results: dict[str, dict[str, dict[str, object]]], path: Path) -> None:
    """Bars of held-out precision, recall and F1 per data set, ours beside GCFF's energy."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = ("o_space_voting", "gcff_reimplemented")
    fig, axes = plt.subplots(1, len(results), figsize=(4 * len(results), 3.2), sharey=True)
    for ax, (name, entry) in zip(np.atleast_1d(axes), results.items()):
        for k, method in enumerate(methods):
            held = entry[method]["held_out"]
            vals = [held["precision"], held["recall"], held["f1"]]
            ax.bar(np.arange(3) + 0.38 * k, vals, width=0.36, label=method.replace("_", " "))
        ax.set_xticks(np.arange(3) + 0.19, ["P", "R", "F1"])
        ax.set_title(f"{name} (held out, n={entry[methods[0]]['held_out']['frames']})", fontsize=9)
        ax.set_ylim(0.5, 1.0)
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="lower left")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
