"""Tests for qpctl.inverse: the continuous pseudo-inverse (4.4)-(4.5), the projector (4.7) and
the inverse activated by a projector (6.12)-(6.13).

Continuity bounds used below. With ``M = max_P ||pinv(J_P)||_2`` over row subsets P, the
derivative of (4.4) in ``h_i`` is ``sum_Q w_Q (pinv(J_{Q+i}) - pinv(J_Q))`` over subsets Q of
the other rows, whose weights sum to 1, so ``||d J^(+H) / d h_i|| <= 2 M`` and

    ||J^(+H)(h') - J^(+H)(h)|| <= 2 M ||h' - h||_1 <= 2 sqrt(k) M ||h' - h||_2.

When J moves too and every J_P keeps its rank, Wedin's bound
``||pinv(B) - pinv(A)|| <= mu max(||pinv(A)||, ||pinv(B)||)^2 ||B - A||`` with
``mu = (1 + sqrt 5) / 2`` adds ``mu M^2 ||J' - J||``. Run with ``pytest -s`` to see the
measured ratios.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import qpctl.inverse as inverse
from qpctl.activation import ramp
from qpctl.inverse import (
    continuous_pinv,
    continuous_pinv_projected,
    damped_pinv,
    projector,
)

MU = (1 + math.sqrt(5)) / 2  # Wedin's constant for the spectral norm
# The relative singular-value cutoff the module documents (RCOND), written here rather than
# imported, so that a wrong cutoff in the module cannot also move the reference.
CUTOFF = 1e-10
STEPS = 300  # samples along each path

seeds = st.integers(0, 2**32 - 1)
ks = st.integers(1, 4)
ns = st.integers(2, 4)


def pinv(A):
    # The reference uses the documented cutoff too (an independent copy, CUTOFF), so that
    # round-off singular values of a rank-deficient product (J2 P) are not inverted by numpy's
    # 1e-15 default.
    return np.linalg.pinv(A, rcond=CUTOFF)


def spectral(A) -> float:
    return float(np.linalg.norm(A, 2)) if A.size else 0.0


def masked(J, h):
    """The discontinuous inverse (H J)^+ H of (4.1)."""
    H = np.diag(h)
    return pinv(H @ J) @ H


def subsets(k):
    return itertools.chain.from_iterable(itertools.combinations(range(k), r) for r in range(k + 1))


def max_subset_pinv_norm(J) -> float:
    return max(spectral(pinv(J[list(P)])) if P else 0.0 for P in subsets(J.shape[0]))


def well_conditioned(rng, k, n, lo=1.0, hi=2.0):
    """k x n with singular values in [lo, hi] (k <= n)."""
    U, _ = np.linalg.qr(rng.normal(size=(k, k)))
    V, _ = np.linalg.qr(rng.normal(size=(n, k)))
    return U @ np.diag(rng.uniform(lo, hi, size=k)) @ V.T


def activation_path(rng, k, t):
    """k smooth activation paths in [0, 1], sampled at t (shape (len(t), k)).

    Half of the paths are (1 - cos theta)/2 of a random sinusoid theta, touching 0 and 1 at
    isolated instants; the others are half-cosine ramps of a random sinusoid, with plateaus at
    0 and 1 like the interval weights of (4.3), where the rank of H J changes.
    """
    cols = []
    for _ in range(k):
        amp, freq, phase = rng.uniform(0.3, 3.0), rng.uniform(0.5, 2.0), rng.uniform(0, 2 * np.pi)
        if rng.random() < 0.5:
            theta = rng.uniform(0, np.pi) + amp * np.sin(2 * np.pi * freq * t + phase)
            cols.append(0.5 * (1 - np.cos(theta)))
        else:
            x = rng.uniform(-0.5, 1.5) + amp * np.sin(2 * np.pi * freq * t + phase)
            cols.append(ramp(x, 0.0, 1.0))
    return np.column_stack(cols)


def path_ratios(Js, hs):
    """Steps of J^(+H) along a path: (||dX||, ||dh||_1, ||dh||_2, ||dJ||, M) per step."""
    X = [continuous_pinv(J, h) for J, h in zip(Js, hs)]
    Ms = [max_subset_pinv_norm(J) for J in Js]
    rows = []
    for i in range(len(X) - 1):
        dh = hs[i + 1] - hs[i]
        rows.append(
            (
                spectral(X[i + 1] - X[i]),
                float(np.abs(dh).sum()),
                float(np.linalg.norm(dh)),
                spectral(Js[i + 1] - Js[i]),
                max(Ms[i], Ms[i + 1]),
            )
        )
    return np.array(rows)


# ---- (4.4): binary activations, limits, (4.5) -------------------------------------------------


@settings(deadline=None, max_examples=80)
@given(seed=seeds, k=ks, n=ns)
def test_binary_activation_equals_masked_pinv(seed, k, n):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n))
    h = rng.integers(0, 2, size=k).astype(float)
    assert np.allclose(continuous_pinv(J, h), masked(J, h), atol=1e-10)


def test_binary_activation_costs_one_pinv(monkeypatch):
    calls = []
    real = inverse._pinv
    monkeypatch.setattr(inverse, "_pinv", lambda A: calls.append(A.shape) or real(A))
    J = np.random.default_rng(1).normal(size=(4, 3))
    continuous_pinv(J, [1.0, 0.0, 1.0, 0.0])
    assert calls == [(2, 3)]
    calls.clear()
    continuous_pinv(J, [0.0, 0.0, 0.0, 0.0])  # only the empty subset: nothing to invert
    assert calls == []
    continuous_pinv(J, [0.5, 1.0, 0.0, 0.25])  # 2 fractional rows: 4 subsets, all with row 1
    assert sorted(calls) == [(1, 3), (2, 3), (2, 3), (3, 3)]


@settings(deadline=None, max_examples=60)
@given(seed=seeds, k=ks, n=ns)
def test_all_ones_is_pinv_and_zero_is_zero(seed, k, n):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n))
    assert np.allclose(continuous_pinv(J, np.ones(k)), np.linalg.pinv(J), atol=1e-10)
    assert np.array_equal(continuous_pinv(J, np.zeros(k)), np.zeros((n, k)))
    assert np.array_equal(projector(J, np.zeros(k)), np.eye(n))


@settings(deadline=None, max_examples=60)
@given(seed=seeds, k=ks, n=ns)
def test_binary_projector_is_orthogonal_null_space_projector(seed, k, n):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n))
    h = rng.integers(0, 2, size=k).astype(float)
    P = projector(J, h)
    assert np.allclose(P, P.T, atol=1e-10) and np.allclose(P @ P, P, atol=1e-10)
    assert np.allclose(np.diag(h) @ J @ P, 0.0, atol=1e-10)


@settings(deadline=None, max_examples=60)
@given(seed=seeds, k=ks, n=ns)
def test_fractional_projector_is_symmetric_with_eigenvalues_in_unit_interval(seed, k, n):
    # J^(+H) J = sum_P w_P pinv(J_P) J_P is a convex combination of orthogonal projectors.
    rng = np.random.default_rng(seed)
    J, h = rng.normal(size=(k, n)), rng.uniform(0, 1, size=k)
    P = projector(J, h)
    assert np.allclose(P, P.T, atol=1e-12)
    eig = np.linalg.eigvalsh(0.5 * (P + P.T))
    assert np.all((eig >= -1e-12) & (eig <= 1 + 1e-12))


@settings(deadline=None, max_examples=60)
@given(seed=seeds, n=ns, h1=st.floats(0, 1), h2=st.floats(0, 1))
def test_explicit_45_equals_general_sum(seed, n, h1, h2):
    J = np.random.default_rng(seed).normal(size=(2, n))
    zero = np.zeros((1, n))
    eq45 = (
        h1 * (1 - h2) * np.linalg.pinv(np.vstack([J[:1], zero]))
        + (1 - h1) * h2 * np.linalg.pinv(np.vstack([zero, J[1:]]))
        + h1 * h2 * np.linalg.pinv(J)
    )
    assert np.allclose(continuous_pinv(J, [h1, h2]), eq45, atol=1e-10)


@settings(deadline=None, max_examples=60)
@given(seed=seeds, k=ks, n=ns)
def test_multilinear_in_each_activation(seed, k, n):
    # (4.4) is affine in each h_i with the others fixed: the midpoint is the mean.
    rng = np.random.default_rng(seed)
    J, h = rng.normal(size=(k, n)), rng.uniform(0, 1, size=k)
    i = rng.integers(k)
    lo, hi, mid = h.copy(), h.copy(), h.copy()
    lo[i], hi[i], mid[i] = 0.0, 1.0, 0.5
    both = 0.5 * (continuous_pinv(J, lo) + continuous_pinv(J, hi))
    assert np.allclose(continuous_pinv(J, mid), both, atol=1e-10)


# ---- (4.4): continuity along smooth activation paths -----------------------------------------


@settings(deadline=None, max_examples=30)
@given(seed=seeds, k=ks, n=ns)
def test_continuous_along_paths_with_fixed_J(seed, k, n):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n))  # any shape: with J fixed, every J_P keeps its rank
    hs = activation_path(rng, k, np.linspace(0, 1, STEPS))
    r = path_ratios([J] * STEPS, hs)
    dX, dh1, M = r[:, 0], r[:, 1], r[:, 4]
    assert np.all(dX <= 2 * M * dh1 + 1e-12)


@settings(deadline=None, max_examples=30)
@given(seed=seeds, k=ks, n=ns)
def test_continuous_along_paths_with_moving_J(seed, k, n):
    rng = np.random.default_rng(seed)
    k = min(k, n)  # full row rank, so no row subset changes rank as J moves
    t = np.linspace(0, 1, STEPS)
    J0 = well_conditioned(rng, k, n)
    J1 = rng.normal(size=(k, n))
    J1 *= 0.25 / spectral(J1)  # sigma_min(J_P(t)) >= 0.75 for every subset
    freq, phase = rng.uniform(0.5, 2), rng.uniform(0, 2 * np.pi)
    Js = [J0 + np.sin(2 * np.pi * freq * s + phase) * J1 for s in t]
    hs = activation_path(rng, k, t)
    r = path_ratios(Js, hs)
    dX, dh1, dJ, M = r[:, 0], r[:, 1], r[:, 3], r[:, 4]
    assert np.all(M <= 1 / 0.75 + 1e-9)
    assert np.all(dX <= 2 * M * dh1 + MU * M**2 * dJ + 1e-12)


def test_report_largest_jump_ratio():
    """Largest ||dJ^(+H)|| / ||dh||_2 along random paths (J fixed), against 2 sqrt(k) M."""
    worst = {True: 0.0, False: 0.0}  # keyed by "J well conditioned (k <= n)"
    worst_fraction = 0.0
    for seed, k, n in itertools.product(range(2), range(1, 5), range(2, 5)):
        rng = np.random.default_rng(1000 * seed + 10 * k + n)
        J = well_conditioned(rng, k, n) if k <= n else rng.normal(size=(k, n))
        r = path_ratios([J] * STEPS, activation_path(rng, k, np.linspace(0, 1, STEPS)))
        moving = r[:, 2] > 0
        ratio = float((r[moving, 0] / r[moving, 2]).max())
        bound = 2 * math.sqrt(k) * r[0, 4]
        worst[k <= n] = max(worst[k <= n], ratio)
        worst_fraction = max(worst_fraction, ratio / bound)
        assert ratio <= bound * (1 + 1e-9)
    print(
        "\n(4.4) along smooth paths, largest ||dJ^(+H)||_2 / ||dh||_2: "
        f"{worst[True]:.3f} (k <= n, singular values in [1, 2]), "
        f"{worst[False]:.3f} (k > n, Gaussian J); "
        f"at most {worst_fraction:.3f} of the bound 2 sqrt(k) max_P ||pinv(J_P)||_2"
    )


def test_masked_pinv_jumps_where_continuous_pinv_does_not():
    """Across the instant an interval weight leaves 0, (H J)^+ H jumps: its step stays O(1)
    while the activation step vanishes, so the ratio blows up as dt -> 0.

    With the relative cutoff RCOND the masked inverse actually switches rank where h_1 passes
    ~RCOND * h_2 rather than at 0, so dt stops at 1e-4 (h_1 ~ 2.5e-9) to stay above it."""
    J = np.array([[0.0, 1.3], [-0.8, 0.5]])  # a (4.2)-like 2 x 2 Jacobian
    bound = 2 * math.sqrt(2) * max_subset_pinv_norm(J)

    def h(t):
        return np.array([ramp(t, 0.0, 1.0), 0.4])  # feature 1 leaves its safe band at t = 0

    rows = []
    for dt in 10.0 ** -np.arange(1, 5):
        a, b = h(-dt / 2), h(dt / 2)
        dh = np.linalg.norm(b - a)
        rows.append(
            (
                dt,
                spectral(masked(J, b) - masked(J, a)) / dh,
                spectral(continuous_pinv(J, b) - continuous_pinv(J, a)) / dh,
            )
        )
    print(f"\n(H J)^+ H vs J^(+H) across an activation threshold (bound {bound:.3f}):")
    for dt, plain, cont in rows:
        print(f"  dt={dt:.0e}  plain ratio={plain:.3e}  continuous ratio={cont:.3f}")
    plain = np.array([r[1] for r in rows])
    cont = np.array([r[2] for r in rows])
    assert np.all(np.diff(plain) > 0) and plain[-1] > 1e6 * bound
    assert np.all(cont <= bound)
    # the jump itself: the masked inverse changes by O(1) for an infinitesimal activation
    assert spectral(masked(J, h(1e-4)) - masked(J, h(0.0))) > 0.1


# ---- (6.12)-(6.13): the inverse activated by a projector -------------------------------------


def orthonormal(rng, n, r):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q[:, :r]


@settings(deadline=None, max_examples=80)
@given(seed=seeds, n=ns, m=st.integers(1, 3), data=st.data())
def test_projected_equals_pinv_for_orthogonal_projectors(seed, n, m, data):
    rng = np.random.default_rng(seed)
    Q = orthonormal(rng, n, data.draw(st.integers(0, n)))
    P = Q @ Q.T
    J2 = rng.normal(size=(m, n))
    X = continuous_pinv_projected(J2, P)
    assert X.shape == (n, m)
    assert np.allclose(X, pinv(J2 @ P), atol=1e-9)
    assert np.allclose(X, P @ pinv(J2 @ P), atol=1e-9)  # the form printed in (6.12)


@settings(deadline=None, max_examples=60)
@given(seed=seeds, k=ks, n=ns, m=st.integers(1, 3))
def test_projected_with_binary_task_projector(seed, k, n, m):
    rng = np.random.default_rng(seed)
    J1, J2 = rng.normal(size=(k, n)), rng.normal(size=(m, n))
    h = rng.integers(0, 2, size=k).astype(float)
    P = projector(J1, h)
    # The reference is built from an exact null-space basis: P itself carries ~1e-16 round-off,
    # which pinv(J2 P) would invert (to ~1e15) when the null space is empty, since a matrix
    # whose singular values are all round-off passes any relative cutoff.
    _, sv, vt = np.linalg.svd(J1[h == 1], full_matrices=True)
    N = vt[int(np.sum(sv > CUTOFF * sv.max())) if sv.size else 0 :].T
    assert np.allclose(P, N @ N.T, atol=1e-10)
    expected = N @ pinv(J2 @ N) if N.size else np.zeros((n, m))
    assert np.allclose(continuous_pinv_projected(J2, P), expected, atol=1e-9)


@settings(deadline=None, max_examples=60)
@given(seed=seeds, n=ns, m=st.integers(1, 3))
def test_projected_diagonal_is_transposed_continuous_pinv(seed, n, m):
    # The definition ((J2^T)^(+P))^T, checked directly where P is diagonal.
    rng = np.random.default_rng(seed)
    J2, p = rng.normal(size=(m, n)), rng.uniform(0, 1, size=n)
    p[rng.random(n) < 0.3] = rng.integers(0, 2)
    X = continuous_pinv_projected(J2, np.diag(p))
    assert np.allclose(X, continuous_pinv(J2.T, p).T, atol=1e-10)


@settings(deadline=None, max_examples=40)
@given(seed=seeds, k=ks, n=ns, m=st.integers(1, 3))
def test_projected_ignores_the_skew_part(seed, k, n, m):
    rng = np.random.default_rng(seed)
    P = projector(rng.normal(size=(k, n)), rng.uniform(0, 1, size=k))
    J2 = rng.normal(size=(m, n))
    S = rng.normal(size=(n, n))
    X = continuous_pinv_projected(J2, 0.5 * (P + P.T))
    assert np.allclose(continuous_pinv_projected(J2, P), X, atol=1e-10)
    assert np.allclose(continuous_pinv_projected(J2, 0.5 * (P + P.T) + S - S.T), X, atol=1e-10)


def cayley(S):
    """Orthogonal matrix (I - S/2)^-1 (I + S/2) of a skew matrix S, smooth in S."""
    eye = np.eye(S.shape[0])
    return np.linalg.solve(eye - S / 2, eye + S / 2)


@settings(deadline=None, max_examples=30)
@given(seed=seeds, n=ns, extra=st.integers(0, 1), data=st.data())
def test_projected_continuous_along_smooth_paths(seed, n, extra, data):
    """P(t) = U(t) diag(p(t)) U(t)^T with a rotating eigenbasis and eigenvalues that leave and
    reach 0 and 1. The fractional eigenvalues are powers s, s^2, ... of one ramp s(t), so they
    never coincide (see the limitation tests below), plus optional fixed binary ones.

    Bound: X = sum_S w_S(p) pinv(J2 Q_S), Q_S = U_S U_S^T, so
    ||dX|| <= 2 M ||dp||_1 + mu M^2 ||J2|| max_S ||dQ_S|| with ||dQ_S|| <= 2 ||dU||; J2 has full
    column rank with singular values >= 1, so every J2 U_S keeps its rank and M <= 1.
    """
    rng = np.random.default_rng(seed)
    m = n + data.draw(st.integers(0, 1))
    J2 = well_conditioned(rng, n, m).T  # m x n, full column rank
    q = n - extra
    fixed = rng.integers(0, 2, size=extra).astype(float)
    t = np.linspace(0, 1, STEPS)
    x = rng.uniform(-0.5, 1.5) + rng.uniform(0.5, 1.5) * np.sin(
        2 * np.pi * rng.uniform(0.5, 2) * t + rng.uniform(0, 2 * np.pi)
    )
    s = ramp(x, 0.0, 1.0)
    ps = np.column_stack([s**e for e in range(1, q + 1)] + [np.full_like(s, f) for f in fixed])
    A = rng.normal(size=(n, n))
    Q0, S = orthonormal(rng, n, n), rng.uniform(0.5, 3) * (A - A.T)
    Us = [Q0 @ cayley(tau * S) for tau in t]
    Ps = [U @ np.diag(p) @ U.T for U, p in zip(Us, ps)]
    X = [continuous_pinv_projected(J2, P) for P in Ps]
    bound_J2 = MU * spectral(J2) * 2
    for i in range(STEPS - 1):
        dX = spectral(X[i + 1] - X[i])
        dp = float(np.abs(ps[i + 1] - ps[i]).sum())
        dU = spectral(Us[i + 1] - Us[i])
        assert dX <= 2 * dp + bound_J2 * dU + 1e-9


def test_projected_removes_the_jump_of_printed_612():
    """P (J2 P)^+ of (6.12) jumps when an eigenvalue of P leaves 0; J2^(P+) does not."""
    U = cayley(np.array([[0.0, 0.7], [-0.7, 0.0]]))
    J2 = np.array([[0.6, -1.1]])

    def P(t):
        return U @ np.diag([ramp(t, 0.0, 1.0), 0.0]) @ U.T

    a, b = P(0.0), P(1e-6)
    plain = spectral(b @ pinv(J2 @ b) - a @ pinv(J2 @ a))
    cont = spectral(continuous_pinv_projected(J2, b) - continuous_pinv_projected(J2, a))
    print(f"\n(6.12) step {plain:.3e} vs (6.13) step {cont:.3e} for ||dP|| = {spectral(b - a):.1e}")
    assert plain > 0.1 and cont < 1e-9


# ---- documented limitations of the eigenbasis construction -----------------------------------


def test_limitation_repeated_fractional_eigenvalue_is_a_discontinuity():
    # At P = p I the eigenbasis is arbitrary and the subset sum depends on it: approaching
    # 0.5 I along diag(1, -1) or along the swap matrix gives different limits.
    J2 = np.diag([1.0, 2.0])
    eps = 1e-9
    swap = np.array([[0.0, 1.0], [1.0, 0.0]])
    along_axes = continuous_pinv_projected(J2, 0.5 * np.eye(2) + eps * np.diag([1.0, -1.0]))
    along_diagonals = continuous_pinv_projected(J2, 0.5 * np.eye(2) + eps * swap)
    assert np.allclose(along_axes, np.diag([0.5, 0.25]), atol=1e-6)
    assert np.allclose(along_diagonals, np.diag([0.35, 0.325]), atol=1e-6)


def test_limitation_unbounded_where_J2_annihilates_a_fractional_eigenvector():
    # With J2 a single row (as J_{L_h} in (6.9)), the singleton term pinv(J2 u u^T) has norm
    # 1/|J2 u|: the continuous inverse does not remove this algorithmic singularity.
    J2 = np.array([[1.0, 2.0]])
    u = np.array([2.0, -1.0]) / math.sqrt(5)  # J2 u = 0
    norms = []
    for angle in [1e-1, 1e-2, 1e-3]:
        U = cayley(np.array([[0.0, angle], [-angle, 0.0]])) @ np.column_stack([u, [u[1], -u[0]]])
        norms.append(spectral(continuous_pinv_projected(J2, U @ np.diag([0.5, 0.2]) @ U.T)))
    assert norms[0] < norms[1] < norms[2] and norms[2] > 100
    # the damped inverse stays bounded by 1 / (2 damping)
    assert spectral(damped_pinv(J2 @ np.outer(u, u), 0.1)) <= 1 / 0.2


# ---- damped inverse and validation ------------------------------------------------------------


@settings(deadline=None, max_examples=60)
@given(seed=seeds, k=ks, n=ns, damping=st.floats(1e-3, 10))
def test_damped_pinv(seed, k, n, damping):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n))
    D = damped_pinv(J, damping)
    assert np.allclose(D, J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(k)), atol=1e-9)
    assert spectral(D) <= 1 / (2 * damping) * (1 + 1e-9)


def test_damped_pinv_tends_to_pinv():
    J = well_conditioned(np.random.default_rng(3), 2, 3)
    assert np.allclose(damped_pinv(J, 1e-6), np.linalg.pinv(J), atol=1e-9)


@pytest.mark.parametrize(
    "call",
    [
        lambda: continuous_pinv(np.ones((2, 3)), [0.5]),
        lambda: continuous_pinv(np.ones((2, 3)), [0.5, 1.5]),
        lambda: continuous_pinv(np.ones((2, 3)), [0.5, -0.1]),
        lambda: continuous_pinv(np.ones((2, 3)), [0.5, np.nan]),
        lambda: continuous_pinv(np.ones(3), [0.5]),
        lambda: continuous_pinv(np.array([[np.inf, 1.0]]), [0.5]),
        lambda: projector(np.ones((2, 3)), [[0.5, 0.5]]),
        lambda: continuous_pinv_projected(np.ones((1, 2)), np.eye(3)),
        lambda: continuous_pinv_projected(np.ones((1, 2)), np.full((2, 2), np.nan)),
        lambda: damped_pinv(np.ones((1, 2)), 0.0),
        lambda: damped_pinv(np.ones((1, 2)), np.nan),
    ],
)
def test_invalid_input_raises(call):
    with pytest.raises(ValueError):
        call()


# ---- scale: Jacobians far from unit scale, and the relative cutoff ---------------------------

SCALES = [1e-4, 1.0, 1e4]


@settings(deadline=None, max_examples=40)
@given(seed=seeds, k=ks, n=ns, scale=st.sampled_from([1e-4, 1e4]), parallel=st.booleans())
def test_far_from_unit_scale(seed, k, n, scale, parallel):
    """(4.4) is homogeneous of degree -1 in J, the projector (4.7) of degree 0, and at binary
    activations both are the Moore-Penrose objects of the masked Jacobian, whatever its scale.
    With ``parallel`` the last row is a multiple of the first, so H J is rank deficient and the
    cutoff must drop a round-off singular value at every scale."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n))
    if parallel and k > 1:
        J[-1] = -1.7 * J[0]
    sJ = scale * J
    h_bin = rng.integers(0, 2, size=k).astype(float)
    X = continuous_pinv(sJ, h_bin)
    ref = masked(sJ, h_bin)
    norm = max(spectral(ref), 1e-300)
    assert np.allclose(X, ref, rtol=0, atol=1e-9 * norm)
    # Penrose conditions of X for A = H (s J), which X equals at binary activations
    A = np.diag(h_bin) @ sJ
    assert np.allclose(A @ X @ A, A, rtol=0, atol=1e-9 * max(spectral(A), 1e-300))
    assert np.allclose(X @ A @ X, X, rtol=0, atol=1e-9 * norm)
    P = projector(sJ, h_bin)
    assert np.allclose(P @ P, P, atol=1e-9) and np.allclose(P, P.T, atol=1e-9)
    assert np.allclose(A @ P, 0.0, atol=1e-9 * max(spectral(A), 1e-300))
    # fractional activations: the scale factors out exactly as in pinv(c A) = pinv(A) / c
    h = rng.uniform(0, 1, size=k)
    X1 = continuous_pinv(J, h)
    assert np.allclose(continuous_pinv(sJ, h) * scale, X1, rtol=0, atol=1e-9 * max(spectral(X1), 1))
    assert np.allclose(projector(sJ, h), projector(J, h), atol=1e-9)
    J2 = rng.normal(size=(2, n))
    Pf = projector(J, h)
    Y1 = continuous_pinv_projected(J2, Pf)
    Ys = continuous_pinv_projected(scale * J2, Pf) * scale
    assert np.allclose(Ys, Y1, rtol=0, atol=1e-9 * max(spectral(Y1), 1))


