"""User intention in the loop (issue 11, item 4): the predicted goal feeds the planner, its plan
reaches the controller with P_g, P_g weighs the assistance in one place for the analytic and
the QP sharing, policy blending is all or nothing at 0.4, the prediction is in trajectory.csv,
and a bad intention block is one line and exit 2."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from qpctl.activation import danger_activation, translational_assistance
from qpctl.controller import ControllerConfig, Observation, SharedController
from qpctl.references import Reference
from qpctl.sharing.policy import POLICY_MARGIN, posterior_margin
from sim.cli import app
from sim.config import SCENARIOS, Scenario, load_scenario
from sim.intention import INTENT_COLUMNS
from sim.runner import prepare, simulate

HALLWAY = yaml.safe_load((SCENARIOS / "intent_hallway.yaml").read_text())


def hallway(**changes) -> Scenario:
    """intent_hallway, shortened, with top-level keys replaced (``intention`` merged)."""
    data = {**HALLWAY, "duration": 8.0, **{k: v for k, v in changes.items() if k != "intention"}}
    data["intention"] = {**HALLWAY["intention"], **changes.get("intention", {})}
    return Scenario.model_validate(data)


def run(scn: Scenario, tamper=None):
    return simulate(prepare(scn, SCENARIOS), tamper=tamper)


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


# -- the prediction in the log ---------------------------------------------------------------------
def test_the_prediction_columns_are_written_finite_with_the_goal_the_planner_got(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**HALLWAY, "duration": 6.0}))
    res = invoke("run", path, "--out", tmp_path / "out", "--no-figure")
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader((tmp_path / "out" / "trajectory.csv").open()))
    assert set(INTENT_COLUMNS) <= set(rows[0])
    events = {r["goal_event"] for r in rows}
    assert "predicted" in events and events <= {"predicted", "kept", "zero_joystick", "no_candidate"}
    for r in rows[1:]:  # the stick is still at rest on the first tick: no direction, no goal yet
        values = [float(r[c]) for c in INTENT_COLUMNS if c != "goal_event"]
        assert np.all(np.isfinite(values)), r
        assert 0.0 <= float(r["goal_confidence"]) <= 1.0 and -1.0 <= float(r["goal_margin"]) <= 1.0
        assert float(r["goal_candidates"]) >= 1


# -- P_g in one place ------------------------------------------------------------------------------
NAV = load_scenario("navigation_weak_right")[0].model_copy(update={"duration": 6.0})


def with_confidence(p_g: float):
    """A tamper that hands the controller the route follower's v_r as a Reference with P_g."""
    def tamper(k, obs: Observation) -> Observation:
        return replace(obs, v_r=None, reference=Reference(obs.v_r, obs.t, p_g, "observation", 0.5))
    return tamper


def columns(r) -> dict:
    return {c: v for c, v in r.rows.items() if c not in ("step_us", "qp_us")}


@pytest.mark.parametrize("mode", ["analytic", "qp", "qp_linear"])
def test_pg_one_reproduces_the_run_without_a_confidence_exactly(mode):
    scn = NAV.model_copy(update={"mode": mode})
    plain, one = columns(run(scn)), columns(run(scn, with_confidence(1.0)))
    for c in plain:
        numeric = plain[c].dtype.kind == "f"
        assert np.array_equal(plain[c], one[c], equal_nan=numeric), c


@pytest.mark.parametrize("mode", ["analytic", "qp", "qp_linear"])
def test_pg_scales_both_components_of_the_assistance_of_7_8_7_9(mode):
    """(7.2.3): v = (I - P_g A) v_op + P_g A v_r; A of (7.8)-(7.9) from d_A (the clearance in a
    run without people), every tick, in the analytic blend and in both QP forms."""
    r = run(NAV.model_copy(update={"mode": mode}), with_confidence(0.5)).rows
    c = load_scenario("navigation_weak_right")[0].controller["danger"]
    a_w = np.array([danger_activation(d, *c) for d in r["clearance"]])
    np.testing.assert_allclose(r["alpha_omega"], 0.5 * a_w, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r["alpha_v"], 0.5 * translational_assistance(a_w), rtol=0, atol=1e-15)
    assert np.max(r["alpha_omega"]) > 0.4  # the run does come near the wall


