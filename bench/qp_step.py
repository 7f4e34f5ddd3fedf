"""Benchmark (not a test): the QP modes against the analytic blend on the same inputs, and a
solver table. Prints one JSON object; every figure comes from this one run.

- ``step``: median and p99 of SharedController.step for the analytic corridor assist (4.7) and
  for qp_projection / qp_interval, replaying the observations of two real runs (a drifting and
  a jerky user); ``ratio`` is QP over analytic (the issue's bound: at most 2.0).
- ``qp_mode_vs_bare_solves``: the qp mode's QP step (8 wall rows, the features, the sharing)
  against the time its solver calls take through qpsolvers, and against one call per level.
- ``qp_mode_by_solver``: the same ratio for each solver, with the step's own work (step minus
  its bare solves); ``qp_step_parts``: what such a tick cannot do without (the sharing level's
  tasks, quadprog's own call) against the same calls through qpsolvers.
- ``solvers``: the hierarchies that qp_interval builds on the same runs, solved by each solver
  of qpctl.hqp: median time and the largest violation of level 0 and of the held levels.
- ``scaling``: solve_hqp over its bare solves on random hierarchies of 2, 7 and 12 commands with
  8 to 128 rows: the overhead is about constant, so the ratio falls as the solves grow.
"""

from __future__ import annotations

import itertools
import json
import time
import warnings
from dataclasses import replace

import numpy as np
import qpsolvers
import quadprog

from qpctl.sharing import qp_interval
from qpctl.features.corridor import corridor_jacobian
from qpctl.hqp import SOLVER_OPTIONS, SOLVERS, quiet_stdout, solve_hqp
from qpctl.task import interval, track
from qpctl.controller import SharedController
from replay import observations, stats, step_times

REPEATS = 10


def hierarchies(setup, obs):
    """The levels qp_interval solves at each tick of the runs (with a level-0 box around the
    user's previous command)."""
    cfg, a = setup.controller, setup.controller.corridor_assist
    lim = setup.robot.limits
    out, u_prev = [], np.zeros(2)
    for o in obs:
        f = o.corridor
        if f is None or not f.valid:
            continue
        J = corridor_jacobian(f, cfg.corridor_mount)
        s = f.as_array()
        lower = np.minimum([a.x_f.lower_safe, a.theta_m.lower_safe], s)
        upper = np.maximum([a.x_f.upper_safe, a.theta_m.upper_safe], s)
        lo, hi = lim.level0_box(u_prev, cfg.dt)
        levels = [[interval("features", J, a.interval_gain * (lower - s), a.interval_gain * (upper - s))],
                  [track("user", o.v_op, np.array(a.metric))]]
        out.append((levels, lo, hi))
        u_prev = qp_interval(o.v_op, J, s, lower, upper, a.interval_gain, lo, hi, np.array(a.metric)).u
    return out


def solver_table(problems) -> dict:
    table = {}
    for solver in SOLVERS:
        times, worst_box, worst_level, failed = [], 0.0, 0.0, 0
        for levels, lo, hi in problems:
            t0 = time.perf_counter()
            r = solve_hqp(levels, lo, hi, solver=solver)
            times.append(time.perf_counter() - t0)
            if not r.ok:
                failed += 1
                continue
            worst_box = max(worst_box, float(np.max(np.maximum(lo - r.u, r.u - hi))))
            ref = solve_hqp(levels[:1], lo, hi, solver="quadprog")
            worst_level = max(worst_level, r.levels[0].residual - ref.levels[0].residual)
        table[solver] = {"median_us": round(float(np.median(times)) * 1e6, 1),
                         "max_box_violation": max(worst_box, 0.0), "max_level1_excess": worst_level, "failed": failed}
    return table


def guideline_calls(config, robot, obs) -> list:
    """The arguments of every qp_guideline call in one controller run over ``obs``."""
    from qpctl.sharing import guideline  # the modes call qp_guideline through this module
    from qpctl.sharing.guideline import qp_guideline

    calls = []
    guideline.qp_guideline = lambda *a, **k: (calls.append((a, k)), qp_guideline(*a, **k))[1]
    try:
        ctrl = SharedController(config, robot)
        for o in obs:
            ctrl.step(o)
    finally:
        guideline.qp_guideline = qp_guideline
    return calls


