"""Continuous inverses for varying-feature-set tasks: (4.4)-(4.7), (6.11)-(6.13).

The Moore-Penrose inverse jumps when the rank of its argument changes, so ``pinv(H J) H`` is
discontinuous when a weight in ``H`` leaves 0. The continuous pseudo-inverse of Mansard,
Remazeilles and Chaumette [MRC09] blends the pseudo-inverses of every row subset with the
multilinear weights of the activations instead; it equals ``pinv(H J) H`` whenever the
activations are binary, and is Lipschitz in them in between.

References
----------
[MRC09] N. Mansard, A. Remazeilles, F. Chaumette, "Continuity of varying-feature-set control
laws", IEEE Trans. Automatic Control 54(11):2493-2505, 2009.
[MC07] N. Mansard, F. Chaumette, "Task sequencing for high-level sensor-based control",
IEEE Trans. Robotics 23(1):60-72, 2007.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

__all__ = [
    "RCOND",
    "EIG_SNAP",
    "continuous_pinv",
    "projector",
    "continuous_pinv_projected",
    "damped_pinv",
]

RCOND = 1e-10
ATOL = 1e-12  # singular values below this are zero whatever the largest one (Jacobians are O(1))
"""Relative singular-value cutoff of every pseudo-inverse here: singular values
``<= RCOND * sigma_max`` count as zero. numpy's default (1e-15) sits at round-off level, where a
matrix singular in exact arithmetic (two parallel feature rows, say) gets its rank decided by
rounding noise and a 1e-16 singular value inverted to 1e16; 1e-10 lets the geometry decide, and
no Jacobian with a condition number beyond 1e10 is usable in a controller anyway. Fixing it here
also keeps rank decisions independent of numpy's default, which differs between APIs."""

EIG_SNAP = 1e-12
"""Eigenvalues of the activating matrix within this distance of 0 or 1 are set to 0 or 1 in
:func:`continuous_pinv_projected`. An orthogonal projector's eigenvalues come out of ``eigh``
some 1e-16 off; without snapping they would add ~2^n round-off-weighted terms, costing time
and hiding the binary case. The change in the result is at most ``n * EIG_SNAP`` times the
largest pseudo-inverse norm."""


def _pinv(A: Array) -> Array:
    # SVD with our fixed cutoffs, so that rank decisions do not depend on numpy's defaults; the
    # absolute one keeps a subnormal entry (a row like [0, 1e-313]) from inverting to infinity.
    rows, cols = A.shape
    if A.size == 0:
        return np.zeros((cols, rows))
    u, s, vt = np.linalg.svd(A, full_matrices=False)
    keep = s > max(RCOND * s[0], ATOL)
    return (vt[keep].T / s[keep]) @ u[:, keep].T


def _matrix(name: str, M: ArrayLike) -> Array:
    A = np.asarray(M, dtype=float)
    if A.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name} must be finite")
    return A


def subsets(weights: Array) -> Iterator[tuple[float, Array]]:
    """Yield (weight, chosen) over subsets of the indices of ``weights`` (activations in [0, 1]),
    with weight = prod_{chosen} w_i * prod_{not chosen} (1 - w_i), skipping weight-0 subsets.

    Indices at exactly 1 are always chosen and indices at exactly 0 never, which is the same as
    skipping their zero-weight subsets without enumerating them: binary activations yield one
    subset, and the cost is 2^m for m fractional activations.
    """
    always = np.flatnonzero(weights == 1.0)
    frac = np.flatnonzero((weights > 0.0) & (weights < 1.0))
    w = weights[frac]
    for mask in range(1 << frac.size):
        pick = np.array([(mask >> i) & 1 == 1 for i in range(frac.size)], dtype=bool)
        weight = float(np.prod(w[pick]) * np.prod(1.0 - w[~pick]))
        if weight == 0.0:  # underflow of a product of tiny activations
            continue
        yield weight, np.sort(np.concatenate([always, frac[pick]]))


