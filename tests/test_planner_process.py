"""planners.process: a planner in its own process. Killed mid-run, hung, or answering garbage, its
plan ages out, the caller gets a fault naming it, and a new process takes over; and the loop never
waits for any of it. Real processes on the real clock (a few seconds: each start imports numpy)."""

from __future__ import annotations

import os
import signal
import time
from functools import partial

import numpy as np
import pytest

from planners.process import PlannerProcess, check_plan, cut
from qpctl.references import TimedPlan, trusted

NAME = "scripted"
PERIOD = 0.05  # the control loop's tick
WAIT = 20.0  # s: a process start (imports) may take this long on a loaded machine; never reached when all is well
SLOW_CALL = 0.25  # s: no submit or poll may take this long (a wait for the planner would be >= 0.5 s)


class Scripted:
    """A planner whose snapshot says how to misbehave: ``hang`` sleeps for ever, ``garbage`` answers
    NaN commands; otherwise a 2 s plan of a constant command, stamped with the snapshot's time. It
    takes ``start_delay`` seconds to build (a planner's own set-up)."""

    def __init__(self, start_delay: float = 0.0) -> None:
        time.sleep(start_delay)

    def plan(self, state, goal, snapshot, budget):
        if snapshot.get("hang"):
            time.sleep(3600)
        value = np.nan if snapshot.get("garbage") else 0.3
        return TimedPlan(snapshot["t"], 0.1, np.full((20, 2), value), 1.0, NAME)


class Loop:
    """The control loop's side: a tick every PERIOD, a request every other tick, faults collected,
    and the longest submit or poll call."""

    def __init__(self, proc: PlannerProcess) -> None:
        self.proc, self.faults, self.slowest, self.k = proc, [], 0.0, 0

    def tick(self, **snapshot) -> float:
        now = time.monotonic()
        started = time.perf_counter()
        if self.k % 2 == 0:
            self.proc.submit(np.zeros(3), np.ones(2), {"t": now, **snapshot}, 0.02, now)
        self.faults += self.proc.poll(now)
        self.slowest = max(self.slowest, time.perf_counter() - started)
        self.k += 1
        time.sleep(PERIOD)
        return now

    def until(self, condition, **snapshot) -> float:
        deadline = time.monotonic() + WAIT
        while not condition():
            assert time.monotonic() < deadline, "timed out"
            now = self.tick(**snapshot)
        return time.monotonic()

    def reference(self, now: float):
        plan = self.proc.sink.plan
        return None if plan is None else plan.sample(now)


def fresh_plan(loop: Loop, since: float):
    plan = loop.proc.sink.plan
    return plan is not None and plan.t0 >= since


@pytest.fixture
def proc():
    p = PlannerProcess(Scripted, NAME, time.monotonic(), max_age=0.3, hang_after=0.5, start_timeout=WAIT)
    yield p
    p.close()


@pytest.fixture
def slow_start():
    p = PlannerProcess(partial(Scripted, 0.8), NAME, time.monotonic(), max_age=0.3, hang_after=0.5,
                       start_timeout=WAIT)
    yield p
    p.close()


def test_a_planner_killed_mid_run_ages_out_is_named_and_restarted(slow_start):
    """The new process takes 0.8 s to build its planner, longer than the 0.4 s the last plan lives."""
    proc = slow_start
    loop = Loop(proc)
    loop.until(lambda: fresh_plan(loop, 0.0))
    loop.until(lambda: loop.k >= 10)  # running: fresh plans every cycle
    now = time.monotonic()
    assert trusted(loop.reference(now), now, 2) is None and not loop.faults
    first, killed = proc.pid, time.monotonic()
    os.kill(first, signal.SIGKILL)
    loop.until(lambda: f"planner_died:{NAME}" in loop.faults)
    assert proc.restarts == 1 and proc.pid != first
    last = proc.sink.plan  # the dead planner's last plan: cut to max_age, then stale
    assert last.t0 < killed and len(last.commands) == 3
    stale_at = last.t0 + 0.3 + 0.1
    loop.until(lambda: time.monotonic() > stale_at)
    now = time.monotonic()
    assert not fresh_plan(loop, killed) and trusted(loop.reference(now), now, 2) == f"stale_reference:{NAME}"
    loop.until(lambda: fresh_plan(loop, killed))  # the new process plans again
    assert loop.faults == [f"planner_died:{NAME}"]
    assert loop.slowest < SLOW_CALL


def test_a_hung_planner_and_a_garbage_answer_are_named_and_restarted(proc):
    loop = Loop(proc)
    loop.until(lambda: fresh_plan(loop, 0.0))
    hung_from, first = time.monotonic(), proc.pid
    loop.until(lambda: f"planner_hung:{NAME}" in loop.faults, hang=True)
    assert time.monotonic() - hung_from >= 0.5 and proc.pid != first
    now = time.monotonic()
    assert trusted(loop.reference(now), now, 2) == f"stale_reference:{NAME}"  # aged out while it hung
    recovered = loop.until(lambda: fresh_plan(loop, hung_from))
    second = proc.pid
    loop.until(lambda: f"planner_garbage:{NAME}" in loop.faults, garbage=True)
    assert proc.pid != second and proc.restarts == 2
    assert np.all(np.isfinite(proc.sink.plan.commands))  # the NaN plan never reached the sink
    loop.until(lambda: fresh_plan(loop, recovered + 0.5))
    assert loop.faults == [f"planner_hung:{NAME}", f"planner_garbage:{NAME}"]
    assert loop.slowest < SLOW_CALL


def test_the_checker_refuses_what_is_not_a_finite_plan_and_the_cut_keeps_max_age():
    good = TimedPlan(0.0, 0.1, np.zeros((10, 2)), poses=np.zeros((11, 3)))
    assert check_plan(good, 2) and not check_plan(good, 3)
    for bad in (TimedPlan(0.0, 0.1, np.zeros((0, 2))), TimedPlan(np.nan, 0.1, np.zeros((3, 2))),
                TimedPlan(0.0, 0.0, np.zeros((3, 2))), TimedPlan(0.0, 0.1, np.zeros((3, 2)), poses=np.zeros((3, 3))),
                TimedPlan(0.0, 0.1, np.zeros((3, 2)), confidence=1.5), "not a plan", None):
        assert not check_plan(bad, 2)
    short = cut(good, 0.35)
    assert len(short.commands) == 4 and short.poses.shape == (5, 3)


def test_a_planner_that_raises_is_named_and_kept():
    p = PlannerProcess(_Failing, "failing", time.monotonic(), hang_after=5.0, start_timeout=WAIT)
    try:
        loop = Loop(p)
        loop.until(lambda: "planner_failed:failing:ZeroDivisionError" in loop.faults)
        assert p.restarts == 0 and p.sink.plan is None
    finally:
        p.close()


class _Failing:
    def plan(self, *args):
        raise ZeroDivisionError


def test_risk_rrt_plans_in_its_own_process():
    from planners.riskrrt.planner import RiskRRT

    p = PlannerProcess(partial(RiskRRT, rng=np.random.default_rng(0)), "riskrrt", time.monotonic(),
                       max_age=1.0, hang_after=WAIT, start_timeout=WAIT)
    try:
        loop = Loop(p)
        start = time.monotonic()
        loop.until(lambda: fresh_plan(loop, start))
        plan = p.sink.plan
        assert plan.source == "riskrrt" and check_plan(plan, 2) and plan.poses is not None
        assert not loop.faults and loop.slowest < SLOW_CALL
    finally:
        p.close()
