"""The baselines Risk-RRT is measured against (planners.geometric, planners.reactive, Risk-RRT without
social costs and without prediction), each through the crowd loop (planners.crowds.episode: the
Kanayama tracker, the chair integrated exactly): within the velocity and acceleration bounds,
never touching a wall, at the goal of an empty corridor; and past a person standing in the way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.base import Planner
from planners.crowds import CrowdReplay, Crossing, Loop, Schedule, measure, parse_obsmat, run
from planners.geometric import GeometricPlanner
from planners.reactive import OrcaPlanner, SocialForcePlanner
from planners.reactive.holonomic import commands_for, point_velocity
from planners.riskrrt import RiskModel, predict_frozen, tracked_people
from planners.riskrrt.planner import RiskRRT, RiskRRTConfig
from planners.riskrrt.walls import footprint_hits
from qpctl.robots import Unicycle

ROBOT = Unicycle()
LIM = ROBOT.limits
DT = 0.05
# a 2.0 m corridor along +x, the goal 8 m ahead
WALLS = ((-2.0, 1.0, 12.0, 1.0), (-2.0, -1.0, 12.0, -1.0))
GOAL = (8.0, 0.0)
SAMPLING = Schedule(period=0.3, budget=0.05)
REACTIVE = Schedule(period=0.1, budget=0.0)


class Iterations:
    """Risk-RRT grown for a fixed number of iterations per cycle, not for the budget: the test does
    not depend on the machine's speed."""

    def __init__(self, planner: RiskRRT, iterations: int = 150) -> None:
        self.planner, self.iterations = planner, iterations

    def plan(self, state, goal, snapshot, budget):
        return self.planner.solve(state, goal, snapshot, budget, iterations=self.iterations).plan


def baselines() -> dict[str, tuple[Planner, Schedule]]:
    return {
        "geometric": (GeometricPlanner(), SAMPLING),
        "orca": (OrcaPlanner(), REACTIVE),
        "social_force": (SocialForcePlanner(), REACTIVE),
        "riskrrt_no_social": (Iterations(RiskRRT(RiskRRTConfig(risk=RiskModel(personal=None, interaction=None)),
                                                 rng=np.random.default_rng(1))), SAMPLING),
        "riskrrt_no_prediction": (Iterations(RiskRRT(RiskRRTConfig(prediction="frozen"),
                                                     rng=np.random.default_rng(2))), SAMPLING),
    }


def replay(rows: str) -> CrowdReplay:
    return CrowdReplay.from_obsmat(parse_obsmat(rows), 0.04, (), "hand-made")


NOBODY = replay("0 1 100.0 0 100.0 0 0 0\n1000 1 100.0 0 100.0 0 0 0\n")  # 100 m away, never sensed


def within_bounds(commands: np.ndarray) -> None:
    u = np.vstack([np.zeros(2), commands])
    assert np.all(np.isfinite(u))
    assert np.all(u >= LIM.u_min - 1e-12) and np.all(u <= LIM.u_max + 1e-12)
    assert np.all(np.abs(np.diff(u, axis=0)) <= LIM.du_max * DT + 1e-12)


@pytest.mark.parametrize("name", list(baselines()))
def test_each_baseline_reaches_the_goal_of_an_empty_corridor_within_the_bounds(name):
    planner, schedule = baselines()[name]
    crossing = Crossing("corridor", 0, (0.0, 0.0, 0.0), GOAL, 0.0, 30.0)
    loop = Loop(dt=DT, walls=WALLS)
    trace = run(planner, schedule, NOBODY, crossing, loop)
    within_bounds(trace.commands)
    assert not footprint_hits(ROBOT.footprint, trace.poses, np.array(WALLS)).any()
    m = measure(trace, NOBODY, ROBOT.footprint)
    assert m.reached and m.time_to_goal < 16.0  # 8 m at up to 1 m/s, from rest


# OMPL's RRTConnect draws from OMPL's own generator, seeded by the clock (planners.geometric): each
# of its runs is a draw. Measured: 3 of 92 runs missed the goal and 1 CI run touched the person, so
# one run is a flaky test; 10 runs with at least 7 clean fail by chance about once in 1,000 suites.
# The other baselines are deterministic: one run, every run clean.
DRAWS = {"geometric": (10, 7)}


@pytest.mark.parametrize("name", list(baselines()))
def test_each_baseline_passes_a_person_standing_in_the_way(name):
    runs, clean_at_least = DRAWS.get(name, (1, 1))
    clean = 0
    for _ in range(runs):
        planner, schedule = baselines()[name]
        standing = replay("0 1 4.0 0 0.1 0 0 0\n1000 1 4.0 0 0.1 0 0 0\n")  # on the line, 4 m ahead
        crossing = Crossing("open", 0, (0.0, 0.0, 0.0), GOAL, 0.0, 30.0)
        trace = run(planner, schedule, standing, crossing, Loop(dt=DT))
        within_bounds(trace.commands)  # every run, whatever its draw
        m = measure(trace, standing, ROBOT.footprint)
        clean += bool(m.reached and m.collisions == 0)
    assert clean >= clean_at_least, (name, clean, runs)


def test_the_point_ahead_moves_at_the_wished_velocity():
    """(P) of planners.reactive.holonomic: v = w . e1, omega = w . e2 / d give c_dot = w exactly."""
    rng = np.random.default_rng(0)
    for _ in range(100):
        s = (*rng.normal(size=2), float(rng.uniform(-math.pi, math.pi)), 0.0, 0.0)
        w = tuple(rng.normal(size=2))
        v, om = commands_for(s, w, 0.25)
        np.testing.assert_allclose(point_velocity((*s[:3], v, om), 0.25), w, atol=1e-12)


def test_orca_turns_aside_for_someone_walking_head_on():
    person = tracked_people([[4.0, 0.0, math.pi]], [[-1.0, 0.0]])
    planner = OrcaPlanner()
    w = planner.velocity((0.0, 0.0, 0.0, 0.8, 0.0), np.array([10.0, 0.0]), {"t": 0.0, "people": person})
    free = planner.velocity((0.0, 0.0, 0.0, 0.8, 0.0), np.array([10.0, 0.0]), {"t": 0.0, "people": None})
    assert free == pytest.approx((1.0, 0.0), abs=1e-5)  # nobody: the preferred velocity
    assert abs(w[1]) > 0.1 and math.hypot(*w) <= 1.0 + 1e-5


def test_the_frozen_prediction_holds_the_present_instant():
    people = tracked_people([[1.0, 2.0, 0.5], [3.0, -1.0, 0.0]], [[1.0, 0.0], [0.0, 0.5]])
    p = predict_frozen(people, 8.0, 0.3)
    at = p.at(np.array([0.0, 4.0, 8.0]))
    for k in range(3):
        np.testing.assert_allclose(at.means[k], people.positions)
        np.testing.assert_allclose(at.covariances[k], people.position_cov)
        np.testing.assert_allclose(at.velocities[k], people.velocities)  # the personal spaces' shape of now