def svd_matrix(rng, s):
    """Square matrix with singular values s and random singular vectors."""
    n = len(s)
    U, V = orthonormal(rng, n, n), orthonormal(rng, n, n)
    return U @ np.diag(s) @ V.T, U, V


@pytest.mark.parametrize("scale", SCALES)
def test_relative_cutoff_decides_rank_at_any_scale(scale):
    """A singular value 1e-7 below the largest is inverted and one 1e-11 below is not (the
    documented relative cutoff is 1e-10), at every scale. The second singular value sits far
    below the first so that the cutoff must be relative to the largest one, not any other."""
    rng = np.random.default_rng(7)
    s = scale * np.array([1.0, 1e-4, 1e-7, 1e-11])
    J, U, V = svd_matrix(rng, s)
    expected = V[:, :3] @ np.diag(1 / s[:3]) @ U[:, :3].T
    got = continuous_pinv(J, np.ones(4))
    assert np.allclose(got, expected, rtol=0, atol=1e-6 * spectral(expected))
    assert np.allclose(got, pinv(J), rtol=0, atol=1e-6 * spectral(expected))
    assert spectral(got) == pytest.approx(1 / s[2], rel=1e-6)
    # the same decision inside the activated inverse of (6.13), with P = I
    got = continuous_pinv_projected(J, np.eye(4))
    assert np.allclose(got, expected, rtol=0, atol=1e-6 * spectral(expected))


