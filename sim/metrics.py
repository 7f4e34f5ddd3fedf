"""The measures of a run (ARCHITECTURE.md "Scenario files and results")."""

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
    """7.3.1's measure for a weak-right user: sum of |omega_intended - omega_th| dt over the ticks
    where the intended omega is below omega_th (rad); for other users the summed gap between
    the intended command and the command applied, ||v_int - u|| dt."""
    if model == "weak_right":
        th = params.get("omega_th", -0.1)
        w = rows["omega_int"]
        return float(np.sum(np.where(w < th, th - w, 0.0)) * dt)
    gap = np.hypot(rows["v_int"] - rows["v"], rows["omega_int"] - rows["omega"])
    return float(np.sum(gap) * dt)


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
