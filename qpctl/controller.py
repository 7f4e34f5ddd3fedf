"""SharedController: one ``step()`` per control tick, as a pipeline of parts.

check the inputs -> build the tick's state once (:class:`qpctl.tick.Tick`) -> the reference ->
the mode's recipe (task terms and sharing, :mod:`qpctl.modes`) -> the level-0 clamp -> the
joystick force -> the output check. The memories of the mode (doorposts passed, laser points,
the corridor pose) are carried by odometry at the start of every tick, safe stops included.

It never raises inside the loop: an untrusted input (not a number, NaN, infinity, a stale or
future joystick sample, a time stamp that repeats or goes backward, a negative distance to
danger, a reference without its distance) gives a command that decelerates toward rest within
the bounds and a fault that names it; a feature that is not seen fades its task out (over
``fade_time``) with a fault, without stopping the chair.
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np
from numpy.typing import NDArray

from .checks import finite
from .config import DOORPOST_CLEARANCE, ControllerConfig, CorridorAssist, Interval
from .faults import Unsafe
from .features.corridor import X_F_AT_INFINITY, desired_theta_m
from .haptics import force_feedback
from .memory.odometry import Motion
from .modes import MODES, TASK_MODES, Mode
from .observation import Command, Observation
from .references.reference import trusted
from .references.servo import doorpost_weight
from .references.sources import FromObservation, ReferenceSource
from .robots import RobotModel, Unicycle
from .sharing.result import Shared
from .terms.people import INTIMATE_ZONE
from .tick import Tick

Array = NDArray[np.float64]

__all__ = ["DOORPOST_CLEARANCE", "INTIMATE_ZONE", "TASK_MODES", "X_F_AT_INFINITY", "Command", "ControllerConfig",
           "CorridorAssist", "Interval", "Observation", "SharedController", "doorpost_weight"]


class SharedController:
    """Runs ``config.task`` in ``config.mode`` for ``robot`` (any
    :class:`~qpctl.robots.RobotModel`, the wheelchair's unicycle by default); holds u_prev and
    the mode's parts. A mode written for other robots is refused here (ValueError).

    ``reference``: where the modes that share an outside reference (navigation) get it each
    tick: any :class:`~qpctl.references.ReferenceSource` (a tracked plan, a callable); by
    default the observation's own (``Observation.reference``, or its bare ``v_r``)."""

    def __init__(self, config: ControllerConfig, robot: RobotModel | None = None,
                 reference: ReferenceSource | None = None) -> None:
        self.config = config
        self.robot = robot or Unicycle()
        self.mode: Mode = MODES[(config.task, config.mode)]
        self.mode.check_robot(self.robot)
        self.source = reference or FromObservation(config.reference_max_age)
        self.reset()

    def reset(self, u0: Array | None = None) -> None:
        """Back to rest (or ``u0``) with fresh parts: no memory, latch or warm start survives."""
        self.u_prev = np.zeros(self.robot.m) if u0 is None else np.asarray(u0, dtype=float)
        self._v_op_prev = self.u_prev.copy()
        self._t_prev: float | None = None
        self._state: Array | None = None  # the last state received, carried by u (safe stops)
        self.recipe = self.mode.build(self.config, self.robot)

    @property
    def theta_m_star(self) -> float:
        c = self.config
        return desired_theta_m(c.corridor_mount) if c.theta_m_star is None else c.theta_m_star

    # -- the tick ---------------------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        dt = self.config.dt
        faults: list[str] = []
        try:
            dt, clock_fault = self._clock(obs.t)
            self._carry(dt)  # what the chair remembers moves with it on every tick
            bad = clock_fault or self._check(obs)
            if bad:
                return self._safe(dt, bad)
            if obs.state is not None:
                self._state = np.asarray(obs.state, dtype=float)
            for memory in self.recipe.memories:
                memory.see(obs)
            if obs.t - obs.joystick_t > self.config.joystick_timeout:
                return self._safe(dt, "stale_joystick")
            v_op = self._limit_user(np.asarray(obs.v_op, dtype=float), dt)
            state = self._state
            level0 = self.robot.level0(state, self.u_prev, dt)
            tick = Tick(obs.t, dt, v_op, self.u_prev, level0, state, obs, self.config, self.robot, faults)
            if self.mode.external:
                tick.reference = self._reference(tick)
            shared: Shared = self.recipe(tick)
            u = level0.nearest(shared.u)
            # the force points along the correction actually applied, after the clamp
            force = np.zeros(2) if shared.share is None else force_feedback(u, v_op, shared.share, self.config.force)
            if not finite(shared.u, u, shared.assist, force):
                return self._safe(dt, "non_finite_output", faults)
        except Unsafe as exc:
            return self._safe(dt, str(exc), faults)
        except Exception as exc:  # the loop must never raise: record and stop safely
            return self._safe(dt, f"internal_error:{type(exc).__name__}", faults)
        clamped = bool((np.abs(u - shared.u) > 1e-12).any())
        self._sent(u, dt)
        return Command(u, shared.assist, force, shared.u, v_op, clamped, shared.diagnostics, tuple(faults))

    def _check(self, obs: Observation) -> str | None:
        """The fault of the first input that cannot be trusted, None when all can."""
        if obs.v_op is None:
            return "missing_user_command"
        if np.shape(obs.v_op) != (self.robot.m,):
            return "bad_user_command"
        if obs.state is None and self.robot.needs_state:
            return "missing_robot_state"  # its level 0 (joint, steering limits) depends on it
        if obs.state is not None and np.shape(obs.state) != (self.robot.state_size,):
            return "bad_robot_state"
        if isinstance(obs.joystick_t, bool) or not isinstance(obs.joystick_t, Real):
            return "bad_joystick_stamp"  # not a number at all (None, a string, an array)
        if not finite(obs.t, obs.v_op, obs.joystick_t, obs.v_f, obs.v_r, obs.confidence, obs.people, obs.obstacles,
                      obs.state):
            return "non_finite_input"
        if obs.joystick_t > obs.t:
            return "joystick_from_future"
        if obs.people is not None and len(obs.people) and np.shape(obs.people)[1:] != (4,):
            return "bad_people_input"  # rows of x, y, vx, vy in F_r
        if obs.obstacles is not None and len(obs.obstacles) and np.shape(obs.obstacles)[1:] != (2,):
            return "bad_obstacles_input"  # rows of x, y in F_r
        d = obs.danger_distance
        if d is not None and not (isinstance(d, Real) and d >= 0):  # NaN fails d >= 0; +inf: nothing in range
            return "bad_danger_distance"
        return None

    def _reference(self, tick: Tick):
        """The source's reference when it can be trusted now, else None with a fault: none at
        all (``no_robot_command``), too old or not finite (:func:`qpctl.references.trusted`),
        or a source that failed (``reference_failed:<error>``). The mode then leaves the user
        in control (A = 0), under its barriers. A reference without the distance to danger that
        weighs it is the safe command (``missing_danger_distance``)."""
        try:
            ref = self.source(tick)
        except Exception as exc:  # a plugged-in source must not stop the loop
            tick.faults.append(f"reference_failed:{type(exc).__name__}")
            return None
        if ref is None:
            tick.faults.append("no_robot_command")
            return None
        fault = trusted(ref, tick.t, self.robot.m)
        if fault is None and self.mode.external and tick.obs.danger_distance is None:
            # (7.8) cannot weigh the reference without it: an integration error, not a lapse of
            # the source, so the safe command rather than the user alone
            raise Unsafe("missing_danger_distance")
        if fault:
            tick.faults.append(fault)
            return None
        return ref

    def _carry(self, dt: float) -> None:
        """Move the mode's memories by the command sent over the last tick (odometry)."""
        memories = self.recipe.memories
        if all(m.empty for m in memories):
            return
        motion = Motion.of(self.robot, self.u_prev, dt)
        for memory in memories:
            memory.carry(motion)

    def _limit_user(self, v_op: Array, dt: float) -> Array:
        """The user's command inside the velocity box, rate-limited along its own history.

        Limiting it around u_prev instead (level 0 of the output) would feed the blend's own
        output back as the user's wish: under a partial assistance A the blend then settles at
        omega_r + (1 - A) du dt / A instead of (1 - A) omega_op + A omega_r, so the robot keeps
        the turn it started (seen in the 4.2.3 runs). When nothing is active the output equals
        this command, which moves by at most du dt per tick like any level-0 command.
        """
        lim = self.robot.limits
        step = lim.du_max * dt
        # (np.minimum / np.maximum: np.clip costs microseconds more, twice a tick)
        v = np.minimum(np.maximum(np.minimum(np.maximum(v_op, lim.u_min), lim.u_max), self._v_op_prev - step),
                       self._v_op_prev + step)
        self._v_op_prev = v
        return v

    def _clock(self, t) -> tuple[float, str | None]:
        """The period since the last tick, and the fault of a stamp that cannot be used.

        The nominal period when the stamp cannot be trusted; the clock then moves on by that
        period for a stamp that is not finite (so the next tick's rate box is not widened), and
        stays for one that repeats or goes backward (the next good stamp is measured from the
        last good one)."""
        dt = self.config.dt
        if isinstance(t, bool) or not isinstance(t, Real):
            fault = "bad_time_stamp"  # not a number at all (None, a string, an array)
        elif not math.isfinite(t):
            fault = None  # reported with the other non-finite inputs
        elif self._t_prev is not None and t <= self._t_prev:
            return dt, "time_stamp_repeated" if t == self._t_prev else "time_stamp_backward"
        else:
            if self._t_prev is not None and t - self._t_prev < 10 * dt:
                dt = t - self._t_prev
            self._t_prev = float(t)
            return dt, None
        if self._t_prev is not None:
            self._t_prev += dt
        return dt, fault

    def _sent(self, u: Array, dt: float) -> None:
        """u goes out: it is the next tick's u_prev, and the state it leads to is the one a
        safe stop uses until the next state arrives."""
        self.u_prev = u
        if self._state is not None:
            try:
                self._state = self.robot.integrate(self._state, u, dt)
            except (ValueError, ArithmeticError):  # a state the model cannot carry (a bicycle's
                self._state = None  # wheels at 90 degrees): nothing to predict until the next one

    def _safe(self, dt: float, fault: str, faults: list[str] | None = None) -> Command:
        if self._state is None and self.robot.needs_state:
            # no state yet: the rate box alone, toward rest (slowing down never takes a joint
            # further than keeping on would)
            u = self.robot.limits.decelerate(self.u_prev, dt)
        else:
            u = self.robot.decelerate(self._state, self.u_prev, dt)
        self._sent(u, dt)
        # the user's limited command restarts from what the chair does: otherwise, once inputs
        # are trusted again, it would ramp back from its old value even if the user asks for 0
        self._v_op_prev = u.copy()
        zero = np.zeros(self.robot.m)
        return Command(u, zero, zero, u, zero, False, {}, tuple((faults or []) + [fault]))
