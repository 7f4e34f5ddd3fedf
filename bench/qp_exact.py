"""Benchmark (not a test): the issue's table of exact priorities. Random equality levels with
the bounds at +/-1000, 200 cases per shape, each solver alone (no fallback), against the
closed-form elimination optimum (tests/hqp_reference.py); a case counts where the optimum
lies inside the bounds. Prints one JSON object: per solver and shape, [wrong, of which marked
optimal].

    python bench/qp_exact.py [CASES]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from hqp_reference import elimination_optimum, level_scale, lexicographically_worse  # noqa: E402

from qpctl.hqp import SOLVERS, solve_hqp  # noqa: E402
from qpctl.task import equality  # noqa: E402

SHAPES = [(7, (3, 3, 3), False), (7, (2, 2, 2), False), (3, (1, 1, 2), False), (3, (1, 1, 2), True),
          (6, (2, 3, 2), True), (12, (4, 3, 4), True)]


def main() -> None:
    cases = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    out = {}
    for solver in SOLVERS:
        for m, rows, scaled in SHAPES:
            rng = np.random.default_rng(1)
            wrong = marked = judged = 0
            for _ in range(cases):
                levels = [[equality(f"l{p}", rng.normal(size=(k, m)) * (rng.choice([0.1, 10.0], size=(k, 1))
                                                                         if scaled else 1.0),
                                    rng.normal(size=k), rng.uniform(0.1, 10, k))] for p, k in enumerate(rows)]
                u, ref = elimination_optimum(levels, m)
                if np.any(np.abs(u) >= 1000.0):
                    continue
                judged += 1
                r = solve_hqp(levels, -1000.0 * np.ones(m), 1000.0 * np.ones(m), solver=solver, fallback=())
                got = [lv.residual for lv in r.levels] if r.levels else [np.inf] * len(levels)
                if lexicographically_worse(got, ref, [level_scale(lv, u) for lv in levels]):
                    wrong += 1
                    marked += r.ok
            out[f"{solver}|m={m},rows={rows}{',scaled' if scaled else ''}"] = [wrong, marked, judged]
    print(json.dumps({"benchmark": "qp_exact", "cases_per_shape": cases, "wrong_marked_judged": out}))


if __name__ == "__main__":
    main()