def test_singular_value_at_the_cutoff_counts_as_zero():
    # "singular values <= RCOND * sigma_max count as zero", equality included
    X = continuous_pinv(np.diag([1.0, CUTOFF]), [1.0, 1.0])
    assert np.array_equal(X, np.diag([1.0, 0.0]))
    X = continuous_pinv(np.diag([1.0, 2 * CUTOFF]), [1.0, 1.0])
    assert X[1, 1] == pytest.approx(1 / (2 * CUTOFF))


def test_subnormal_row_is_not_inverted_to_infinity():
    # A feature row of subnormal entries has no usable direction; inverting it would give inf.
    J = np.array([[0.0, 1e-313], [1.0, 0.5]])
    for h in ([1.0, 0.0], [0.5, 0.0], [1.0, 1.0]):
        X = continuous_pinv(J, h)
        assert np.all(np.isfinite(X))
        assert np.allclose(X[:, 0], 0.0)
    assert np.array_equal(projector(J[:1], [1.0]), np.eye(2))
    assert np.all(np.isfinite(continuous_pinv_projected(J[:1], np.diag([0.5, 0.3]))))


# ---- degenerate feature sets ------------------------------------------------------------------


def test_empty_feature_sets():
    # A varying feature set can be empty (no person, no doorpost in view): the inverses are
    # n x 0, the projector the identity, and the secondary task gets an n x 0 inverse too.
    n = 3
    empty = np.zeros((0, n))
    assert continuous_pinv(empty, []).shape == (n, 0)
    assert np.array_equal(projector(empty, []), np.eye(n))
    P = projector(np.random.default_rng(2).normal(size=(1, n)), [0.4])
    for Pi in (P, np.eye(n), np.zeros((n, n))):
        X = continuous_pinv_projected(empty, Pi)
        assert X.shape == (n, 0)
    assert damped_pinv(empty, 0.1).shape == (n, 0)


