"""The measures of a run, and their aggregates over trials (docs/outputs.md describes each)."""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING

import numpy as np

from qpctl.frames import wrap_angle

if TYPE_CHECKING:
    from .runner import Setup


def contact_events(clearance: np.ndarray) -> int:
    """Count the ticks where the footprint starts to touch (clearance falls to 0)."""
    touching = clearance <= 0.0
    return int(np.sum(touching[1:] & ~touching[:-1]) + (1 if touching.size and touching[0] else 0))


def user_exertion(model: str, params: dict, rows: dict[str, np.ndarray], dt: float) -> float:
    """How much turning the user wants and does not get [rad], the same unit for every user.

    A weak-right user (7.3.1): sum of (omega_th - omega_intended) dt over the ticks where the
    intended omega is below omega_th, the turn they cannot signal. Any other user: sum of
    |omega_intended - omega| dt, the gap between the turn rate intended and the one applied
    (the speed gap is :func:`speed_gap`, in metres, kept apart so the two units never add)."""
    if model == "weak_right":
        th = params.get("omega_th", -0.1)
        w = rows["omega_int"]
        return float(np.sum(np.where(w < th, th - w, 0.0)) * dt)
    return float(np.sum(np.abs(rows["omega_int"] - rows["omega"])) * dt)


def speed_gap(rows: dict[str, np.ndarray], dt: float) -> float:
    """Sum of |v_intended - v| dt [m]: the distance the user meant to drive and did not (or
    drove unasked)."""
    return float(np.sum(np.abs(rows["v_int"] - rows["v"])) * dt)


def aggregate(trials: list[dict]) -> dict:
    """The metrics of several trials of one mode, each aggregate named by how it is made:
    ``_total`` sums over the trials, ``_min`` / ``_max`` / ``_mean`` take that over them,
    ``_trials`` counts the trials where it holds."""
    def values(key: str) -> list:
        return [m[key] for m in trials if m.get(key) is not None]

    reached = values("time_to_goal")
    return {
        "trials": len(trials),
        "collisions_total": int(sum(values("collisions"))),
        "trials_with_collision": sum(1 for m in trials if m["collisions"] > 0),
        "min_clearance_min": float(min(values("min_clearance"))),
        "min_clearance_mean": float(np.mean(values("min_clearance"))),
        "reached_goal_trials": sum(1 for m in trials if m["reached_goal"]),
        "time_to_goal_mean": float(np.mean(reached)) if reached else None,
        "user_exertion_mean": float(np.mean(values("user_exertion"))),
        "clamped_ticks_total": int(sum(values("clamped_ticks"))),
        "bound_violations_total": int(sum(values("bound_violations"))),
    }


def summarise(setup: "Setup", rows: dict[str, np.ndarray], goal: np.ndarray, door_passed: bool = False) -> dict:
    """``door_passed``: the doorway task's success (in front of the doorway for the autonomous
    law, through it for a shared mode), decided by the runner."""
    scn = setup.scenario
    t, x, y, th = rows["t"], rows["x"], rows["y"], rows["theta"]
    dt = scn.dt
    dist_goal = np.hypot(x - goal[0], y - goal[1])
    reached = np.nonzero(dist_goal <= 0.5)[0]
    passed = door_passed
    exertion = user_exertion(scn.user.model, scn.user.params, rows, dt)
    faults = Counter(f for row in rows["faults"] for f in str(row).split(";") if f)
    step = rows["step_us"]
    qp = rows["qp_us"][np.isfinite(rows["qp_us"])]
    metrics = {
        "collisions": contact_events(rows["clearance"]),
        "social_encroachments": 0,
        "user_exertion": exertion,
        "speed_gap": speed_gap(rows, dt),
        "reached_goal": bool(reached.size or passed),
        "time_to_goal": float(t[reached[0]]) if reached.size else (float(t[-1]) if passed else None),
        "min_clearance": float(np.min(rows["clearance"])),
        "min_distance_people": None,
        "bound_violations": int(np.sum(rows["bound_violation"])),
        "clamped_ticks": int(np.sum(rows["clamped"])),
        # the whole SharedController.step (for an analytic mode, its blend), and for a QP mode
        # the time inside the solver calls alone
        "solve_time_us": {"median": float(np.median(step)), "p99": float(np.percentile(step, 99))},
        "qp_solver_time_us": ({"median": float(np.median(qp)), "p99": float(np.percentile(qp, 99))}
                              if qp.size else None),
        "max_blend_step": {
            "v": float(np.max(np.abs(np.diff(rows["v_blend"])), initial=0.0)),
            "omega": float(np.max(np.abs(np.diff(rows["omega_blend"])), initial=0.0)),
        },
    }
    metrics.update(_task_metrics(setup, rows, passed))
    return {
        "scenario": scn.name,
        "task": scn.task,
        "mode": scn.mode,
        "seed": scn.seed,
        "user": scn.user.model,
        "final_pose": [float(x[-1]), float(y[-1]), float(th[-1])],
        "duration": float(t[-1]),
        "metrics": metrics,
        "faults": dict(faults),
    }


def _task_metrics(setup: "Setup", rows, passed: bool) -> dict:
    if setup.door is None:
        return {
            "final_lateral_offset": float(rows["y"][-1]),
            "final_heading": float(rows["theta"][-1]),
        }
    d = setup.door
    heading_err = float(wrap_angle(rows["theta"][-1] - d.normal_heading))
    r = rows["r_true"][np.isfinite(rows["r_true"])]
    return {
        "door_passed": passed,
        "final_heading_error": heading_err,
        "min_r": float(np.min(r)) if r.size else None,
        "min_door_clearance": float(np.min(rows["door_clearance"])),
    }
