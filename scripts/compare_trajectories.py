"""Before/after: every scenario of configs/scenarios in every mode its task accepts, run by a
git revision (checked out into a temporary worktree) and by the working tree; the largest
difference per trajectory column. One JSON object.

    OPENBLAS_NUM_THREADS=1 python scripts/compare_trajectories.py [REV] [--modes qp,qp_mpc] [--only group_] [--tol 1e-9]

REV defaults to HEAD; ``--only`` keeps the scenarios whose name contains it. Timing columns (``*_us``) are not compared. A run whose columns differ
by more than ``--tol`` is listed under ``changed`` with its worst columns.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from qpctl.controller import TASK_MODES

REPO = Path(__file__).resolve().parents[1]


def _arg(flag: str, default: str) -> str:
    return sys.argv[sys.argv.index(flag) + 1] if flag in sys.argv else default


def run(tree: Path, scenario: Path, mode: str, out: Path) -> dict[str, list[float]] | None:
    env = {"PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    p = subprocess.run([sys.executable, "-m", "sim.cli", "run", str(scenario), "--mode", mode, "--out", str(out),
                        "--no-figure"], capture_output=True, text=True, cwd=tree, env=env)
    if p.returncode:
        return None
    with open(out / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    return {k: _column([r[k] for r in rows]) for k in rows[0]}


def _column(values: list[str]) -> list:
    """Numbers, or the strings themselves for a column of text (the faults of each tick)."""
    try:
        return [float(v) if v not in ("", "nan") else float("nan") for v in values]
    except ValueError:
        return values


def worst(a: dict[str, list[float]], b: dict[str, list[float]]) -> dict[str, float]:
    diff = {}
    for k in a.keys() & b.keys():
        if k.endswith("_us"):
            continue
        if len(a[k]) != len(b[k]):
            diff[k] = float("inf")
            continue
        if any(isinstance(x, str) for x in a[k] + b[k]):  # text: equal or not at all
            diff[k] = 0.0 if a[k] == b[k] else float("inf")
            continue
        d = [abs(x - y) for x, y in zip(a[k], b[k]) if not (x != x and y != y)]
        diff[k] = max(d, default=0.0)
    return diff


def main() -> None:
    positional = [a for i, a in enumerate(sys.argv[1:], 1) if not a.startswith("--") and not sys.argv[i - 1].startswith("--")]
    rev = positional[0] if positional else "HEAD"
    modes = set(_arg("--modes", "").split(",")) - {""}
    tol = float(_arg("--tol", "1e-9"))
    only = _arg("--only", "")
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(old), rev], check=True,
                       capture_output=True)
        try:
            runs, changed, failed = 0, [], []
            for scn in sorted(s for s in (REPO / "configs" / "scenarios").glob("*.yaml") if only in s.stem):
                task = yaml.safe_load(scn.read_text()).get("task", "corridor_following")
                for mode in TASK_MODES[task]:
                    if modes and mode not in modes:
                        continue
                    runs += 1
                    before = run(old, old / "configs" / "scenarios" / scn.name, mode, Path(tmp) / "a")
                    after = run(REPO, scn, mode, Path(tmp) / "b")
                    if before is None or after is None:
                        failed.append(f"{scn.stem}:{mode}:{'before' if before is None else 'after'}")
                        continue
                    d = worst(before, after)
                    big = {k: v for k, v in sorted(d.items(), key=lambda kv: -kv[1]) if v > tol}
                    if big:
                        changed.append({"run": f"{scn.stem}:{mode}", "worst": dict(list(big.items())[:4])})
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(old)], capture_output=True)
    print(json.dumps({"script": "compare_trajectories", "revision": rev, "runs": runs, "tolerance": tol,
                      "unchanged": runs - len(changed) - len(failed), "changed": changed, "failed": failed}, indent=1))


if __name__ == "__main__":
    main()