def tick_times(solver: str, a, k) -> tuple[float, float, float, float, int]:
    """One recorded tick, in microseconds: its QP step (qp_guideline), solve_hqp on its levels,
    the bare solves of the calls it makes and of one call per level, each timed alone, and the
    number of calls made (all 0 when the closed form needs none)."""
    from qpctl.sharing import blend_tasks, qp_guideline

    safety, task, v_op, v_r, A, lo, hi, metric = a[:8]
    levels = [lv for lv in (safety, task) if lv] + [blend_tasks(v_op, v_r, A, metric)]
    trace: list = []
    solve_hqp(levels, lo, hi, solver, trace=trace)
    if not trace:
        return 0.0, 0.0, 0.0, 0.0, 0
    t0 = time.perf_counter_ns()
    qp_guideline(*a, **k)
    t_mode = time.perf_counter_ns() - t0
    t0 = time.perf_counter_ns()
    solve_hqp(levels, lo, hi, solver)
    t_hqp = time.perf_counter_ns() - t0
    made = every = 0
    with quiet_stdout():  # (OSQP's polishing note; the JSON goes to stdout)
        for P, q, G, h, solved in trace:
            t0 = time.perf_counter_ns()
            qpsolvers.solve_qp(P, q, G, h, solver=solver, **SOLVER_OPTIONS.get(solver, {}))
            dt = time.perf_counter_ns() - t0
            every += dt
            made += dt if solved else 0
    return t_mode / 1e3, t_hqp / 1e3, made / 1e3, every / 1e3, sum(t[4] for t in trace)


def guideline_overhead(config, robot, obs, calls: list) -> dict:
    """The qp mode (8 wall rows, the features, the sharing) against the solver calls under it.

    Each tick's qp_guideline call is recorded in a controller run, then timed alone (its QP
    step: the sharing level built from v_op, v_r and A, and the cascade), together with
    solve_hqp on the same levels and the bare solves of the very problems it poses (recorded
    by solve_hqp's trace), each through qpsolvers with the same solver, timed alone. Two
    floors: the calls the step makes, and one call per level as a plain cascade makes them
    (the levels that the current command already meets are proved so without a call).
    """
    step = step_times(config, robot, obs, REPEATS)
    rows = [tick_times(config.solver, a, k) for a, k in calls]
    mode, hqp, made, every, n_calls = np.array(rows).T
    solved = made > 0
    per_tick = np.tile(solved, REPEATS)
    med = {name: float(np.median(v[solved])) for name, v in
           (("mode", mode), ("hqp", hqp), ("made", made), ("every", every))}
    return {"controller_step": stats(step), "controller_step_with_solves": stats(step[per_tick]),
            "qp_step": stats(mode[solved]), "solve_hqp": stats(hqp[solved]),
            "bare_solves_made": stats(made[solved]), "bare_solves_one_per_level": stats(every[solved]),
            "ticks_without_solver_call": round(float(1 - solved.mean()), 3),
            "calls_per_solver_tick": round(float(n_calls[solved].mean()), 3),
            "ratio_qp_step_over_calls_made": round(med["mode"] / med["made"], 3),
            "ratio_qp_step_over_one_call_per_level": round(med["mode"] / med["every"], 3),
            "ratio_solve_hqp_over_calls_made": round(med["hqp"] / med["made"], 3),
            "ratio_solve_hqp_over_one_call_per_level": round(med["hqp"] / med["every"], 3),
            "ratio_controller_step_over_one_call_per_level": round(
                float(np.median(step[per_tick])) / med["every"], 3)}


def step_parts(calls: list) -> dict:
    """What a qp-mode tick that calls quadprog (``calls``, recorded with it) cannot do without, in microseconds (medians over
    the solver ticks, each part timed alone in this one run): building the sharing level
    (blend_tasks: two validated tasks from v_op, v_r and A), quadprog's own call on the problems
    the step poses (its Python wrapper and the solve, without qpsolvers), and the same calls
    through qpsolvers (the bound's denominator)."""
    from qpctl.sharing import blend_tasks

    sharing, alone, through = [], [], []
    for a, _ in calls:
        safety, task, v_op, v_r, A, lo, hi, metric = a[:8]
        t0 = time.perf_counter_ns()
        last = blend_tasks(v_op, v_r, A, metric)
        t_sharing = time.perf_counter_ns() - t0
        trace: list = []
        solve_hqp([lv for lv in (safety, task) if lv] + [last], lo, hi, "quadprog", trace=trace)
        made = [t[:4] for t in trace if t[4]]
        if not made:
            continue
        t_alone = t_through = 0
        for P, q, G, h in made:
            t0 = time.perf_counter_ns()
            quadprog.solve_qp(P, -q, -G.T, -h)
            t_alone += time.perf_counter_ns() - t0
            t0 = time.perf_counter_ns()
            qpsolvers.solve_qp(P, q, G, h, solver="quadprog")
            t_through += time.perf_counter_ns() - t0
        sharing.append(t_sharing / 1e3)
        alone.append(t_alone / 1e3)
        through.append(t_through / 1e3)
    return {"sharing_level_us": round(float(np.median(sharing)), 1), "quadprog_alone_us": round(float(np.median(alone)), 1),
            "through_qpsolvers_us": round(float(np.median(through)), 1), "solver_ticks": len(sharing)}


