"""Any :class:`planners.base.Planner` in a process of its own, so that the control loop never waits
for it (ARCHITECTURE.md: "the controller always uses the latest v_r and never waits for it"; OMPL's
``solve`` holds the GIL for the whole budget, ``../shared/notes/ompl-python.md``).

The loop calls ``submit`` with each new snapshot and ``poll`` every tick; neither blocks. At most
one request is in flight: a snapshot submitted while the planner is busy waits in the parent and
is replaced by newer ones, so the planner always plans from the latest. Plans come back through a
pipe read by a thread of the parent, and ``poll`` takes the newest into ``sink`` (a
:class:`qpctl.references.TrackedPlan`, or any object with a ``plan`` attribute such as
``planners.riskrrt.tracking.KanayamaTracker``), cut to ``max_age`` seconds: a plan not renewed in
time goes stale there (one slot after its cut end, ``TimedPlan.sample``), and the controller then
leaves the user in control with the fault ``stale_reference:<source>``.

``poll`` returns the faults, each naming the planner:

* ``planner_died:<name>``: the process ended;
* ``planner_hung:<name>``: no answer ``hang_after`` seconds after a request (or no start within
  ``start_timeout``);
* ``planner_garbage:<name>``: an answer that is not a plan with finite values of the right shapes
  (``check_plan``), or that cannot be read;
* ``planner_failed:<name>:<Exception>``: ``plan`` raised (the process stays: the plan ages out).

After the first three the process is killed (if need be) and a new one started from the same
factory; its plans flow again once it is ready. Times (``now``) come from the caller's clock.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import queue
import threading
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from qpctl.references.sources import TimedPlan, TrackedPlan

PlannerFactory = Callable[[], Any]  # picklable, returns a Planner (a class, a functools.partial)


@dataclass(frozen=True)
class _Request:
    seq: int
    state: Any
    goal: Any
    snapshot: Any
    budget: float


def _serve(factory: PlannerFactory, requests, results) -> None:
    """The planner process: build the planner, say so, then plan the newest request, forever."""
    planner = factory()
    results.send(("ready", -1, None))
    while True:
        request = requests.get()
        while True:  # only the newest matters
            try:
                request = requests.get_nowait()
            except queue.Empty:
                break
        try:
            plan = planner.plan(request.state, request.goal, request.snapshot, request.budget)
        except Exception as exc:  # reported by name; the parent decides
            results.send(("failed", request.seq, type(exc).__name__))
            continue
        results.send(("plan", request.seq, plan))


def check_plan(plan: Any, m: int) -> bool:
    """A usable plan: a TimedPlan with finite t0, dt > 0, P_g in [0, 1], commands (n >= 1, m) finite,
    and poses None or (n + 1, 3) finite."""
    if not isinstance(plan, TimedPlan):
        return False
    try:
        commands = np.asarray(plan.commands, dtype=float)
        poses = None if plan.poses is None else np.asarray(plan.poses, dtype=float)
        scalars = float(plan.t0), float(plan.dt), float(plan.confidence)
    except (TypeError, ValueError):
        return False
    if not (all(math.isfinite(s) for s in scalars) and scalars[1] > 0 and 0 <= scalars[2] <= 1):
        return False
    if commands.ndim != 2 or commands.shape[0] < 1 or commands.shape[1] != m or not np.all(np.isfinite(commands)):
        return False
    return poses is None or (poses.shape == (commands.shape[0] + 1, 3) and bool(np.all(np.isfinite(poses))))


def cut(plan: TimedPlan, max_age: float) -> TimedPlan:
    """The plan's slots that start within ``max_age`` of its t0 (at least one)."""
    n = max(1, min(len(plan.commands), int(math.ceil(max_age / plan.dt - 1e-9))))
    poses = None if plan.poses is None else np.asarray(plan.poses, dtype=float)[: n + 1]
    return replace(plan, commands=np.asarray(plan.commands, dtype=float)[:n], poses=poses)


