"""User intention in the loop (issue 11, "Show it"): how well the short-term goal predictor of
7.2.2 / 8.5.2 reads four simulated users on routes through a corridor with doors into a hallway
with a group, against the hindsight-optimisation baseline; the same after learning C_U with
max-ent IRL; and what the confidence P_g buys in the sharing of chapter 7.

World: ``intent_hallway`` (sim/configs/scenarios): a 2 m corridor, doors on the left at x = 5 m
and on the right at x = 9 m (1.2 m wide), a 4 m opening on the right at x = 13-17 m into a
hallway where two people stand side by side. Known goals: the three doors (each gap's centre on
the wall line) and the group's meeting point (6.3). Routes: ``group`` (along the corridor, into
the hallway, to the meeting point), ``door_right`` and ``door_left`` (through the side doors),
``corridor`` (straight on to x = 21 m, past every door: no known goal is the user's). Users:
``ideal``, ``weak_right`` (7.3.1, omega_th = -0.1 rad/s), ``tremor`` (5 Hz, 0.3 rad/s RMS) and
``driver`` (fitted to the real WHILL drivers, setting 1; its predictor reads the stick through
that chair's full-deflection commands).

Prediction is measured on runs where the user drives alone (mode ``none``): the predictor
watches, nothing assists, so a goal cannot make itself come true. Ours runs online in the loop;
the baseline and the learned-cost variant are replayed on the same logged (pose, joystick)
streams (ours replayed reproduces the online goals exactly: ``replay_reproduces_online``).

* ``direction_within_30deg``: over every tick with a goal at which the chair then travels at
  least 0.2 m in 2 s, the share whose goal bearing (from the chair) lies within 30 degrees of
  the bearing of that travel.
* ``lead_time_s``: on the routes whose end is a known goal (group: the meeting point; the door
  routes: their door) and runs that arrive (within d_min = 0.5 m of it), the time before
  arrival from which the predicted goal is that goal and stays so until arrival (0 when it is
  not at the last tick before arrival), averaged over those runs. For ours the predicted goal is
  the one the planner gets; for the baseline its most probable goal.
* ``..._learned``: the same with C_U = theta^T f (8.6) learned per user by ``intent.irl`` from
  that user's own runs on other seeds (hindsight labels: where the chair was 2 s later);
  ``..._learned_real``: with the C_U learned the same way from the real WHILL drivers
  (../shared/data/wheelchair_joystick, intent.joystick_data; null when the data is absent);
  ``..._printed_rule``: ours with 7.2.2's re-prediction rule as printed (``drop_passed: false``:
  a goal driven past is kept until d_max behind). Ours reads the stick through the real
  drivers' likelihood (``likelihood: fitted``, intent.goals.FittedDirectionLikelihood) and a
  0.2 s filter (``stick_tau``, intent.stick_filter), the defaults; ``..._unfiltered``: the same
  with ``stick_tau: 0``; ``..._triangle``: (7.4)'s triangle corrected, unfiltered
  (``likelihood: direction``, ``stick_tau: 0``), the thesis's predictor, with
  ``goals_met_triangle``.

Sharing (``sharing``): per user and mode over the ``group`` and ``door_right`` routes and the
evaluation seeds: (7.7)-(7.9) with P_g (``pg``: ``analytic``, ``confidence: predicted``), the
same with P_g = 1 (``pg_one``), the chapter 8 QP with P_g (``qp_pg``: ``qp``, (7.7) under the
barriers on the laser's walls and people's intimate zones), the first two also with the real drivers' learned C_U (``pg_learned``,
``pg_one_learned``), policy blending with the baseline's predictor (``policy_blend``:
``hindsight``) and no assistance (``none``): collisions (walls and people), user exertion [rad],
the mean |u - v_op| of v [m/s] and omega [rad/s] (the user's command as the blend receives it),
goals reached, social encroachments.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/intent_eval.py [--seeds 3] [--workers 2]
        [--planner goto|riskrrt] [--sharing-only | --prediction-only]

``--planner riskrrt``: Risk-RRT (the scenario's planner block, sim.planning) plans toward the
predicted goal in the sharing runs instead of the go-to-goal planner, which drives straight at
it, through door frames; ``--sharing-only``: the sharing table alone; ``--prediction-only``: the
prediction measures alone (``sharing`` null).

Prints one JSON object. Runs take a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from intent.goals import stick_from_command  # noqa: E402
from intent.irl import FeatureMap, concatenate, fit_maxent, ring_demonstrations  # noqa: E402
from intent.joystick_data import parse_trace, trace_name  # noqa: E402
from qpctl.frames import wrap_angle  # noqa: E402
from sim.config import Scenario, load_scenario  # noqa: E402
from intent.goals import meeting_goals  # noqa: E402
from qpctl.fformation import fformation  # noqa: E402
from sim.humans import GroupScene, join_clearance  # noqa: E402
from sim.intention import INTENT_STREAM, IntentionLoop, crowd_scene  # noqa: E402
from sim.runner import prepare, simulate  # noqa: E402
from sim.users import DRIVER_FITS  # noqa: E402

SCENARIO = "intent_hallway"
# route: waypoints, the user's goal, the known goal it ends at (None: none)
ROUTES = {
    "group": ([[13.5, 0.0], [15.6, -1.2]], [15.8, -2.87], "meeting"),
    "door_right": ([[7.6, 0.3], [9.0, -0.5]], [9.0, -2.5], (9.0, -1.0)),
    "door_left": ([[3.6, -0.3], [5.0, 0.5]], [5.0, 2.5], (5.0, 1.0)),
    "corridor": ([], [21.0, 0.0], None),
}
SHARING_ROUTES = ("group", "door_right")
DRIVER_SETTING = 1
USERS = {"ideal": {}, "weak_right": {"omega_th": -0.1}, "tremor": {}, "driver": {"setting": DRIVER_SETTING}}
HORIZON_S = 2.0  # s: "where the user actually travelled over the next 2 s"
MIN_TRAVEL = 0.2  # m: below this the direction of travel is not defined
WITHIN = np.deg2rad(30.0)
TRAIN_SEEDS = (100, 101)
DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "wheelchair_joystick"


def real_theta(folder: Path = DATA) -> np.ndarray | None:
    """C_U learned by max-ent IRL from the real WHILL drivers' traces (the ``theta`` of
    scripts/fit_joystick.py's ``maxent``: all drivers, 2 s ahead, 72 directions); None without
    the data."""
    files = sorted(folder.glob("user*_s*.csv"))
    if not files:
        return None
    parts = []
    for f in files:
        for seg in parse_trace(f.read_text(), *trace_name(f.name)):
            parts.append(ring_demonstrations(FeatureMap(), seg.poses, seg.axes, int(round(HORIZON_S / seg.dt))).demos)
    return fit_maxent(concatenate(parts)).theta


def sharing_modes(theta_real: np.ndarray | None) -> dict:
    """name: (mode, intention changes) of the sharing comparison."""
    modes = {"none": ("none", {}),
             "pg": ("analytic", {"confidence": "predicted"}),
             "pg_one": ("analytic", {"confidence": "one"}),
             "qp_pg": ("qp", {"confidence": "predicted"}),
             "policy_blend": ("policy_blend", {"predictor": "hindsight", "params": {}})}
    if theta_real is not None:
        learned = {"likelihood": "learned", "theta": [float(x) for x in theta_real]}
        modes["pg_learned"] = ("analytic", {"confidence": "predicted", **learned})
        modes["pg_one_learned"] = ("analytic", {"confidence": "one", **learned})
    return modes


def _speed(user: str) -> float:
    return DRIVER_FITS[DRIVER_SETTING].gain[0] if user == "driver" else 0.4


def _route_length(route, goal, start) -> float:
    pts = np.vstack([start[:2], np.asarray(route, dtype=float).reshape(-1, 2), goal])
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def scenario(user: str, route: str, seed: int, mode: str, intention: dict | None = None,
             planner: str | None = None) -> tuple[Scenario, Path]:
    """intent_hallway with the user, route, mode and intention changes, validated; ``planner``
    ``riskrrt``: the scenario's planner block (sim.planning, its defaults) plans toward the
    predicted goal instead of the intention's go-to-goal planner (not in mode ``none``, which
    shares nothing)."""
    base, folder = load_scenario(SCENARIO)
    way, goal, _ = ROUTES[route]
    data = base.model_dump()
    data.update(seed=seed, mode=mode, duration=round(1.3 * _route_length(way, goal, base.robot.start) / _speed(user) + 8, 1))
    data["user"] = {**data["user"], "model": user, "params": USERS[user], "route": way, "goal": goal}
    intent = {**data["intention"], **(intention or {})}
    if user == "driver":  # the chair's own stick map: the WHILL's full-deflection commands
        gain = DRIVER_FITS[DRIVER_SETTING].gain
        intent["params"] = {**intent.get("params", {}), **({"u_max": gain, "u_min": (-gain[0], -gain[1])}
                                                           if intent.get("predictor", "bayes") == "bayes" else {})}
    data["intention"] = intent
    if planner is not None and mode != "none":
        data["planner"] = {"name": planner}
    return Scenario.model_validate(data), folder


def run_with_metrics(job: tuple) -> dict:
    """One simulated run: the logged columns the evaluation needs and the run's metrics."""
    scn, folder = scenario(*job)
    res = simulate(prepare(scn, folder))
    r = res.rows
    keep = ("t", "x", "y", "theta", "v", "omega", "v_op", "omega_op", "v_op_raw", "omega_op_raw", "goal_x", "goal_y",
            "goal_event")
    return {"job": job, "rows": {k: np.asarray(r[k]) for k in keep if k in r}, "metrics": res.result["metrics"]}


