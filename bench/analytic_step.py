"""Benchmark (not a test): time of SharedController.step for the corridor-assist case (4.7)
and for the distance-to-danger sharing (7.7). Prints one JSON object.

The inputs are the observations of a real run (the default scenario, a drifting user), so the
activations take the mix of values they take in use; each is replayed through a fresh
controller many times.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from qpctl.controller import Observation
from replay import observations, stats, step_times

REPEATS = 20


def navigation_observations(n: int, rng: np.random.Generator):
    d = rng.uniform(0.0, 4.0, n)  # spans no, partial and full assistance of (7.8)
    return [Observation(t=0.05 * k, v_op=rng.uniform(-0.3, 1.0, 2), joystick_t=0.05 * k, v_r=rng.uniform(-0.3, 1.0, 2),
                        danger_distance=float(d[k]), confidence=float(rng.uniform())) for k in range(n)]


def main() -> None:
    setup, obs = observations("assisted_corridor_drift")
    corridor = step_times(setup.controller, setup.robot, obs, REPEATS)
    nav_cfg = replace(setup.controller, task="navigation", mode="analytic")
    nav = step_times(nav_cfg, setup.robot, navigation_observations(len(obs), np.random.default_rng(0)), REPEATS)
    print(json.dumps({"benchmark": "analytic_step", "corridor_assist_4_7": stats(corridor),
                      "linear_sharing_7_7": stats(nav)}))


if __name__ == "__main__":
    main()
