"""Receding-horizon shared control (the ``qp_mpc`` mode): one condensed QP per tick.

The horizon holds N inputs u_k = (v_k, omega_k), k = 0..N-1, of the unicycle (1.1)-(1.2)
integrated exactly over each tick (the arc of :meth:`qpctl.robots.Unicycle.integrate`), from the
state x_0 = (x, y, theta) the controller knows: the pose relative to the corridor's centre line
reconstructed from the features (3.2.1, :func:`qpctl.clearance.pose_from_features`), or the
robot's own frame when only doorposts (3.15)-(3.17) are seen. Each tick solves

    min  sum_k ||u_k - t||^2_Q + sum_{k>=1} ||u_k - u_{k-1}||^2_R + sum_i (rho_1 s_i + rho_2 s_i^2)
    s.t. u_0 in level 0 (the velocity box and the rate box around u_prev, with the fallback move
         toward the box: :meth:`qpctl.robots.Limits.level0_box`, exactly as :mod:`qpctl.hqp`),
         u_k in the box reachable from level 0, |u_k - u_{k-1}| <= du_max dt,
         d_i(x_k) + grad d_i . (x_k - xbar_k) + s_i >= d_safe,  s_i >= 0,

where t = (I - A) v_op + A v_r is the sharing of (7.7) (tracking v_op with weight I - A and v_r
with weight A is ||u - t||^2 plus a constant, since the two weights sum to I), with A from
(7.8)-(7.9) for the corridor's walls and for navigation, or the (4.13) weights
(1 - exp(-alpha), alpha) for the doorway. The distances d_i are those of each footprint corner to
each wall (half-plane) and of each disc of a cover of the footprint to each obstacle point.
They are linearised about the previous tick's plan shifted by one step, rolled out from the
current state: the states are affine in the input correction du = u - ubar through the condensed
sensitivity dX/dU, the product of the step Jacobians that casadi derives symbolically once, at
construction (the distance gradients are plain geometry, in numpy). The slacks keep the QP
feasible whatever the geometry; only u_0 is applied.

Warm start: the shifted plan is both the linearisation point and the origin du = 0 of the QP.
The QP (2N = 40 inputs plus one slack per distance row that can still bind, 48 to 58 variables
in the corridor runs) is small and dense, so it goes to a dense active-set solver through
qpsolvers (DAQP, or quadprog). bench/mpc_step.py solves the same QPs through casadi's own conic
interface too (qpOASES, DAQP): about 4.5 times slower, with the same DAQP underneath, so the
difference is the interface's overhead; hence casadi builds and differentiates the model and
qpsolvers solves.
The solvers start cold (qpsolvers passes DAQP no active set); the solve is about a sixth of
the step, the rest being the model, the rows and the controller around them.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import qpsolvers
from numpy.typing import NDArray

from .checks import non_negative, positive
from .clearance import pose_from_features
from .features.corridor import CorridorFeatures
from .frames import Mount
from .robots import Footprint, Limits

Array = NDArray[np.float64]

MPC_SOLVERS = ("daqp", "quadprog")  # dense active-set: exact on the bounds, fastest at this size
# DAQP's default primal tolerance (1e-6) lets a bound of level 0 be crossed by up to that much
SOLVER_OPTIONS = {"daqp": {"primal_tol": 1e-12}, "quadprog": {}}
PIN = 1e-12  # an input box narrower than this is a point
_SINC_SERIES = 1e-4  # |omega dt / 2| below this: sin(a)/a by its series (no 0/0 in the graph)


@dataclass(frozen=True)
class MPCParams:
    """Weights and sizes of the receding-horizon QP (ours: the thesis has no MPC)."""

    horizon: int = 20  # N dt >= v_max / (2 dv_max): an obstacle enters the horizon before the braking distance
    track: tuple[float, float] = (1.0, 1.0)  # Q: weights of (v, omega) on u_k - t
    rate: tuple[float, float] = (0.2, 0.02)  # R: weights of (v, omega) on u_k - u_{k-1}, k >= 1
    slack_l1: float = 1e3  # exact penalty: a satisfiable row whose multiplier is below it is met exactly
    slack_l2: float = 1e4
    d_safe: float = 0.05  # m, clearance every distance row keeps
    discs: int = 3  # discs covering the footprint for the distances to points
    max_points: int = 4  # nearest obstacle points (doorposts, people) the QP keeps rows for
    scan_points: int = 8  # navigation: nearest laser returns (one per sector of bearing) the QP keeps rows for
    solver: str = "daqp"

    def __post_init__(self) -> None:
        if self.horizon < 10:
            raise ValueError(f"mpc.horizon: need at least 10 steps, got {self.horizon}")
        if not (positive(self.track) and non_negative(self.rate)):
            raise ValueError("mpc: track weights must be positive, rate weights non-negative")
        if not (positive(self.slack_l1, self.slack_l2) and non_negative(self.d_safe)):
            raise ValueError("mpc: slack weights must be positive, d_safe non-negative")
        if self.discs < 1 or self.max_points < 0 or self.scan_points < 0:
            raise ValueError("mpc: need discs >= 1, max_points >= 0 and scan_points >= 0")
        if self.solver not in MPC_SOLVERS:
            raise ValueError(f"mpc.solver: {self.solver!r} is not one of {', '.join(MPC_SOLVERS)}")


@dataclass(frozen=True)
class Surroundings:
    """What the distance rows keep away from, in the frame of the state x_0.

    ``walls`` (k x 3): half-planes n . p >= c of free space, rows (n_x, n_y, c) with |n| = 1;
    ``points`` (j x 2): obstacle points (doorposts, people) at x_0's time; ``velocities``
    (j x 2, None: at rest) moves them at constant velocity over the horizon (as Risk-RRT
    extrapolates people); ``margins`` (j, None: 0) is the clearance each point needs beyond
    d_safe (a person's intimate zone)."""

    walls: Array
    points: Array
    velocities: Array | None = None
    margins: Array | None = None

    @classmethod
    def none(cls) -> "Surroundings":
        return cls(np.zeros((0, 3)), np.zeros((0, 2)))


@dataclass(frozen=True)
class MPCResult:
    u: Array  # u_0, inside level 0
    plan: Array  # (N, 2) the inputs of the horizon (u_0 first), the next tick's linearisation
    status: str  # "optimal" or "failed: <why>"
    solve_time: float  # s inside the QP solver, as qpsolvers measured it
    rows: int  # distance rows the QP kept (the others cannot bind)
    slack: float  # largest slack: how far a linearised distance row had to give way [m]
    bound_error: float  # how far the solver's u_0 was outside level 0 before the exact clip

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


def footprint_discs(footprint: Footprint, n: int) -> tuple[Array, float]:
    """Centres (n x 2, robot frame) and common radius of n discs along the footprint's length
    that together cover it (each covers a length / n slice of the rectangle)."""
    step = footprint.length / n
    cx = -footprint.axle_from_rear + step * (np.arange(n) + 0.5)
    return np.column_stack([cx, np.zeros(n)]), float(np.hypot(step / 2, footprint.width / 2))


def _unicycle_step(x, u, dt):
    """One exact tick of (1.2): the chord v dt sinc(omega dt / 2) along theta + omega dt / 2."""
    a = 0.5 * u[1] * dt
    small = ca.fabs(a) < _SINC_SERIES
    a_safe = ca.if_else(small, 1.0, a)
    sinc = ca.if_else(small, 1.0 - a**2 / 6.0 + a**4 / 120.0, ca.sin(a_safe) / a_safe)
    chord = u[0] * dt * sinc
    mid = x[2] + a
    return ca.vertcat(x[0] + chord * ca.cos(mid), x[1] + chord * ca.sin(mid), x[2] + 2.0 * a)


def build_step_function() -> ca.Function:
    """casadi Function (x, u, dt) -> (x+, dx+/dx, dx+/du) of one tick, Jacobians symbolic."""
    x, u, dt = ca.SX.sym("x", 3), ca.SX.sym("u", 2), ca.SX.sym("dt")
    f = _unicycle_step(x, u, dt)
    return ca.Function("unicycle_step", [x, u, dt], [f, ca.jacobian(f, x), ca.jacobian(f, u)])


def build_rollout(horizon: int) -> ca.Function:
    """The model along the horizon, differentiated once by casadi: (x0, U, dt) -> one dense
    column holding, column-major, X = (x_1..x_N) (3 x N), A_k = dx_{k+1}/dx_k (3 x 3N) and
    B_k = dx_{k+1}/du_k (3 x 2N). One short column because converting casadi's matrices to
    numpy costs per element (about as much as the call): the condensing (:func:`condense`) and
    the distance rows (:func:`distance_rows`) are done in numpy."""
    x0, U, dt = ca.SX.sym("x0", 3), ca.SX.sym("U", 2 * horizon), ca.SX.sym("dt")
    step = build_step_function()
    X, A, B = [], [], []
    x = x0
    for k in range(horizon):
        x, a, b = step(x, U[2 * k: 2 * k + 2], dt)
        X.append(x), A.append(a), B.append(b)
    out = ca.vertcat(*(ca.vec(ca.densify(ca.horzcat(*m))) for m in (X, A, B)))
    return ca.Function("rollout", [x0, U, dt], [out])


def distance_rows(X: Array, env: Surroundings, footprint: Footprint, discs: int, dt: float) -> tuple[Array, Array]:
    """The distances at each state x_{k+1} of X (N x 3) and their gradients in the state: per
    state, every corner to every wall (n . p - c, the half-plane n . p >= c being free space),
    then every disc of the cover to every point where it is then, p + v (k + 1) dt (the disc's
    radius and the point's margin subtracted). Returns D (N, rows) and dD/dx (N, rows, 3)."""
    c, s = np.cos(X[:, 2])[:, None], np.sin(X[:, 2])[:, None]

    def placed(body: Array) -> tuple[Array, Array, Array, Array]:
        """World positions (N, k) of body points and their derivatives in theta."""
        bx, by = body[:, 0], body[:, 1]
        return (X[:, :1] + bx * c - by * s, X[:, 1:2] + bx * s + by * c, -bx * s - by * c, bx * c - by * s)

    n = X.shape[0]
    blocks_d, blocks_g = [np.zeros((n, 0))], [np.zeros((n, 0, 3))]
    if env.walls.shape[0]:
        px, py, tx, ty = placed(footprint.corners())
        nx, ny, off = (env.walls[:, i][None, :, None] for i in range(3))  # (1, walls, 1)
        d = nx * px[:, None] + ny * py[:, None] - off  # (N, walls, corners)
        dth = nx * tx[:, None] + ny * ty[:, None]
        g = np.stack([np.broadcast_to(nx, d.shape), np.broadcast_to(ny, d.shape), dth], axis=-1)
        blocks_d.append(d.reshape(n, -1)), blocks_g.append(g.reshape(n, -1, 3))
    if env.points.shape[0]:
        centres, radius = footprint_discs(footprint, discs)
        qx, qy, tx, ty = placed(centres)
        P = np.broadcast_to(env.points, (n,) + env.points.shape)
        if env.velocities is not None:
            P = P + dt * np.arange(1, n + 1)[:, None, None] * env.velocities[None]
        ex = P[:, :, 0, None] - qx[:, None]  # (N, points, discs)
        ey = P[:, :, 1, None] - qy[:, None]
        dist = np.hypot(ex, ey)
        d = dist - radius - (0.0 if env.margins is None else env.margins[None, :, None])
        # the gradient of |P - q| is -(P - q) / |P - q| . dq; max() only guards P on a centre
        inv = 1.0 / np.maximum(dist, 1e-12)
        g = np.stack([-ex * inv, -ey * inv, -(ex * tx[:, None] + ey * ty[:, None]) * inv], axis=-1)
        blocks_d.append(d.reshape(n, -1)), blocks_g.append(g.reshape(n, -1, 3))
    return np.concatenate(blocks_d, axis=1), np.concatenate(blocks_g, axis=1)


def condense(A: Array, B: Array) -> Array:
    """dX/dU of the rollout, (N, 3, 2N) (block k: dx_{k+1}/dU), from the step Jacobians
    A_k (N x 3 x 3), B_k (N x 3 x 2): dx_{k+1} = A_k dx_k + B_k du_k with dx_0 = 0."""
    n = A.shape[0]
    S = np.zeros((n, 3, 2 * n))
    prev = np.zeros((3, 2 * n))
    for k in range(n):
        # u_j moves x_{k+1} only for j <= k: the columns beyond 2k + 2 stay zero
        S[k, :, : 2 * k] = A[k] @ prev[:, : 2 * k]
        S[k, :, 2 * k: 2 * k + 2] = B[k]
        prev = S[k]
    return S


def horizon_boxes(limits: Limits, u_prev: Array, dt: float, horizon: int) -> tuple[Array, Array]:
    """(N, 2) lower and upper bounds of u_k: level 0 for k = 0, then the box reachable from it.

    Component by component, a box inside the velocity bounds is followed by the velocity box
    (the rate rows do the rest); a box collapsed to the fallback point outside them is followed
    by the next fallback point, level0_box applied to it. Each u_k then has a u_{k+1} within the
    rate bounds, so the hard constraints are never infeasible. A box narrower than PIN (a
    fallback point that lands within rounding of one rate step from the velocity box) is pinned
    at its lower end, a point of it: left as a sliver it makes the QP degenerate, and DAQP at
    its tight tolerance can then call it infeasible.
    """
    lo, hi = np.tile(limits.u_min, (horizon, 1)), np.tile(limits.u_max, (horizon, 1))
    lo[0], hi[0] = _pinned(*limits.level0_box(np.asarray(u_prev, dtype=float), dt))
    if np.all(lo[0] >= limits.u_min) and np.all(hi[0] <= limits.u_max):
        return lo, hi  # the usual case: level 0 inside the velocity box
    for k in range(1, horizon):
        outside = (lo[k - 1] == hi[k - 1]) & ((lo[k - 1] < limits.u_min) | (hi[k - 1] > limits.u_max))
        nlo, nhi = limits.level0_box(lo[k - 1], dt)
        lo[k], hi[k] = _pinned(np.where(outside, nlo, limits.u_min), np.where(outside, nhi, limits.u_max))
    return lo, hi


def _pinned(lo: Array, hi: Array) -> tuple[Array, Array]:
    return lo, np.where(hi - lo < PIN, lo, hi)


def reachable(lo: Array, hi: Array, step: Array) -> tuple[Array, Array]:
    """The inputs each u_k can take given the boxes (N x 2) and |u_k - u_{k-1}| <= step:
    lo'_k = max(lo_k, lo'_{k-1} - step), i.e. max_{j<=k} (lo_j - (k - j) step), and alike above."""
    k = np.arange(lo.shape[0])[:, None] * step
    return np.maximum.accumulate(lo + k, axis=0) - k, np.minimum.accumulate(hi - k, axis=0) + k


def shifted_plan(previous: Array | None, fallback: Array, lo: Array, hi: Array) -> Array:
    """The linearisation inputs: last tick's plan shifted by one step (its last input repeated),
    or ``fallback`` held over the horizon on the first tick; put inside this tick's boxes."""
    n = lo.shape[0]
    if previous is None or previous.shape != lo.shape:
        base = np.tile(np.asarray(fallback, dtype=float), (n, 1))
    else:
        base = np.vstack([previous[1:], previous[-1:]])
    return np.clip(base, lo, hi)


def _difference(n: int) -> Array:
    """(2(n-1) x 2n): u_k - u_{k-1} for k = 1..n-1, stacked."""
    Dm = np.zeros((2 * (n - 1), 2 * n))
    idx = np.arange(2 * (n - 1))
    Dm[idx, idx + 2] = 1.0
    Dm[idx, idx] = -1.0
    return Dm


class RecedingHorizon:
    """The qp_mpc controller core: the casadi model is built once; :meth:`solve` is one tick."""

    def __init__(self, params: MPCParams, limits: Limits, footprint: Footprint) -> None:
        self.params = params
        self.limits = limits
        self.footprint = footprint
        self.model = build_rollout(params.horizon)
        n = params.horizon
        self._Dm = _difference(n)
        Q = np.tile(np.asarray(params.track, dtype=float), n)
        R = np.tile(np.asarray(params.rate, dtype=float), n - 1)
        self._Q = Q
        self._du_tile = np.tile(limits.du_max, n - 1)
        self._H_u = 2.0 * (np.diag(Q) + self._Dm.T @ (R[:, None] * self._Dm))

    def linearise(self, x0: Array, plan: Array, dt: float, env: Surroundings) -> tuple[Array, Array, Array, Array]:
        """About ``plan`` (N x 2) from x0: the states X (N x 3), the condensed sensitivity
        dX/dU (N x 3 x 2N), the distance rows D and their Jacobian dD/dU (rows x 2N), rows in
        the order of :func:`distance_rows`, state after state."""
        n = self.params.horizon
        out = self.model(np.asarray(x0, dtype=float), plan.ravel(), dt).full().ravel()
        X, A, B = np.split(out, [3 * n, 12 * n])
        X = X.reshape(n, 3)
        A = A.reshape(n, 3, 3).transpose(0, 2, 1)  # column-major 3 x 3N: block k is columns 3k..3k+2
        B = B.reshape(n, 2, 3).transpose(0, 2, 1)
        S = condense(A, B)
        D, G = distance_rows(X, env, self.footprint, self.params.discs, dt)
        return X, S, D.ravel(), (G @ S).reshape(-1, 2 * n)

    def solve(self, x0: Array, target: Array, u_prev: Array, dt: float, env: Surroundings,
              previous: Array | None = None) -> MPCResult:
        """One tick: linearise about the shifted ``previous`` plan, solve the QP, return u_0.

        ``target`` is t = (I - A) v_op + A v_r of (7.7), held over the horizon."""
        p, n = self.params, self.params.horizon
        lo, hi = horizon_boxes(self.limits, u_prev, dt, n)
        ubar = shifted_plan(previous, target, lo, hi)
        _, _, D, JD = self.linearise(x0, ubar, dt, env)
        problem, r = self._problem(ubar, np.asarray(target, dtype=float), lo, hi, dt, D, JD)
        sol = _solve(problem, p.solver)
        if sol is None:
            return MPCResult(np.clip(ubar[0], lo[0], hi[0]), ubar, "failed: no solver found a solution",
                             0.0, r, np.nan, np.nan)
        m = 2 * n
        du = np.asarray(sol.x[:m], dtype=float)
        plan = ubar + du.reshape(n, 2)
        u0 = np.clip(plan[0], lo[0], hi[0])
        err = float(np.max(np.abs(u0 - plan[0])))
        plan[0] = u0
        slack = float(np.max(sol.x[m:])) if r else 0.0
        return MPCResult(u0, plan, "optimal", float(getattr(sol, "solve_time", 0.0) or 0.0), r, slack,
                         err)

    def _problem(self, ubar: Array, target: Array, lo: Array, hi: Array, dt: float, D: Array,
                 JD: Array) -> tuple[qpsolvers.Problem, int]:
        """The QP over z = (du, s), du = U - ubar (2N) and one slack per kept distance row, and
        the number of those rows."""
        p, m = self.params, 2 * self.params.horizon
        u = ubar.ravel()
        dlo, dhi = (lo - ubar).ravel(), (hi - ubar).ravel()
        # a row whose smallest value over the inputs the bounds and rates let the plan reach
        # already clears d_safe cannot bind
        rlo, rhi = reachable(lo, hi, self.limits.du_max * dt)
        keep = D + np.minimum(JD * (rlo - ubar).ravel(), JD * (rhi - ubar).ravel()).sum(axis=1) < p.d_safe
        Jk, Dk = JD[keep], D[keep]
        r = Dk.size
        # rate rows wherever one end is free: two fallback points in a row are one rate step
        # apart by construction, and a row between them would only add a degenerate constraint
        free = (hi > lo).ravel()
        pair = free[2:] | free[:-2]
        Dm = self._Dm[pair]
        k = Dm.shape[0]
        step, rate = self._du_tile[pair] * dt, Dm @ u
        slack = np.arange(m, m + r)
        P = np.zeros((m + r, m + r))
        P[:m, :m] = self._H_u
        P[slack, slack] = 2.0 * p.slack_l2
        q = np.concatenate([self._H_u @ u - 2.0 * self._Q * np.tile(target, p.horizon), np.full(r, p.slack_l1)])
        G = np.zeros((2 * k + r, m + r))
        G[:k, :m], G[k: 2 * k, :m], G[2 * k:, :m] = Dm, -Dm, -Jk
        G[2 * k + np.arange(r), slack] = -1.0
        h = np.concatenate([step - rate, step + rate, Dk - p.d_safe])
        lb = np.concatenate([dlo, np.zeros(r)])
        ub = np.concatenate([dhi, np.full(r, np.inf)])
        return qpsolvers.Problem(P, q, G, h, lb=lb, ub=ub), r


def _solve(problem: qpsolvers.Problem, solver: str):
    """``solver`` first, then the other dense one: an active-set solver can refuse a degenerate
    problem that the other solves. None when both fail."""
    for name in dict.fromkeys((solver,) + MPC_SOLVERS):
        try:
            sol = qpsolvers.solve_problem(problem, solver=name, **SOLVER_OPTIONS[name])
        except Exception:  # noqa: BLE001 - a solver's own exception is one more refusal
            continue
        if sol.x is not None and sol.found and np.all(np.isfinite(sol.x)):
            return sol
    return None


def corridor_frame(f: CorridorFeatures, mount: Mount, width: float) -> tuple[Array, Surroundings]:
    """x_0 = (0, y, theta) relative to the centre line, from the features (3.2.1), and the two
    walls |y| <= width / 2 as half-planes (the position along the corridor does not matter)."""
    y, th = pose_from_features(f, mount)
    return np.array([0.0, y, th]), corridor_walls(width)


def corridor_walls(width: float) -> Surroundings:
    """The two walls |y| <= width / 2 of the corridor frame, as half-planes."""
    return Surroundings(np.array([[0.0, -1.0, -width / 2], [0.0, 1.0, -width / 2]]), np.zeros((0, 2)))


def with_people(env: Surroundings, people: Array, x0: Array, limit: int, margin: float) -> Surroundings:
    """``env`` plus the ``limit`` nearest people, rows (x, y, vx, vy) in the robot frame, moved
    into the frame of x0 (the robot at x0) and extrapolated at their velocity, each kept
    ``margin`` beyond d_safe."""
    P = np.asarray(people, dtype=float)  # (n, 4), checked by the controller
    P = P[np.argsort(np.hypot(P[:, 0], P[:, 1]))[:limit]]
    c, s = np.cos(x0[2]), np.sin(x0[2])
    R = np.array([[c, -s], [s, c]])
    k = env.points.shape[0]
    vel = np.zeros((k, 2)) if env.velocities is None else env.velocities
    mar = np.zeros(k) if env.margins is None else env.margins
    return Surroundings(env.walls, np.vstack([env.points, P[:, :2] @ R.T + x0[:2]]),
                        np.vstack([vel, P[:, 2:] @ R.T]), np.concatenate([mar, np.full(len(P), margin)]))