# --- replaying a predictor on a logged run -----------------------------------------------------


def replay(user: str, route: str, seed: int, rows: dict, intention: dict) -> dict:
    """The goals a predictor (the scenario's intention with ``intention`` changes) gives on the
    logged poses and joystick commands of a run: (goal_x, goal_y) per tick, NaN without a goal."""
    scn, folder = scenario(user, route, seed, "none", intention)
    setup = prepare(scn, folder)
    scene = GroupScene.from_world(scn.world.people, scn.world.groups, *setup.laser, setup.robot.footprint,
                                  setup.personal, setup.world.segments)
    social = crowd_scene(scene.crowd, setup.personal, setup.interaction)
    poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
    loop = IntentionLoop(setup.intention, np.random.default_rng([scn.seed, INTENT_STREAM]), scene.crowd, poses[0])
    gx, gy = np.full(len(poses), np.nan), np.full(len(poses), np.nan)
    for k, (t, pose) in enumerate(zip(rows["t"], poses)):
        p = loop.step(float(t), pose, np.array([rows["v_op_raw"][k], rows["omega_op_raw"][k]]), social)
        if p.has_goal:
            gx[k], gy[k] = p.goal.pose[:2]
    return {"goal_x": gx, "goal_y": gy}


def replay_job(job: tuple) -> dict:
    return replay(*job)