def continuous_pinv(J: ArrayLike, h: ArrayLike) -> Array:
    """Continuous pseudo-inverse J^(+H) of (4.4), for any number of rows.

    ``J^(+H) = sum_{P subset of {0..k-1}} (prod_{i in P} h_i)(prod_{i not in P} (1 - h_i))
    pinv(H_P J)``, with ``H_P`` the 0/1 diagonal selecting the rows in P. For k = 2 this is
    (4.5) and (6.11) (the empty subset contributes ``pinv(0) = 0``).

    Properties: equal to ``pinv(H J) H`` when every ``h_i`` is 0 or 1 (so ``pinv(J)`` at
    all-ones and 0 at all-zeros); multilinear, hence smooth, in ``h``; with ``M`` the largest
    ``||pinv(H_P J)||_2`` over subsets, ``||dJ^(+H)/dh_i||_2 <= 2 M``, so
    ``||J^(+H)(h') - J^(+H)(h)||_2 <= 2 M ||h' - h||_1 <= 2 sqrt(k) M ||h' - h||_2``.

    Parameters
    ----------
    J : array_like, shape (k, n)
        Task Jacobian, one row per feature.
    h : array_like, shape (k,)
        Activations in [0, 1], one per row.

    Returns
    -------
    ndarray, shape (n, k)

    Raises
    ------
    ValueError
        If ``J`` is not a finite 2-D matrix, ``h`` is not a length-k vector, or some ``h_i`` is
        outside [0, 1] (the weights are only a partition of unity there).

    Notes
    -----
    Cost: one pseudo-inverse per subset of the fractional activations, 2^m for m of them. Row
    pseudo-inverses use the fixed cutoff :data:`RCOND`.
    """
    J = _matrix("J", J)
    k, n = J.shape
    h = np.asarray(h, dtype=float)
    if h.shape != (k,):
        raise ValueError(f"h must have shape ({k},) to match J {J.shape}, got {h.shape}")
    if not np.all((h >= 0.0) & (h <= 1.0)):  # also rejects NaN
        raise ValueError("activations h must lie in [0, 1]")
    out = np.zeros((n, k))
    for weight, rows in subsets(h):
        if rows.size:
            # pinv(H_P J) is pinv(J[P]) spread into the columns P, zero elsewhere.
            out[:, rows] += weight * _pinv(J[rows])
    return out


def projector(J: ArrayLike, h: ArrayLike) -> Array:
    """Null-space operator P = I_n - J^(+H) J of (4.7) and (6.12) [MC07].

    Identity when all activations are 0 (the user keeps full control) and the orthogonal
    projector onto the null space of ``H J`` when they are binary. In between it is the convex
    combination ``sum_P w_P (I - pinv(J_P) J_P)`` of those binary projectors (because
    ``pinv(H_P J) J = pinv(H_P J) H_P J``): symmetric, with eigenvalues in [0, 1], but not
    idempotent.

    Parameters
    ----------
    J : array_like, shape (k, n)
    h : array_like, shape (k,)
        Activations in [0, 1].

    Returns
    -------
    ndarray, shape (n, n)
    """
    J = _matrix("J", J)
    return np.eye(J.shape[1]) - continuous_pinv(J, h) @ J


