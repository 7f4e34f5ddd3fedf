"""Benchmark (not a test): time of SharedController.step for the corridor-assist case (4.7)
and for the distance-to-danger sharing (7.7). Prints one JSON object.

The inputs are the observations of a real run (the default scenario, a drifting user), so the
activations take the mix of values they take in use; each is replayed through a fresh
controller many times.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np

from qpctl.controller import Observation, SharedController
from sim.config import CONFIGS, load_scenario
from sim.runner import observe, prepare

REPEATS = 20


def corridor_observations():
    scn, base = load_scenario(CONFIGS / "scenarios" / "assisted_corridor_drift.yaml")
    setup = prepare(scn, base)
    from sim.runner import simulate

    run = simulate(setup)
    r = run.rows
    obs = [observe(setup, t, np.array([x, y, th]), np.array([v, w]))
           for t, x, y, th, v, w in zip(r["t"], r["x"], r["y"], r["theta"], r["v_op_raw"], r["omega_op_raw"])]
    return setup, obs


def navigation_observations(n: int, rng: np.random.Generator):
    d = rng.uniform(0.0, 4.0, n)  # spans no, partial and full assistance of (7.8)
    return [Observation(t=0.05 * k, v_op=rng.uniform(-0.3, 1.0, 2), joystick_t=0.05 * k, v_r=rng.uniform(-0.3, 1.0, 2),
                        danger_distance=float(d[k]), confidence=float(rng.uniform())) for k in range(n)]


def time_steps(make_controller, observations) -> np.ndarray:
    times = []
    for _ in range(REPEATS):
        ctrl = make_controller()
        for obs in observations:
            t0 = time.perf_counter_ns()
            ctrl.step(obs)
            times.append(time.perf_counter_ns() - t0)
    return np.array(times) / 1e3


def stats(us: np.ndarray) -> dict:
    return {"median_us": round(float(np.median(us)), 2), "p99_us": round(float(np.percentile(us, 99)), 2),
            "steps": int(us.size)}


def main() -> None:
    setup, obs = corridor_observations()
    corridor = time_steps(lambda: SharedController(setup.controller, setup.robot), obs)
    nav_cfg = replace(setup.controller, task="navigation", mode="analytic")
    nav = time_steps(lambda: SharedController(nav_cfg, setup.robot), navigation_observations(len(obs), np.random.default_rng(0)))
    print(json.dumps({"benchmark": "analytic_step", "corridor_assist_4_7": stats(corridor),
                      "linear_sharing_7_7": stats(nav)}))


if __name__ == "__main__":
    main()