class _Worker:
    """One planner process, its two channels and the thread that reads its answers."""

    def __init__(self, context, factory: PlannerFactory, started: float) -> None:
        self.requests = context.Queue()
        reader, writer = context.Pipe(duplex=False)
        self.process = context.Process(target=_serve, args=(factory, self.requests, writer), daemon=True)
        self.process.start()
        writer.close()  # the child holds the only write end: its death is an EOF here
        self.answers: queue.SimpleQueue = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._read, args=(reader,), daemon=True)
        self.thread.start()
        self.started, self.ready, self.in_flight, self.sent_at = started, False, None, 0.0

    def _read(self, reader) -> None:
        while True:
            try:
                self.answers.put(reader.recv())
            except (EOFError, OSError):
                self.answers.put(("eof", -1, None))
                return
            except Exception:  # unpicklable bytes: garbage, and the stream cannot be trusted
                self.answers.put(("unreadable", -1, None))
                return

    def stop(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.requests.cancel_join_thread()  # never wait for a dead reader to drain the queue
        self.requests.close()


class PlannerProcess:
    """Run the planner ``factory()`` builds in its own process (module docstring). ``m``: the
    command size a plan must have; ``context``: the multiprocessing start method."""

    def __init__(self, factory: PlannerFactory, name: str, now: float, *, m: int = 2, sink: Any = None,
                 max_age: float = 0.5, hang_after: float = 1.0, start_timeout: float = 30.0,
                 context: str = "spawn") -> None:
        if not (max_age > 0 and hang_after > 0 and start_timeout > 0):
            raise ValueError("planner process: max_age, hang_after and start_timeout must be positive")
        self.factory, self.name, self.m = factory, name, m
        self.sink = TrackedPlan() if sink is None else sink
        self.max_age, self.hang_after, self.start_timeout = max_age, hang_after, start_timeout
        self._context = mp.get_context(context)
        self._seq = 0
        self._pending: _Request | None = None
        self.restarts = 0
        self._worker = _Worker(self._context, factory, now)

    @property
    def pid(self) -> int | None:
        return self._worker.process.pid

    def submit(self, state, goal, snapshot, budget: float, now: float) -> None:
        """Queue a request (replacing one not yet sent); sent at once when the planner is idle."""
        self._seq += 1
        self._pending = _Request(self._seq, state, goal, snapshot, float(budget))
        self._send(now)

    def poll(self, now: float) -> list[str]:
        """Take the answers in, check the process; the faults of this call (module docstring)."""
        faults: list[str] = []
        w = self._worker
        while True:
            try:
                kind, seq, payload = w.answers.get_nowait()
            except queue.Empty:
                break
            if kind == "ready":
                w.ready = True
            elif kind == "plan" and seq == w.in_flight:
                w.in_flight = None
                if check_plan(payload, self.m):
                    self.sink.plan = cut(payload, self.max_age)
                else:
                    return self._restart(f"planner_garbage:{self.name}", now)
            elif kind == "failed" and seq == w.in_flight:
                w.in_flight = None
                faults.append(f"planner_failed:{self.name}:{payload}")
            elif kind == "unreadable":
                return self._restart(f"planner_garbage:{self.name}", now)
            elif kind == "eof":
                return self._restart(f"planner_died:{self.name}", now)
        if not w.process.is_alive():
            return faults + self._restart(f"planner_died:{self.name}", now)
        late = (w.in_flight is not None and now - w.sent_at > self.hang_after) or \
            (not w.ready and now - w.started > self.start_timeout)
        if late:
            return faults + self._restart(f"planner_hung:{self.name}", now)
        self._send(now)
        return faults

    def __call__(self, tick):
        """As a reference source: poll at the tick's time (faults go to the tick), then the sink's reference."""
        tick.faults.extend(self.poll(tick.t))
        return self.sink(tick)

    def close(self) -> None:
        self._worker.stop()

    def _send(self, now: float) -> None:
        w = self._worker
        if self._pending is None or not w.ready or w.in_flight is not None:
            return
        w.requests.put(self._pending)
        w.in_flight, w.sent_at, self._pending = self._pending.seq, now, None

    def _restart(self, fault: str, now: float) -> list[str]:
        self._worker.stop()
        self._worker = _Worker(self._context, self.factory, now)
        self.restarts += 1
        return [fault]