def continuous_pinv_projected(J2: ArrayLike, P: ArrayLike) -> Array:
    """Continuous inverse J2^(P+) = ((J2^T)^(+P))^T of (6.12)-(6.13), activated by a matrix P.

    It replaces ``P (J2 P)^+`` of (6.12), which jumps when the rank of ``J2 P`` changes. With
    ``P_sym = (P + P^T)/2 = U diag(p) U^T`` (eigenvalues clipped to [0, 1], and snapped to 0 or 1
    within :data:`EIG_SNAP`), the activation is diagonal in the eigenbasis and (4.4) applies
    there:

        J2^(P+) = sum_S (prod_{i in S} p_i)(prod_{j not in S} (1 - p_j)) pinv(J2 U H_S U^T),

    computed as ``U_S pinv(J2 U_S)`` with ``U_S`` the eigenvectors in S. For an orthogonal
    projector P (binary eigenvalues) this is the single term ``pinv(J2 P) = P pinv(J2 P)``, the
    expression of (6.12).

    Parameters
    ----------
    J2 : array_like, shape (m, n)
        Secondary-task Jacobian.
    P : array_like, shape (n, n)
        Activating matrix, typically :func:`projector` of the primary task.

    Returns
    -------
    ndarray, shape (n, m)

    Raises
    ------
    ValueError
        On non-finite input or mismatched shapes.

    Notes
    -----
    Only the symmetric part of P is used. [MRC09] define the activated inverse for a symmetric
    activation: it needs real weights in [0, 1] and an orthonormal basis in which to select
    subspaces, which a non-symmetric matrix (complex or non-orthogonal eigenvectors) does not
    provide. For the intended argument, :func:`projector`, nothing is lost: that matrix is
    symmetric with eigenvalues in [0, 1] at every activation, so symmetrising and clipping only
    remove round-off there.

    The singular-value cutoff :data:`RCOND` is relative, so a product ``J2 U_S`` whose singular
    values are all tiny is still inverted; snapping the eigenvalues of P is what keeps the
    round-off directions of an orthogonal projector from being inverted (``pinv(J2 P)`` of
    (6.12) computed naively can reach ~1e15 when the null space is empty).

    Continuity in P holds wherever the fractional eigenvalues of ``P_sym`` are distinct (then
    ``U`` is unique up to signs and order, which the sum does not see). Where a fractional
    eigenvalue is repeated, its eigenbasis is arbitrary and the sum depends on it unless J2 is
    isotropic on that eigenspace: the operator is then discontinuous as a function of P
    (approaching ``p I`` from different directions gives different limits), and it varies
    steeply near such points. Generic one-parameter paths avoid them (symmetric-matrix eigenvalue
    crossings have codimension 2) but may pass close. And, as with (6.12) itself, the result is
    unbounded where J2 annihilates an eigenvector with a weighted fractional eigenvalue (the
    term ``pinv(J2 u u^T)`` has norm ``1 / |J2 u|``); for a single-row J2 that happens on a
    codimension-1 set, so a trajectory can cross it. The continuous inverse removes the
    activation discontinuities only, not this algorithmic singularity; :func:`damped_pinv`
    bounds it.
    """
    J2 = _matrix("J2", J2)
    P = _matrix("P", P)
    n = J2.shape[1]
    if P.shape != (n, n):
        raise ValueError(f"P must have shape ({n}, {n}) to match J2 {J2.shape}, got {P.shape}")
    p, U = np.linalg.eigh(0.5 * (P + P.T))
    p = np.clip(p, 0.0, 1.0)
    p[p <= EIG_SNAP] = 0.0
    p[p >= 1.0 - EIG_SNAP] = 1.0
    out = np.zeros((n, J2.shape[0]))
    for weight, cols in subsets(p):
        if cols.size:
            U_S = U[:, cols]
            out += weight * (U_S @ _pinv(J2 @ U_S))
    return out


def damped_pinv(J: ArrayLike, damping: float) -> Array:
    """Damped least-squares inverse J^T (J J^T + damping^2 I)^-1.

    A bounded alternative to the pseudo-inverse: its singular values are
    ``sigma / (sigma^2 + damping^2) <= 1 / (2 damping)`` whatever the rank of J, at the price of
    a tracking error that grows as sigma falls towards ``damping``.

    Parameters
    ----------
    J : array_like, shape (k, n)
    damping : float
        Damping factor, ``> 0``.

    Returns
    -------
    ndarray, shape (n, k)

    Raises
    ------
    ValueError
        If ``J`` is not a finite 2-D matrix or ``damping`` is not a positive finite number.
    """
    J = _matrix("J", J)
    lam = float(damping)
    if not (np.isfinite(lam) and lam > 0.0):
        raise ValueError(f"damping must be positive and finite, got {damping!r}")
    A = J @ J.T + lam**2 * np.eye(J.shape[0])
    # A is symmetric, so J^T A^-1 = (A^-1 J)^T; solving beats forming the inverse.
    return np.linalg.solve(A, J).T
