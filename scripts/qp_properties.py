"""The QP recasts against the analytic blends (issue 3), one JSON object:

- the largest gap between each QP form and its analytic blend where no bound binds, over 5,000
  seeded random cases: qp_linear and qp_guideline against (7.7), qp_doorway against (4.13),
  qp_projection with binary activations against (4.7);
- the Lipschitz constant L of the command along smooth feature paths that cross the safe
  intervals, for the analytic continuous-inverse blend and each QP mode (the paths and the
  measure of tests/test_blend_qp.py), on its 4 seeds and on 20 more, and for qp_interval with
  the servo gain lambda as its interval gain (why the intervals have their own gain).

    OPENBLAS_NUM_THREADS=1 python scripts/qp_properties.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from qpctl.sharing import doorway_blend, linear_blend, projection_blend
from qpctl.sharing import qp_doorway, qp_guideline, qp_linear, qp_projection
from qpctl.controller import CorridorAssist
from qpctl.features.corridor import CorridorFeatures, corridor_jacobian, desired_theta_m
from qpctl.frames import Mount
from qpctl.task import barrier_constraint

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_blend_qp import METRIC, path_lipschitz  # noqa: E402

WIDE = (np.full(2, -50.0), np.full(2, 50.0))
MOUNT = Mount(l=0.4, w=0.32, h=0.8)
PHYSICAL = 5.0  # beyond this a wheelchair's bounds would bind


def equivalences(rng: np.random.Generator, n: int) -> dict[str, float]:
    gap = dict.fromkeys(("qp_linear_vs_7_7", "qp_guideline_vs_7_7", "qp_doorway_vs_4_13",
                         "qp_projection_binary_vs_4_7"), 0.0)
    far = barrier_constraint("far", [5.0], [[1.0, 0.3]], 0.05, 2.0)  # a distance row that never binds
    for _ in range(n):
        v, v_r, A, alpha = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(0, 1, 2), rng.uniform()
        blend = linear_blend(v, v_r, A)
        gap["qp_linear_vs_7_7"] = max(gap["qp_linear_vs_7_7"], np.abs(qp_linear(v, v_r, A, *WIDE).u - blend).max())
        gap["qp_guideline_vs_7_7"] = max(gap["qp_guideline_vs_7_7"],
                                         np.abs(qp_guideline([far], [], v, v_r, A, *WIDE).u - blend).max())
        door = np.abs(qp_doorway(v, v_r[1], alpha, *WIDE).u - doorway_blend(v, v_r[1], alpha)).max()
        gap["qp_doorway_vs_4_13"] = max(gap["qp_doorway_vs_4_13"], door)
        f = CorridorFeatures(rng.uniform(-0.9, 0.9), rng.uniform(-0.7, 0.1))
        J = corridor_jacobian(f, MOUNT)
        e = np.array([f.x_f, f.theta_m - desired_theta_m(MOUNT)])
        h, lam = rng.integers(0, 2, 2).astype(float), rng.uniform(0.1, 2.0)
        for metric in (np.ones(2), METRIC):
            ref = projection_blend(v, J, e, h, lam, metric=metric).u
            if np.all(np.abs(ref) < PHYSICAL):
                got = qp_projection(v, J, e, h, lam, *WIDE, metric=metric).u
                gap["qp_projection_binary_vs_4_7"] = max(gap["qp_projection_binary_vs_4_7"], np.abs(got - ref).max())
    return {k: float(v) for k, v in gap.items()}


def main() -> None:
    rounded = lambda d: {k: round(v, 3) for k, v in d.items()}  # noqa: E731
    print(json.dumps({
        "script": "qp_properties",
        "equivalence_max_gap": equivalences(np.random.default_rng(0), 5000),
        "lipschitz_test_seeds": rounded(path_lipschitz(METRIC)),
        "lipschitz_20_more_seeds": rounded(path_lipschitz(METRIC, seeds=range(4, 24))),
        "lipschitz_interval_gain_lambda": rounded(path_lipschitz(METRIC, interval_gain=CorridorAssist().lam)),
    }, indent=1))


if __name__ == "__main__":
    main()