# --- the measures --------------------------------------------------------------------------------


def directions(rows: dict, goals: dict, dt: float) -> tuple[int, int]:
    """(ticks within 30 degrees, ticks counted) of the module docstring."""
    h = int(round(HORIZON_S / dt))
    x, y = rows["x"], rows["y"]
    n = len(x) - h
    if n <= 0:
        return 0, 0
    dx, dy = x[h:] - x[:n], y[h:] - y[:n]
    gx, gy = goals["goal_x"][:n], goals["goal_y"][:n]
    ok = (np.hypot(dx, dy) >= MIN_TRAVEL) & np.isfinite(gx)
    err = wrap_angle(np.arctan2(gy - y[:n], gx - x[:n]) - np.arctan2(dy, dx))
    return int(np.sum(np.abs(err[ok]) <= WITHIN)), int(np.sum(ok))


def lead_time(rows: dict, goals: dict, target: np.ndarray, d_min: float) -> float | None:
    """The lead time of the module docstring; None when the run does not arrive."""
    d = np.hypot(rows["x"] - target[0], rows["y"] - target[1])
    arrived = np.flatnonzero(d < d_min)
    if not arrived.size or arrived[0] == 0:
        return None
    a = arrived[0]
    right = np.hypot(goals["goal_x"][:a] - target[0], goals["goal_y"][:a] - target[1]) < 1e-6
    if not right[-1]:
        return 0.0
    first = a - int(np.argmin(right[::-1])) if not right.all() else 0
    return float(rows["t"][a] - rows["t"][first])


def target_of(route: str, meeting: np.ndarray) -> np.ndarray | None:
    end = ROUTES[route][2]
    if end is None:
        return None
    return meeting if end == "meeting" else np.asarray(end, dtype=float)