def test_in_the_loop_the_assistance_is_pg_times_7_8_and_one_gives_7_8_alone():
    """With the predictor in the loop (doors as known goals, no people: d_A is the clearance),
    the assistance applied each tick is the predictor's P_g of that tick times (7.8)-(7.9);
    ``confidence: one`` gives (7.8)-(7.9) alone while there is a goal; none before, nor while
    the stick is released (the wheelchair's stick: 1 m/s forward, 0.3 m/s back, 1 rad/s)."""
    lo, hi = HALLWAY["controller"]["danger"]
    world = {**HALLWAY["world"], "groups": []}
    for confidence in ("predicted", "one"):
        r = run(hallway(world=world, intention={"confidence": confidence})).rows
        a_w = danger_activation(r["clearance"], lo, hi)
        held = np.hypot(r["v_op_raw"] / np.where(r["v_op_raw"] >= 0, 1.0, 0.3), r["omega_op_raw"]) > 0.05
        has_goal = np.isfinite(r["goal_x"])
        p_g = np.where(has_goal & held, r["goal_confidence"] if confidence == "predicted" else 1.0, 0.0)
        np.testing.assert_allclose(r["alpha_omega"], p_g * a_w, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r["alpha_v"], p_g * translational_assistance(a_w), rtol=0, atol=1e-12)
        assert has_goal.sum() > 0.9 * has_goal.size
        if confidence == "predicted":
            assert np.ptp(r["goal_confidence"][has_goal]) > 0.2  # P_g does vary along the run


# -- policy blending -------------------------------------------------------------------------------
def policy_step(margin):
    ctrl = SharedController(ControllerConfig(task="navigation", mode="policy_blend"))
    v_op, v_r = np.array([0.0, 0.0]), np.array([0.03, -0.1])  # v_r within one tick's rate bounds
    ref = Reference(v_r, 0.0, 0.9, "intention", 0.1, margin)
    return ctrl.step(Observation(t=0.0, v_op=v_op, joystick_t=0.0, reference=ref, danger_distance=5.0)), v_r


def test_policy_blending_is_all_or_nothing_at_the_margin():
    at, v_r = policy_step(POLICY_MARGIN)
    above, _ = policy_step(np.nextafter(POLICY_MARGIN, 1.0))
    assert np.array_equal(at.assist, [0.0, 0.0]) and np.array_equal(at.u, [0.0, 0.0])
    assert np.array_equal(above.assist, [1.0, 1.0]) and np.array_equal(above.u, v_r)
    # whatever the distance to danger (far away: 5 m) and P_g (0.9): neither scales it


def test_policy_blending_without_a_posterior_leaves_the_user_alone_with_a_fault():
    cmd, _ = policy_step(None)
    assert np.array_equal(cmd.assist, [0.0, 0.0]) and cmd.faults == ("no_goal_posterior:intention",)


def test_a_released_stick_gets_no_assistance_whatever_the_predictor_keeps():
    """After arriving the user lets go: the bayes predictor keeps its goal (``zero_joystick``)
    and the baseline its distribution, but there is no reference, so the chair stops."""
    for mode, intention in (("analytic", {"confidence": "one"}), ("policy_blend", {"predictor": "hindsight",
                                                                                   "params": {}})):
        user = {"model": "ideal", "goal": [12.5, 0.0]}  # 2.5 m along the corridor's centre line
        r = run(hallway(mode=mode, duration=11.0, user=user, robot={"start": [10.0, 0.0, 0.0]},
                        intention=intention)).rows
        released = (r["v_op_raw"] == 0) & (r["omega_op_raw"] == 0)
        assert released[-20:].all()  # the user has arrived (0.3 m) and let go
        assert np.all(r["alpha_omega"][released] == 0) and np.all(r["v"][-1] == 0)
        assert all("no_robot_command" in f for f in r["faults"][released])


def test_policy_blending_in_the_loop_follows_the_logged_margin():
    r = run(hallway(mode="policy_blend", duration=12.0)).rows
    full = r["goal_margin"] > POLICY_MARGIN
    assert full.any() and (~full).any()
    np.testing.assert_array_equal(r["alpha_v"], full.astype(float))
    np.testing.assert_array_equal(r["alpha_omega"], full.astype(float))
    np.testing.assert_array_equal(r["v_blend"][~full], r["v_op"][~full])


def test_posterior_margin():
    assert posterior_margin([0.6, 0.3, 0.1], 0) == pytest.approx(0.3)
    assert posterior_margin([0.6, 0.3, 0.1], 1) == pytest.approx(-0.3)  # a held goal that is not the top
    assert posterior_margin([1.0], 0) == 1.0