def overhead_by_solver(config, robot, obs, calls: list) -> dict:
    """The qp mode's QP step against the bare solves of the calls it makes, for each solver,
    and the step's own work (the median, tick by tick, of the step minus its bare solves). That
    work includes what the step's solver call adds to the bare one: nothing for quadprog, which
    the step calls without qpsolvers, and for OSQP the redirection of stdout on each call.
    ``calls`` are those recorded with ``config.solver``; the other solvers' are recorded here."""
    out = {}
    for solver in SOLVERS:
        cfg = replace(config, solver=solver)
        recorded = calls if solver == config.solver else guideline_calls(cfg, robot, obs)
        rows = np.array([tick_times(solver, a, k) for a, k in recorded]).reshape(-1, 5)
        rows = rows[rows[:, 2] > 0]
        if not len(rows):
            out[solver] = {"solver_ticks": 0}
            continue
        mode, made = rows[:, 0], rows[:, 2]
        out[solver] = {"qp_step_us": round(float(np.median(mode)), 1), "bare_solves_made_us": round(float(np.median(made)), 1),
                       "step_minus_solves_us": round(float(np.median(mode - made)), 1),
                       "ratio": round(float(np.median(mode) / np.median(made)), 3), "solver_ticks": int(rows.shape[0])}
    return out


def scaling(rng: np.random.Generator, cases: int = 200) -> dict:
    """How the cascade's overhead over its bare solves shrinks as problems grow: random
    hierarchies of m commands (2: a wheelchair; 7: an arm's joint velocities; 12: two arms), a level of k
    distance-like rows that the command 0 does not meet (so that it needs a solve), and a
    tracking level below, in a box; solve_hqp against the bare calls it makes."""
    out = {}
    for m, k in itertools.product((2, 7, 12), (8, 32, 128)):
        hqp, bare = [], []
        for _ in range(cases):
            G = rng.normal(size=(k, m))
            b = rng.uniform(-1.0, 0.3, k)  # some rows ask for motion away from 0
            levels = [[interval("rows", G, b, np.inf)], [track("user", rng.uniform(-1, 1, m))]]
            lo, hi = -np.ones(m), np.ones(m)
            trace: list = []
            solve_hqp(levels, lo, hi, trace=trace)
            t0 = time.perf_counter_ns()
            solve_hqp(levels, lo, hi)
            hqp.append(time.perf_counter_ns() - t0)
            t = 0
            for P, q, Gq, h, solved in trace:
                if solved:
                    t0 = time.perf_counter_ns()
                    qpsolvers.solve_qp(P, q, Gq, h, solver="quadprog")
                    t += time.perf_counter_ns() - t0
            bare.append(t)
        hqp_us, bare_us = np.median(hqp) / 1e3, np.median(bare) / 1e3
        out[f"m={m},rows={k}"] = {"solve_hqp_us": round(float(hqp_us), 1), "bare_us": round(float(bare_us), 1),
                                  "ratio": round(float(hqp_us / bare_us), 3)}
    return out


def main() -> None:
    warnings.simplefilter("ignore")  # qpsolvers' sparse-conversion notes for osqp and clarabel
    setup, obs = observations("assisted_corridor_drift", "assisted_corridor_jerky")
    cfg = setup.controller
    steps = {m: step_times(replace(cfg, mode=m), setup.robot, obs, REPEATS)
             for m in ("analytic", "qp_projection", "qp_interval")}
    base = np.median(steps["analytic"])
    qp = replace(cfg, mode="qp", solver="quadprog")  # the default solver, which step_parts times alone
    calls = guideline_calls(qp, setup.robot, obs)
    print(json.dumps({
        "benchmark": "qp_step",
        "step": {m: stats(v) for m, v in steps.items()},
        "ratio_median": {m: round(float(np.median(steps[m]) / base), 3) for m in ("qp_projection", "qp_interval")},
        "qp_mode_vs_bare_solves": guideline_overhead(qp, setup.robot, obs, calls),
        "qp_mode_by_solver": overhead_by_solver(qp, setup.robot, obs, calls),
        "qp_step_parts": step_parts(calls),
        "solvers": solver_table(hierarchies(setup, obs)),
        "scaling": scaling(np.random.default_rng(0)),
    }))


if __name__ == "__main__":
    main()
