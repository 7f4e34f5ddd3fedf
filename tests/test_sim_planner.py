"""A navigation scenario's planner block (sim.planning, issue 12): Risk-RRT in the simulator's
loop, its tracked plan the controller's reference.

The runs are the built-in scenario ``door_riskrrt``: a 1.8 m corridor, a 1.0 m door in the right
wall, the goal 1.5 m beyond it on its axis, the default 1.2 x 0.7 m chair. The clearance checked is
the simulator's own (the footprint polygon's exact distance to the wall segments, whose ends at the
gap are the door frame: ``sim.geometry``), never the planner's collision test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from planners.riskrrt.planner import RiskRRT
from sim.cli import app
from sim.config import load_scenario
from sim.geometry import footprint_world
from sim.runner import prepare, simulate

SCENARIO = "door_riskrrt"


@pytest.fixture(scope="module")
def autonomous():
    scn, base = load_scenario(SCENARIO)
    setup = prepare(scn, base)
    return setup, simulate(setup)


def test_the_planner_alone_takes_the_chair_out_through_the_door_without_touching(autonomous):
    setup, run = autonomous
    rows, m = run.rows, run.result["metrics"]
    door = setup.world.doors[0]
    assert setup.scenario.mode == "autonomous" and door.width == 1.0 and setup.world.width == 1.8
    assert m["reached_goal"] and m["collisions"] == 0
    assert np.min(rows["clearance"]) > 0.0
    # out of the corridor: the whole footprint beyond the door's wall line at the end; never
    # touching a wall and never round the walls' ends, it went through the gap, where the
    # reference point crossed the wall line
    final = footprint_world(np.array([rows["x"][-1], rows["y"][-1], rows["theta"][-1]]),
                            setup.robot.footprint.corners())
    assert np.all(final[:, 1] < door.wall_y)
    assert np.all((rows["x"] > 0.0) & (rows["x"] < setup.world.length))
    k = int(np.argmax(rows["y"] < door.wall_y))
    assert abs(rows["x"][k] - door.at) < door.width / 2


def test_the_planned_reference_stays_inside_the_velocity_and_acceleration_bounds(autonomous):
    """In autonomous mode the command is the reference: level 0 never has to clip it once a plan
    is in use (the first ticks, before one arrives, are the user's: fault no_robot_command)."""
    setup, run = autonomous
    rows = run.rows
    planned = np.array([f == "" for f in rows["faults"]])
    assert planned.sum() > 0.9 * planned.size
    assert not np.any(rows["clamped"][planned]) and not np.any(rows["bound_violation"])
    assert np.all(np.isfinite(rows["v"])) and np.all(np.isfinite(rows["omega"]))
    lim = setup.robot.limits
    u = np.column_stack([rows["v"], rows["omega"]])
    assert np.all(u >= lim.u_min - 1e-12) and np.all(u <= lim.u_max + 1e-12)
    assert np.all(np.abs(np.diff(u, axis=0)) <= lim.du_max * setup.scenario.dt + 1e-9)


def test_a_planner_that_raises_leaves_the_user_under_the_safety_levels(monkeypatch):
    """From t = 2 s on the planner raises: the faults name it, the plans are dropped, the user
    drives alone (no assistance) under the qp mode's barriers, and no command is NaN or out of
    bounds."""
    solve = RiskRRT.solve

    def failing(self, state, goal, snapshot, budget, iterations=None):
        if snapshot["t"] >= 2.0:
            raise RuntimeError("planner died")
        return solve(self, state, goal, snapshot, budget, iterations)

    monkeypatch.setattr(RiskRRT, "solve", failing)
    scn, base = load_scenario(SCENARIO)
    run = simulate(prepare(scn.model_copy(update={"duration": 6.0}), base, mode="qp"))
    rows, t = run.rows, run.rows["t"]
    faults = [str(f) for f in rows["faults"]]
    failed = [k for k, f in enumerate(faults) if "planner_failed:riskrrt:RuntimeError" in f]
    assert failed and t[failed[0]] == pytest.approx(2.1, abs=1e-9)  # the first cycle at or after 2 s
    after = t > t[failed[0]]
    assert all("no_robot_command" in f for f, a in zip(faults, after) if a)
    assert np.all(rows["alpha_v"][after] == 0.0) and np.all(rows["alpha_omega"][after] == 0.0)
    assert np.all(np.isfinite(rows["v"])) and np.all(np.isfinite(rows["omega"]))
    assert not np.any(rows["bound_violation"]) and np.min(rows["clearance"]) > 0.0
    assert t[-1] == pytest.approx(6.0)  # the run went on


def _scenario_file(tmp_path: Path, planner) -> Path:
    scn, _ = load_scenario(SCENARIO)
    data = scn.model_dump(mode="json")
    data["planner"] = planner
    path = tmp_path / "door.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_planner_blocks_wall_margin_reaches_the_planners_wall_test():
    from planners.riskrrt import RiskModel
    from qpctl.robots import Unicycle
    from sim.config import NavigationPlannerSpec
    from sim.planning import SHARED_WALL_MARGIN, build_planner

    walls = np.zeros((0, 4))
    chosen = build_planner(NavigationPlannerSpec(wall_margin=0.05), walls, Unicycle(), 0.05).config.risk
    default = build_planner(NavigationPlannerSpec(), walls, Unicycle(), 0.05).config.risk
    shared = build_planner(NavigationPlannerSpec(), walls, Unicycle(), 0.05, autonomous=False).config.risk
    chosen_shared = build_planner(NavigationPlannerSpec(wall_margin=0.05), walls, Unicycle(), 0.05,
                                  autonomous=False).config.risk
    assert chosen.wall_margin == 0.05 and chosen.walls_footprint.width == pytest.approx(chosen.footprint.width + 0.1)
    assert default.wall_margin == RiskModel().wall_margin > 0
    assert shared.wall_margin == SHARED_WALL_MARGIN and chosen_shared.wall_margin == 0.05


@pytest.mark.parametrize("planner, word", [
    ({"name": "prm"}, "planner.name"),
    ({"period": 0.0}, "planner.period"),
    ({"budget": -0.1}, "planner.budget"),
    ({"iterations": 0}, "planner.iterations"),
    ({"wall_margin": -0.01}, "planner.wall_margin"),
    ({"wall_margin": float("inf")}, "planner.wall_margin"),
    ({"budget": 0.5, "period": 0.3}, "longer than the period"),
    ({"period": 0.01, "budget": 0.0}, "shorter than dt"),
    ({"horizon": 5.0}, "horizon"),
])
def test_a_bad_planner_block_is_one_line_and_exit_2(tmp_path, planner, word):
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(_scenario_file(tmp_path, planner)), "--out", str(out), "--no-figure"])
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0], res.stderr
    assert not (out / "result.json").exists()


@pytest.mark.parametrize("change, word", [
    ({"task": "corridor_following", "mode": "analytic"}, "task navigation"),
    ({"intention": {"predictor": "bayes", "planner": {"speed": 0.5}}}, "drop intention.planner"),
    ({"robot": {"model": "omnidirectional"}}, "unicycle"),
])
def test_a_planner_block_where_it_cannot_be_is_refused(tmp_path, change, word):
    scn, _ = load_scenario(SCENARIO)
    data = {**scn.model_dump(mode="json"), **change}
    path = tmp_path / "door.yaml"
    path.write_text(yaml.safe_dump(data))
    res = CliRunner().invoke(app, ["run", str(path), "--out", str(tmp_path / "out"), "--no-figure"])
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and word in lines[0], res.stderr