def learn_theta(runs: list[dict], user: str, dt: float) -> np.ndarray:
    """Max-ent IRL (intent.irl) on the user's training runs: hindsight labels, where the chair
    was 2 s later, among 72 directions on the circle through it."""
    scn, folder = scenario(user, "group", 0, "none")
    params = prepare(scn, folder).intention.goal_params  # the predictor's own stick map
    parts = []
    for r in runs:
        rows = r["rows"]
        poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
        commands = np.column_stack([rows["v_op_raw"], rows["omega_op_raw"]])
        axes = np.array([stick_from_command(u, params.u_min, params.u_max) for u in commands])
        parts.append(ring_demonstrations(FeatureMap(), poses, axes, int(round(HORIZON_S / dt)), stride=2).demos)
    return fit_maxent(concatenate(parts)).theta


def sharing_table(watched: list[dict], shared: list[dict], modes: dict, seeds: tuple[int, ...]) -> dict:
    """Per user and sharing mode over the sharing routes and ``seeds`` (module docstring)."""
    sharing: dict = {}
    for u in USERS:
        sharing[u] = {}
        for name, (mode, intent) in modes.items():
            if name == "none":
                runs = [w for w in watched if w["job"][0] == u and w["job"][1] in SHARING_ROUTES and w["job"][2] in seeds]
            else:
                runs = [w for w in shared if w["job"][0] == u and w["job"][3] == mode and w["job"][4] == intent]
            m = [w["metrics"] for w in runs]
            dv = np.concatenate([np.abs(w["rows"]["v"] - w["rows"]["v_op"]) for w in runs])
            dw = np.concatenate([np.abs(w["rows"]["omega"] - w["rows"]["omega_op"]) for w in runs])
            sharing[u][name] = {
                "runs": len(runs),
                "collisions": int(sum(x["collisions"] for x in m)),
                "social_encroachments": int(sum(x["social_encroachments"] for x in m)),
                "reached_goal": int(sum(bool(x["reached_goal"]) for x in m)),
                "user_exertion_rad": round(float(np.mean([x["user_exertion"] for x in m])), 4),
                "disagreement_v_mps": round(float(np.mean(dv)), 4),
                "disagreement_omega_radps": round(float(np.mean(dw)), 4),
            }
    return sharing


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="evaluation seeds 0..N-1")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--planner", choices=("goto", "riskrrt"), default="goto",
                    help="what plans toward the predicted goal in the sharing runs")
    ap.add_argument("--sharing-only", action="store_true", help="the sharing table alone (no prediction measures)")
    ap.add_argument("--prediction-only", action="store_true", help="the prediction measures alone (no sharing table)")
    args = ap.parse_args(argv)
    if args.sharing_only and args.prediction_only:
        print("intent_eval: --sharing-only and --prediction-only exclude each other", file=sys.stderr)
        return 2
    if args.seeds < 1 or args.workers < 1:
        print("intent_eval: --seeds and --workers must be at least 1", file=sys.stderr)
        return 2
    seeds = tuple(range(args.seeds))
    base, folder = load_scenario(SCENARIO)
    dt = base.dt
    d_min = base.intention.predictor_params().d_min
    start = np.asarray(base.robot.start, dtype=float)
    group = fformation(np.asarray(base.world.groups[0].members, dtype=float))
    meeting = meeting_goals([group], start, join_clearance(prepare(base, folder).robot.footprint))[0, :2]

    theta_real = real_theta()
    modes = sharing_modes(theta_real)
    planner = None if args.planner == "goto" else args.planner
    routes, watch_seeds = (SHARING_ROUTES, seeds) if args.sharing_only else (tuple(ROUTES), seeds + TRAIN_SEEDS)
    watch = [(u, r, s, "none", None, None) for u in USERS for r in routes for s in watch_seeds]
    share = [] if args.prediction_only else [
        (u, r, s, mode, intent, planner) for u in USERS for r in SHARING_ROUTES for s in seeds
        for name, (mode, intent) in modes.items() if name != "none"]
    with ProcessPoolExecutor(args.workers) as pool:
        watched = list(pool.map(run_with_metrics, watch))
        shared = list(pool.map(run_with_metrics, share))
    sharing = None if args.prediction_only else sharing_table(watched, shared, modes, seeds)
    if args.sharing_only:
        print(json.dumps({"planner": args.planner, "sharing": sharing, "seeds": list(seeds), "users": list(USERS)}))
        return 0

    eval_runs = [w for w in watched if w["job"][2] in seeds]
    theta = {u: learn_theta([w for w in watched if w["job"][0] == u and w["job"][2] in TRAIN_SEEDS], u, dt)
             for u in USERS}
    variants = {"ours": None, "baseline": {"predictor": "hindsight", "params": {}}, "learned": "learned",
                "printed_rule": {"params": {"drop_passed": False}},
                "unfiltered": {"params": {"stick_tau": 0.0}},
                "triangle": {"likelihood": "direction", "params": {"stick_tau": 0.0}}}
    if theta_real is not None:
        variants["learned_real"] = {"likelihood": "learned", "theta": [float(x) for x in theta_real]}
    per = {v: {u: {"within": 0, "counted": 0, "leads": []} for u in USERS} for v in variants}

    def change_of(v, user):
        if v == "ours":
            return {}  # replayed to check that a replay reproduces the online goals
        if v == "learned":
            return {"likelihood": "learned", "theta": theta[user].tolist()}
        return variants[v]

    jobs = [(w["job"][0], w["job"][1], w["job"][2], w["rows"], change_of(v, w["job"][0])) for w in eval_runs
            for v in variants]
    with ProcessPoolExecutor(args.workers) as pool:
        replayed = iter(list(pool.map(replay_job, jobs)))
    replay_ok = True
    for w in eval_runs:
        user, route = w["job"][:2]
        rows = w["rows"]
        target = target_of(route, meeting)
        for v in variants:
            goals = next(replayed)
            if v == "ours":
                replay_ok &= bool(np.array_equal(goals["goal_x"], rows["goal_x"], equal_nan=True)
                                  and np.array_equal(goals["goal_y"], rows["goal_y"], equal_nan=True))
            a, c = directions(rows, goals, dt)
            per[v][user]["within"] += a
            per[v][user]["counted"] += c
            if target is not None:
                lead = lead_time(rows, goals, target, d_min)
                if lead is not None:
                    per[v][user]["leads"].append(lead)

    def share_of(v):
        a = sum(p["within"] for p in per[v].values())
        c = sum(p["counted"] for p in per[v].values())
        return round(a / c, 4) if c else None

    def lead_of(v):
        leads = [x for p in per[v].values() for x in p["leads"]]
        return round(float(np.mean(leads)), 3) if leads else None

    by_user = {u: {v: {"direction_within_30deg": round(per[v][u]["within"] / per[v][u]["counted"], 4)
                       if per[v][u]["counted"] else None,
                       "lead_time_s": round(float(np.mean(per[v][u]["leads"])), 3) if per[v][u]["leads"] else None,
                       "arrivals": len(per[v][u]["leads"])}
                   for v in variants} for u in USERS}

    out = {
        "direction_within_30deg": share_of("ours"),
        "lead_time_s": lead_of("ours"),
        "baseline_lead_time_s": lead_of("baseline"),
        "baseline_direction_within_30deg": share_of("baseline"),
        "direction_within_30deg_learned": share_of("learned"),
        "lead_time_s_learned": lead_of("learned"),
        "direction_within_30deg_printed_rule": share_of("printed_rule"),
        "lead_time_s_printed_rule": lead_of("printed_rule"),
        "direction_within_30deg_learned_real": share_of("learned_real") if theta_real is not None else None,
        "lead_time_s_learned_real": lead_of("learned_real") if theta_real is not None else None,
        "direction_within_30deg_unfiltered": share_of("unfiltered"),
        "lead_time_s_unfiltered": lead_of("unfiltered"),
        "direction_within_30deg_triangle": share_of("triangle"),
        "lead_time_s_triangle": lead_of("triangle"),
        "goals_met": {"direction_within_30deg_at_least_0.85": (share_of("ours") or 0) >= 0.85,
                      "lead_time_above_baseline": (lead_of("ours") or 0) > (lead_of("baseline") or 0)},
        "goals_met_triangle": {"direction_within_30deg_at_least_0.85": (share_of("triangle") or 0) >= 0.85,
                               "lead_time_above_baseline": (lead_of("triangle") or 0) > (lead_of("baseline") or 0)},
        "replay_reproduces_online": replay_ok,
        "by_user": by_user,
        "learned_theta": {u: dict(zip(FeatureMap().names, np.round(t, 3).tolist())) for u, t in theta.items()},
        "learned_theta_real": (dict(zip(FeatureMap().names, np.round(theta_real, 3).tolist()))
                               if theta_real is not None else None),
        "sharing": sharing,
        "seeds": list(seeds), "train_seeds": list(TRAIN_SEEDS), "routes": list(ROUTES), "users": list(USERS),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