def test_tiny_activations_are_continuous_at_zero():
    # Products of activations near 1e-200 underflow to 0; the remaining subsets still count, so
    # the result is the limit at h_i = 0 (within 2 M ||dh||_1, here ~1e-200).
    rng = np.random.default_rng(5)
    J = rng.normal(size=(4, 3))
    for tiny in ([1e-200, 1e-200, 0.5, 0.3], [1e-200, 1e-180, 1e-170, 0.7]):
        at_zero = np.where(np.array(tiny) < 1e-100, 0.0, tiny)
        assert np.allclose(continuous_pinv(J, tiny), continuous_pinv(J, at_zero), atol=1e-12)
        assert np.allclose(projector(J, tiny), projector(J, at_zero), atol=1e-12)


@settings(deadline=None, max_examples=20)
@given(seed=seeds, k=ks, n=ns)
def test_float32_and_integer_input_are_evaluated_in_float64(seed, k, n):
    # Image features (OpenCV) come as float32: every function evaluates exactly the same values
    # in float64, so the result matches the float64 call and is float64.
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(k, n)).astype(np.float32)
    h = rng.uniform(0, 1, size=k).astype(np.float32)
    J2 = rng.normal(size=(2, n)).astype(np.float32)
    P = projector(rng.normal(size=(1, n)), [0.6]).astype(np.float32)
    J64, h64, J264, P64 = (np.asarray(a, dtype=np.float64) for a in (J, h, J2, P))
    Jint = rng.integers(-3, 4, size=(k, n))
    pairs = [
        (continuous_pinv(J, h), continuous_pinv(J64, h64)),
        (continuous_pinv(Jint, h64), continuous_pinv(Jint.astype(float), h64)),
        (projector(J, h), projector(J64, h64)),
        (continuous_pinv_projected(J2, P), continuous_pinv_projected(J264, P64)),
        (damped_pinv(J, 0.05), damped_pinv(J64, 0.05)),
        (damped_pinv(Jint, 0.05), damped_pinv(Jint.astype(float), 0.05)),
    ]
    for got, ref in pairs:
        assert got.dtype == np.float64
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-12)


