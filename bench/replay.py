"""Shared by the step benchmarks: the observations of real runs, replayed through fresh
controllers, and the timing of each step."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from qpctl.controller import SharedController
from sim.config import CONFIGS, load_scenario
from sim.runner import observe, prepare, simulate


def observations(*names: str):
    """The observations each tick of the named scenarios, in order, and the last setup. Each
    run's clock continues the previous one's (a controller refuses a time stamp that goes back)."""
    obs, setup = [], None
    for name in names:
        scn, base = load_scenario(CONFIGS / "scenarios" / f"{name}.yaml")
        setup = prepare(scn, base)
        r = simulate(setup).rows
        run = [observe(setup, t, np.array([x, y, th]), np.array([v, w]))
               for t, x, y, th, v, w in zip(r["t"], r["x"], r["y"], r["theta"], r["v_op_raw"], r["omega_op_raw"])]
        shift = obs[-1].t + scn.dt if obs else 0.0
        obs += [replace(o, t=o.t + shift, joystick_t=o.joystick_t + shift) for o in run]
    return setup, obs


def step_times(config, robot, obs, repeats: int) -> np.ndarray:
    """Microseconds of each SharedController.step, over ``repeats`` replays."""
    out = []
    for _ in range(repeats):
        ctrl = SharedController(config, robot)
        for o in obs:
            t0 = time.perf_counter_ns()
            ctrl.step(o)
            out.append(time.perf_counter_ns() - t0)
    return np.array(out) / 1e3


def stats(us: np.ndarray) -> dict:
    return {"median_us": round(float(np.median(us)), 1), "p99_us": round(float(np.percentile(us, 99)), 1),
            "steps": int(us.size)}
