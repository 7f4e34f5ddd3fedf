"""Benchmark (not a test): SharedController.step of a git revision and of the working tree, in
one run, on the same replayed observations. Prints one JSON object.

    OPENBLAS_NUM_THREADS=1 python bench/ticks_before_after.py [REV] [--rounds 5]

    OPENBLAS_NUM_THREADS=1 python bench/ticks_before_after.py [REV] --interleave [--passes 30] [--only TASK]

REV (default HEAD) is checked out into a temporary worktree. Each round runs one timing process
per tree and task x mode, old and new alternating, so that a load that comes and goes falls on
both alike; a figure is the median over every step of every round. With ``--interleave`` the
processes of every tree x mode of a task run side by side, each holding its controller's inputs,
and replay the run in turn, one whole replay each (well under a second), ``--passes`` times: a
machine whose speed drifts over minutes then slows both trees and every mode alike, where rounds
of separate processes each caught it at another speed (interleaving only a mode's two trees left
the ratio between modes to the drift: three runs put the corridor's qp/analytic ratio of nearly
the same code at 1.70 to 2.03). ``--only`` times one task of ``CASES``. ``ratio_to_analytic``: each
mode's median over the analytic mode's of the same task and tree (issue bound: the corridor
qp-mode tick at most 2.0 times the analytic tick); ``new_over_old``: the new tree's median over
the old one's for the same mode (not slower: at most 1, within the noise the rounds show); the
same three from the means (``*_mean``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
# the replayed runs of each task (real users' traces replayed, bench/replay.py), and the modes timed
CASES = {
    "corridor_following": (("assisted_corridor_drift", "assisted_corridor_jerky"),
                           ("analytic", "qp", "qp_projection", "qp_interval")),
    "navigation": (("navigation_weak_right",), ("analytic", "qp_linear", "qp")),
}
REPEATS = 3

TIMER = r"""
import json, sys
from dataclasses import replace
import numpy as np
sys.path.insert(0, "bench")
from replay import step_times
from sim.config import CONFIGS, load_scenario
from sim.runner import observe, prepare, simulate
from sim.users import IdealUser
task, mode, repeats, scenarios = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
obs, setup = [], None
for name in scenarios:  # each tree simulates the same scenarios and replays what its users did
    scn, base = load_scenario(CONFIGS / "scenarios" / f"{name}.yaml")
    setup = prepare(scn, base)
    r = simulate(setup).rows
    goal = np.array(scn.user.goal if scn.user.goal is not None else (setup.world.length - 2.0, 0.0))
    route = IdealUser(goal=goal) if task == "navigation" else None  # the v_r of (7.7), as in a run
    shift = obs[-1].t + scn.dt if obs else 0.0
    obs += [observe(setup, t + shift, np.array([x, y, th]), np.array([v, w]), route)
            for t, x, y, th, v, w in zip(r["t"], r["x"], r["y"], r["theta"], r["v_op_raw"], r["omega_op_raw"])]
config = replace(setup.controller, mode=mode)
if repeats == 0:  # interleaved: one replay per line read, until the input ends
    for _ in sys.stdin:
        print(json.dumps([float(x) for x in step_times(config, setup.robot, obs, 1)]), flush=True)
else:
    print(json.dumps([float(x) for x in step_times(config, setup.robot, obs, repeats)]))
"""

def _env(tree: Path) -> dict[str, str]:
    """A timing process's environment: one BLAS thread, imports from ``tree`` only."""
    return {"OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"}


def _time(tree: Path, task: str, mode: str, scenarios) -> list[float]:
    out = subprocess.run([sys.executable, "-c", TIMER, task, mode, str(REPEATS), *scenarios], cwd=tree,
                         capture_output=True, text=True, check=True, env=_env(tree))
    return json.loads(out.stdout)