# ---- (6.13): eigenvalue snapping and clipping -------------------------------------------------

SNAP = 1e-12  # the documented snapping distance (EIG_SNAP), written here, not imported


def count_pinv_calls(monkeypatch):
    calls = []
    real = inverse._pinv
    monkeypatch.setattr(inverse, "_pinv", lambda A: calls.append(A.shape) or real(A))
    return calls


def test_projected_snaps_round_off_eigenvalues(monkeypatch):
    """Eigenvalues within EIG_SNAP of 0 or 1 are set to 0 or 1: an orthogonal projector with
    round-off costs one pseudo-inverse, as the binary case of (4.4) does."""
    calls = count_pinv_calls(monkeypatch)
    rng = np.random.default_rng(11)
    Q = orthonormal(rng, 3, 3)
    J2 = rng.normal(size=(2, 3))
    P = Q @ np.diag([1.0 - 1e-13, 1e-13, 0.0]) @ Q.T
    X = continuous_pinv_projected(J2, P)
    assert len(calls) == 1
    assert np.allclose(X, Q[:, :1] @ np.linalg.pinv(J2 @ Q[:, :1]), atol=1e-10)
    calls.clear()
    P = projector(rng.normal(size=(2, 3)), [1.0, 0.0])  # eigenvalues 1, 1, 0 + round-off
    calls.clear()
    continuous_pinv_projected(J2, P)
    assert len(calls) == 1
    calls.clear()
    # at exactly the snapping distance: p = (SNAP, 1 - SNAP, 0.5) -> (0, 1, 0.5): two subsets
    continuous_pinv_projected(J2, np.diag([SNAP, 1.0 - SNAP, 0.5]))
    assert sorted(calls) == [(2, 1), (2, 2)]
    calls.clear()
    # just outside it all three are fractional: 2^3 subsets, the empty one not inverted
    continuous_pinv_projected(J2, np.diag([2 * SNAP, 1.0 - 2 * SNAP, 0.5]))
    assert len(calls) == 7