# -- Risk-RRT toward the predicted goal ------------------------------------------------------------
class RecordingPlanner:
    """Risk-RRT, with the goal and time of every cycle it is asked for."""

    def __init__(self, inner) -> None:
        self.inner, self.calls = inner, []

    def solve(self, state, goal, snapshot, budget, iterations=None):
        self.calls.append((float(snapshot["t"]), np.array(goal, dtype=float)))
        return self.inner.solve(state, goal, snapshot, budget, iterations=iterations)


def test_with_a_planner_block_risk_rrt_plans_toward_each_predicted_goal_weighed_by_pg():
    """The design card's loop: the goal predicted at a tick is the goal Risk-RRT plans toward,
    replanned on the tick a new goal appears and every period meanwhile; its tracked plan is the
    reference, with that tick's P_g and posterior margin."""
    from planners.riskrrt.planner import RiskRRT
    from sim.intention import IntentionLoop
    from sim.planning import PlannerLoop

    scn = hallway(world={**HALLWAY["world"], "groups": []}, planner={"name": "riskrrt", "iterations": 60})
    setup = prepare(scn, SCENARIOS)
    rec = RecordingPlanner(RiskRRT(setup.planner.config, rng=np.random.default_rng(0)))
    planning = PlannerLoop(setup.planner, np.zeros(3), np.random.default_rng(0), planner=rec)
    pose = np.array(scn.robot.start, dtype=float)
    loop = IntentionLoop(setup.intention, np.random.default_rng(1), None, pose, planning=planning)
    every = setup.planner.schedule.every(scn.dt)
    u, goals, refs = np.zeros(2), [], []
    for k in range(60):
        t = k * scn.dt
        v_op = np.array([0.4, -0.15 if k >= 30 else 0.0])  # along the corridor, then toward the right door
        out = loop.step(t, pose, v_op, None, k, u)
        goals.append(out.goal.pose.copy() if out.has_goal else None)
        refs.append(out.reference)
        if out.reference is not None:
            assert out.reference.source == "intention"
            assert out.reference.confidence == out.goal.confidence and out.reference.margin == out.margin()
        u = out.reference.v_r if out.reference is not None else v_op
        pose = setup.robot.integrate(pose, u, scn.dt)
    planned = {round(t / scn.dt): g for t, g in rec.calls}
    assert planned, "the planner was never asked"
    for k, g in planned.items():
        assert goals[k] is not None and np.array_equal(g, goals[k])
    new_goal = [k for k in range(1, 60) if goals[k] is not None and
                (goals[k - 1] is None or not np.array_equal(goals[k], goals[k - 1]))]
    assert new_goal and all(k in planned for k in new_goal)
    assert len({tuple(g) for g in planned.values()}) >= 2  # the goal did change on the way
    assert all(k % every == 0 or k in new_goal for k in planned)
    assert sum(r is not None for r in refs) > 40


# -- bad intention blocks --------------------------------------------------------------------------
@pytest.mark.parametrize("change, words", [
    ({"intention": {"predictor": "oracle"}}, ["intention", "predictor"]),
    ({"intention": {"params": {"rmin": 1.0}}}, ["unknown parameter", "rmin"]),
    ({"intention": {"params": {"r_min": -1.0}}}, ["r_min"]),
    ({"intention": {"params": {"r_min": 2.0, "r_max": 1.8}}}, ["intention.params", "r_min < r_max"]),
    ({"intention": {"likelihood": "learned"}}, ["theta"]),
    ({"intention": {"confidence": "maybe"}}, ["confidence"]),
    ({"intention": {"predictor": "hindsight", "goals": {"doors": False, "meeting_points": False}}}, ["known goals"]),
    ({"task": "corridor_following", "world": {"corridor": {"width": 2.0}}}, ["intention", "navigation"]),
])
def test_a_bad_intention_block_is_one_line_and_exit_2(tmp_path, change, words):
    data = {**HALLWAY, **{k: v for k, v in change.items() if k != "intention"}}
    data["intention"] = {**HALLWAY["intention"], **change.get("intention", {})}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    res = invoke("run", path, "--out", tmp_path / "out")
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    assert all(w in lines[0] for w in words), lines[0]
    assert not (tmp_path / "out").exists()


def test_policy_blend_without_an_intention_is_refused(tmp_path):
    data = {k: v for k, v in HALLWAY.items() if k != "intention"}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**data, "mode": "policy_blend"}))
    res = invoke("run", path, "--out", tmp_path / "out")
    assert res.exit_code == 2 and "policy_blend" in res.output and len(res.output.strip().splitlines()) == 1