def _interleaved(runs: dict[tuple[str, str], Path], task: str, scenarios, passes: int) -> dict[tuple[str, str], list[float]]:
    """One process per (tree, mode) of ``runs`` (its tree's path), all alive; each pass replays the
    run once in every one of them in turn."""
    procs = {key: subprocess.Popen([sys.executable, "-c", TIMER, task, key[1], "0", *scenarios], cwd=path,
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=_env(path))
             for key, path in runs.items()}
    times: dict[tuple[str, str], list[float]] = {key: [] for key in runs}
    try:
        for _ in range(passes):
            for key, proc in procs.items():
                proc.stdin.write("go\n")
                proc.stdin.flush()
                times[key] += json.loads(proc.stdout.readline())
    finally:
        for proc in procs.values():
            proc.stdin.close()
            proc.wait()
    return times


def main() -> None:
    valued = {"--rounds", "--passes", "--only"}  # (their values are not the revision)
    argv = sys.argv[1:]
    args = [a for k, a in enumerate(argv) if not a.startswith("--") and (k == 0 or argv[k - 1] not in valued)]
    rev = args[0] if args else "HEAD"
    given = {flag: argv[argv.index(flag) + 1] if argv.index(flag) + 1 < len(argv) else ""
             for flag in valued if flag in argv}
    if not all(given.get(flag, "1").isdigit() and int(given.get(flag, "1")) > 0 for flag in ("--rounds", "--passes")):
        print("ticks_before_after: --rounds and --passes take a positive integer", file=sys.stderr)
        sys.exit(2)
    rounds, passes = int(given.get("--rounds", 5)), int(given.get("--passes", 30))
    interleave = "--interleave" in sys.argv
    only = given.get("--only")
    if only is not None and only not in CASES:
        print(f"ticks_before_after: --only takes one of {', '.join(CASES)}", file=sys.stderr)
        sys.exit(2)
    cases = {task: spec for task, spec in CASES.items() if only in (None, task)}
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "worktree", "add", "--detach", str(old), rev], cwd=REPO, check=True,
                       capture_output=True)
        try:
            times = {tree: {(task, mode): [] for task, (_, modes) in cases.items() for mode in modes}
                     for tree in ("old", "new")}
            for task, (scenarios, modes) in cases.items():
                if interleave:  # every tree x mode of the task in turn, pass after pass
                    got = _interleaved({(tree, mode): path for mode in modes for tree, path in (("old", old), ("new", REPO))},
                                       task, scenarios, passes)
                    for (tree, mode), t in got.items():
                        times[tree][(task, mode)] += t
                    continue
                for mode in modes:  # old and new alternating, round after round
                    for _ in range(rounds):
                        for tree, path in (("old", old), ("new", REPO)):
                            times[tree][(task, mode)] += _time(path, task, mode, scenarios)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=REPO, check=False)
    result = {"benchmark": "ticks_before_after", "rev": rev,
              **({"interleaved_passes": passes} if interleave else {"rounds": rounds})}
    for task, (_, modes) in cases.items():
        entry = {}
        for mode in modes:
            med = {tree: float(np.median(times[tree][(task, mode)])) for tree in ("old", "new")}
            base = {tree: float(np.median(times[tree][(task, "analytic")])) for tree in ("old", "new")}
            # the mean too: where a mode's ticks fall in two clusters (the HQP's shortcut or its
            # cascade, about half each), the median sits in the gap and jumps with either side
            mean = {tree: float(np.mean(times[tree][(task, mode)])) for tree in ("old", "new")}
            base_mean = {tree: float(np.mean(times[tree][(task, "analytic")])) for tree in ("old", "new")}
            entry[mode] = {"old_median_us": round(med["old"], 1), "new_median_us": round(med["new"], 1),
                           "new_over_old": round(med["new"] / med["old"], 3),
                           "ratio_to_analytic": {t: round(med[t] / base[t], 3) for t in ("old", "new")},
                           "old_mean_us": round(mean["old"], 1), "new_mean_us": round(mean["new"], 1),
                           "new_over_old_mean": round(mean["new"] / mean["old"], 3),
                           "ratio_to_analytic_mean": {t: round(mean[t] / base_mean[t], 3) for t in ("old", "new")}}
        result[task] = entry
    print(json.dumps(result))


if __name__ == "__main__":
    main()