def test_projected_clips_eigenvalues_to_unit_interval():
    J2 = np.array([[1.0, 2.0, 0.5], [0.0, 1.0, -1.0]])
    Q = orthonormal(np.random.default_rng(4), 3, 3)
    inside = continuous_pinv_projected(J2, Q @ np.diag([1.0, 0.3, 0.0]) @ Q.T)
    outside = continuous_pinv_projected(J2, Q @ np.diag([1.7, 0.3, -0.4]) @ Q.T)
    assert np.allclose(outside, inside, atol=1e-12)
    assert np.allclose(continuous_pinv_projected(J2, 2 * np.eye(3)), pinv(J2), atol=1e-12)
    assert np.array_equal(continuous_pinv_projected(J2, -np.eye(3)), np.zeros((3, 2)))


# ---- error messages name the offending argument ----------------------------------------------


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: continuous_pinv(np.ones(3), [0.5]), r"J must be a 2-D matrix, got shape \(3,\)"),
        (lambda: continuous_pinv(np.ones((2, 2, 2)), [0.5, 0.5]), r"J must be a 2-D matrix"),
        (lambda: continuous_pinv([[np.inf, 1.0]], [0.5]), r"J must be finite"),
        (
            lambda: continuous_pinv(np.ones((2, 3)), [0.5]),
            r"h must have shape \(2,\) to match J \(2, 3\), got \(1,\)",
        ),
        (
            lambda: continuous_pinv(np.ones((2, 3)), [0.5, 1.5]),
            r"activations h must lie in \[0, 1\]",
        ),
        (lambda: projector(np.ones(3), [0.5]), r"J must be a 2-D matrix"),
        (lambda: projector([[1.0, np.nan]], [0.5]), r"J must be finite"),
        (
            lambda: projector(np.ones((1, 2)), [0.5, 0.5]),
            r"h must have shape \(1,\) to match J \(1, 2\), got \(2,\)",
        ),
        (lambda: continuous_pinv_projected(np.ones(2), np.eye(2)), r"J2 must be a 2-D matrix"),
        (lambda: continuous_pinv_projected([[np.nan, 1.0]], np.eye(2)), r"J2 must be finite"),
        (lambda: continuous_pinv_projected(np.ones((1, 2)), np.ones(2)), r"P must be a 2-D matrix"),
        (
            lambda: continuous_pinv_projected(np.ones((1, 2)), np.full((2, 2), np.inf)),
            r"P must be finite",
        ),
        (
            lambda: continuous_pinv_projected(np.ones((1, 2)), np.eye(3)),
            r"P must have shape \(2, 2\) to match J2 \(1, 2\), got \(3, 3\)",
        ),
        (lambda: damped_pinv(np.ones(2), 0.1), r"J must be a 2-D matrix"),
        (lambda: damped_pinv([[np.inf, 0.0]], 0.1), r"J must be finite"),
        (
            lambda: damped_pinv(np.ones((1, 2)), 0.0),
            r"damping must be positive and finite, got 0\.0",
        ),
        (lambda: damped_pinv(np.ones((1, 2)), -0.5), r"damping must be positive .*, got -0\.5"),
        (lambda: damped_pinv(np.ones((1, 2)), np.inf), r"damping must be positive .*, got inf"),
    ],
)
def test_invalid_input_is_reported_by_name(call, message):
    with pytest.raises(ValueError, match=message):
        call()
