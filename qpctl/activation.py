"""Smooth activation and assistance factors: (4.3), (4.15), (4.16), (6.14), (6.15), (7.8), (7.9).

Every factor is built from one half-cosine ramp (:func:`ramp`), so each is continuous, lies in
[0, 1], and is Lipschitz with constant ``pi / (2 * width)`` for its narrowest ramp. Three of the
printed formulas, (6.14), (6.15) and (7.8), leave [0, 1] or jump as typeset; the plain names
implement the corrected forms and the ``*_printed`` variants reproduce the typeset ones, only so
that tests can show the difference. Never use the printed variants in a controller.

All functions accept a scalar or an array for the feature argument and return a ``float`` for a
scalar and an array of the same shape for an array. Shape parameters (limits, gains) are scalars.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

__all__ = [
    "ramp",
    "interval_activation",
    "intention_confidence",
    "assistance_level",
    "group_distance_activation",
    "group_distance_activation_printed",
    "group_bearing_activation",
    "group_bearing_activation_printed",
    "danger_activation",
    "danger_activation_printed",
    "translational_assistance",
]


def _as_output(y: Array) -> float | Array:
    # A 0-d result goes back as a plain float so scalar callers never see numpy scalars.
    return float(y) if np.ndim(y) == 0 else y


def _finite(**params: float) -> dict[str, float]:
    out = {}
    for name, value in params.items():
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {value!r}")
        out[name] = v
    return out


def ramp(x: ArrayLike, x0: float, x1: float) -> float | Array:
    """Half-cosine ramp from 0 at ``x0`` to 1 at ``x1``, the building block of (4.3).

    ``(1 - cos(pi (x - x0) / (x1 - x0))) / 2`` between the two points, 0 at and beyond ``x0``
    (on the side away from ``x1``), 1 at and beyond ``x1``. ``x0 > x1`` gives a descending ramp
    in ``x``. The slope is at most ``pi / (2 |x1 - x0|)`` and vanishes at both ends, so the ramp
    joins the constant pieces with a continuous first derivative.

    Parameters
    ----------
    x : array_like
        Where to evaluate.
    x0, x1 : float
        The points where the ramp is 0 and 1; must differ.

    Returns
    -------
    float or ndarray
        Values in [0, 1]; exactly 0 and 1 on the constant pieces.

    Raises
    ------
    ValueError
        If ``x0 == x1`` or either is not finite.
    """
    p = _finite(x0=x0, x1=x1)
    if p["x0"] == p["x1"]:
        raise ValueError("ramp needs x0 != x1")
    if isinstance(x, float):  # a controller's feature, one value a tick: math costs less than numpy
        t = min(max((x - p["x0"]) / (p["x1"] - p["x0"]), 0.0), 1.0)  # (NaN stays NaN, as np.clip keeps it)
        return math.sin(0.5 * math.pi * t) ** 2
    # Clipping the normalised coordinate first makes the constant pieces exact: sin(0) = 0 and
    # sin(pi/2) = 1 in IEEE arithmetic.
    t = np.clip((np.asarray(x, dtype=float) - p["x0"]) / (p["x1"] - p["x0"]), 0.0, 1.0)
    # (1 - cos(pi t)) / 2 == sin(pi t / 2)^2; the sine form keeps full relative precision as an
    # activation leaves 0, where 1 - cos would round values below ~1e-17 to exactly 0.
    return _as_output(np.sin(0.5 * np.pi * t) ** 2)


def interval_activation(
    x: ArrayLike, lower: float, lower_safe: float, upper_safe: float, upper: float
) -> float | Array:
    """Interval weight h(x) of (4.3): 0 in the safe interval, 1 at and past the hard limits.

    ``h = 0`` on ``(lower_safe, upper_safe)``, a half-cosine ramp up to 1 on
    ``[lower, lower_safe]`` and on ``[upper_safe, upper]``, and 1 outside ``[lower, upper]``.
    This is (4.3) as printed (with ``x_f^- = lower``, ``x_f^{s-} = lower_safe`` etc.); the
    thesis's formula needs no correction.

    Parameters
    ----------
    x : array_like
        Feature value(s), e.g. the vanishing-point abscissa ``x_f``.
    lower, lower_safe, upper_safe, upper : float
        Limits with ``lower < lower_safe <= upper_safe < upper``.

    Returns
    -------
    float or ndarray
        Weight in [0, 1]; Lipschitz with constant
        ``pi / (2 min(lower_safe - lower, upper - upper_safe))``.

    Raises
    ------
    ValueError
        If the limits are not ordered as above.
    """
    p = _finite(lower=lower, lower_safe=lower_safe, upper_safe=upper_safe, upper=upper)
    if not p["lower"] < p["lower_safe"] <= p["upper_safe"] < p["upper"]:
        raise ValueError(
            "interval_activation needs lower < lower_safe <= upper_safe < upper, got "
            f"{lower}, {lower_safe}, {upper_safe}, {upper}"
        )
    below, above = ramp(x, p["lower_safe"], p["lower"]), ramp(x, p["upper_safe"], p["upper"])
    if isinstance(below, float):
        return max(below, above)  # (a NaN x makes both NaN)
    below, above = np.asarray(below), np.asarray(above)
    # The two ramps have disjoint supports (they only meet at 0 when lower_safe == upper_safe),
    # so the maximum is their sum; maximum keeps the [0, 1] bound obvious.
    return _as_output(np.maximum(below, above))


def intention_confidence(r: ArrayLike, r_s: float, r_u: float) -> float | Array:
    """Confidence in the user's intention alpha_I of (4.15).

    0 for ``r > r_s``, 1 for ``r < r_u``, and ``(1 - cos(pi (r - r_s) / (r_u - r_s))) / 2`` in
    between. The thesis prints the middle interval as "r_u >= r >= r_s", which is empty since
    ``r_u < r_s``; it must read ``r_u <= r <= r_s``, which is what is implemented (the formula
    itself is right and matches the two outer pieces).

    Parameters
    ----------
    r : array_like
        Distance(s) to the doorpost.
    r_s : float
        Distance beyond which the confidence is 0.
    r_u : float
        Distance below which the confidence is 1; ``r_u < r_s``.

    Returns
    -------
    float or ndarray
        alpha_I in [0, 1], non-increasing in ``r``.

    Raises
    ------
    ValueError
        If ``r_u >= r_s``.
    """
    p = _finite(r_s=r_s, r_u=r_u)
    if not p["r_u"] < p["r_s"]:
        raise ValueError(f"intention_confidence needs r_u < r_s, got r_u={r_u}, r_s={r_s}")
    return ramp(r, p["r_s"], p["r_u"])


def assistance_level(error: ArrayLike, g: float) -> float | Array:
    """Required assistance alpha_L = 1 - exp(-g |error|) of (4.16), first branch.

    The second branch of (4.16), holding ``alpha_L`` at its value reached when ``r`` first
    drops to ``m``, needs memory of the past; it is state and belongs to the caller, which
    should latch this function's output at ``r = m`` and reuse it while ``r <= m``. (The printed
    exponent ``e^{(-g|phi_d - phi_d^*)}`` has an unbalanced parenthesis; the meaning is
    ``exp(-g |phi_d - phi_d^*|)``.)

    Parameters
    ----------
    error : array_like
        Feature error(s), ``phi_d - phi_d^*``.
    g : float
        Normalising gain, ``g >= 0``.

    Returns
    -------
    float or ndarray
        alpha_L in [0, 1), 0 at zero error, Lipschitz in ``error`` with constant ``g``.

    Raises
    ------
    ValueError
        If ``g < 0``.
    """
    p = _finite(g=g)
    if p["g"] < 0:
        raise ValueError(f"assistance_level needs g >= 0, got {g}")
    # -expm1(-u) = 1 - exp(-u) without cancellation for small errors.
    return _as_output(-np.expm1(-p["g"] * np.abs(np.asarray(error, dtype=float))))


def _group_distance_params(z_star: float, z_min: float, z_max: float) -> dict[str, float]:
    p = _finite(z_star=z_star, z_min=z_min, z_max=z_max)
    if not (p["z_min"] > 0 and p["z_star"] < p["z_min"] / 3 and 2 * p["z_min"] / 3 < p["z_max"]):
        raise ValueError(
            "group_distance_activation needs z_min > 0, z_star < z_min/3 and 2 z_min/3 < z_max, "
            f"got z_star={z_star}, z_min={z_min}, z_max={z_max}"
        )
    return p


def group_distance_activation(
    z: ArrayLike, z_star: float, z_min: float, z_max: float
) -> float | Array:
    """Distance-to-group weight h_{Z_h} of (6.14), corrected.

    0 below ``z_star``; half-cosine ramp 0 -> 1 on ``[z_star, z_min/3]``; 1 on
    ``[z_min/3, 2 z_min/3]``; half-cosine ramp 1 -> 0 on ``[2 z_min/3, z_max]``; 0 above
    ``z_max``. This is the shape of the thesis's Figure 6.4.

    As printed, (6.14) uses ``0.5 +/- cos(pi/2 ...)``: the falling branch starts at 1.5 at
    ``2 z_min/3`` and ends at 0.5 at ``z_max`` (so it exceeds 1 and jumps at both ends), and the
    rising branch starts at -0.5 at ``z_star``. The intended terms are ``0.5 +/- 0.5 cos(pi ...)``,
    which is what is implemented; see :func:`group_distance_activation_printed`.

    Parameters
    ----------
    z : array_like
        Feature(s) Z_h.
    z_star : float
        Desired value Z_h^*.
    z_min, z_max : float
        Interval parameters; the thesis sets ``z_min = z_max - z_star``, which satisfies the
        ordering below only when ``z_star < z_max / 4``.

    Returns
    -------
    float or ndarray
        Weight in [0, 1]; Lipschitz with constant
        ``pi / (2 min(z_min/3 - z_star, z_max - 2 z_min/3))``.

    Raises
    ------
    ValueError
        Unless ``z_min > 0``, ``z_star < z_min/3`` and ``2 z_min/3 < z_max``.
    """
    p = _group_distance_params(z_star, z_min, z_max)
    rise = np.asarray(ramp(z, p["z_star"], p["z_min"] / 3))
    fall = np.asarray(ramp(z, p["z_max"], 2 * p["z_min"] / 3))
    # Where one ramp moves the other is exactly 1, so the product is the piecewise definition.
    return _as_output(rise * fall)


def group_distance_activation_printed(
    z: ArrayLike, z_star: float, z_min: float, z_max: float
) -> float | Array:
    """h_{Z_h} of (6.14) exactly as printed, for comparison only; leaves [0, 1].

    Cases in the printed order (first match wins): ``0.5 + cos(pi/2 (z - 2z_min/3) /
    (z_max - 2z_min/3))`` on ``[2z_min/3, z_max]``; 1 on ``(z_min/3, 2z_min/3)``;
    ``0.5 - cos(pi/2 (z - z_star) / (z_min/3 - z_star))`` on ``[z_star, z_min/3]``; else 0.
    Values range over [-0.5, 1.5]. Use :func:`group_distance_activation`.
    """
    p = _group_distance_params(z_star, z_min, z_max)
    z = np.asarray(z, dtype=float)
    a, b = p["z_min"] / 3, 2 * p["z_min"] / 3
    falling = 0.5 + np.cos(0.5 * np.pi * (z - b) / (p["z_max"] - b))
    rising = 0.5 - np.cos(0.5 * np.pi * (z - p["z_star"]) / (a - p["z_star"]))
    out = np.select(
        [(b <= z) & (z <= p["z_max"]), (a < z) & (z < b), (p["z_star"] <= z) & (z <= a)],
        [falling, np.ones_like(z), rising],
        default=0.0,
    )
    return _as_output(out)


def _bearing_params(x_min: float, x_max: float) -> dict[str, float]:
    p = _finite(x_min=x_min, x_max=x_max)
    if not 0 <= p["x_min"] < p["x_max"]:
        raise ValueError(
            f"group_bearing_activation needs 0 <= x_min < x_max, got x_min={x_min}, x_max={x_max}"
        )
    return p


def group_bearing_activation(x: ArrayLike, x_min: float, x_max: float) -> float | Array:
    """Bearing-to-group weight h_{X_h} of (6.15), corrected.

    0 on ``(-x_min, x_min)``, half-cosine ramp to 1 on ``[x_min, x_max]`` and, mirrored, on
    ``[-x_max, -x_min]``, 1 for ``|x| >= x_max``; i.e. ``ramp(|x|, x_min, x_max)``, an even
    function as in Figure 6.5.

    As printed, both ramp branches read ``0.5 - cos(pi/2 (x - x_min) / (x_max - x_min))``: the
    positive branch runs from -0.5 to 0.5 (negative, and jumping to 1 at ``x_max``), and the
    negative branch uses the same argument instead of ``|x|``, so it is not the mirror image and
    takes arbitrary values in [-0.5, 1.5]. See :func:`group_bearing_activation_printed`.

    Parameters
    ----------
    x : array_like
        Feature(s) X_h.
    x_min, x_max : float
        ``0 <= x_min < x_max``. The thesis makes them dynamic, ``x_min = k1 |e2|`` and
        ``x_max = k2 x_min``; it is the caller's job to keep ``x_max > x_min`` (its footnote
        ``k2 = 4/3 k1`` gives ``k2 < 1``, hence ``x_max < x_min``, for a field of view under 90
        degrees).

    Returns
    -------
    float or ndarray
        Weight in [0, 1]; Lipschitz with constant ``pi / (2 (x_max - x_min))``.

    Raises
    ------
    ValueError
        Unless ``0 <= x_min < x_max``.
    """
    p = _bearing_params(x_min, x_max)
    return ramp(np.abs(np.asarray(x, dtype=float)), p["x_min"], p["x_max"])


def group_bearing_activation_printed(x: ArrayLike, x_min: float, x_max: float) -> float | Array:
    """h_{X_h} of (6.15) exactly as printed, for comparison only; leaves [0, 1].

    Cases in the printed order: ``0.5 - cos(pi/2 (x - x_min)/(x_max - x_min))`` on
    ``[x_min, x_max]``; 0 on ``(-x_min, x_min)``; the same expression (not mirrored) on
    ``[-x_max, -x_min]``; else 1. Use :func:`group_bearing_activation`.
    """
    p = _bearing_params(x_min, x_max)
    x = np.asarray(x, dtype=float)
    lo, hi = p["x_min"], p["x_max"]
    branch = 0.5 - np.cos(0.5 * np.pi * (x - lo) / (hi - lo))
    out = np.select(
        [(lo <= x) & (x <= hi), (-lo < x) & (x < lo), (-hi <= x) & (x <= -lo)],
        [branch, np.zeros_like(x), branch],
        default=1.0,
    )
    return _as_output(out)


def _danger_params(d_min: float, d_max: float) -> dict[str, float]:
    p = _finite(d_min=d_min, d_max=d_max)
    if not p["d_min"] < p["d_max"]:
        raise ValueError(f"danger_activation needs d_min < d_max, got d_min={d_min}, d_max={d_max}")
    return p


def danger_activation(d: ArrayLike, d_min: float, d_max: float) -> float | Array:
    """Rotational assistance alpha_omega of (7.8), corrected.

    1 for ``d < d_min``, 0 for ``d > d_max``, ``(1 + cos(pi (d - d_min)/(d_max - d_min))) / 2``
    in between.

    As printed, the middle branch is ``1 + cos(pi/2 (d - d_min)/(d_max - d_min))``: it equals 2
    at ``d_min`` (outside the stated range ``alpha_omega in [0, 1]``) and 1 at ``d_max``, where
    the function then jumps to 0. The half-cosine used here is continuous, in [0, 1], and meets
    both ends with zero slope. (The thesis also writes the interval as ``[d_max, d_min]``.)

    Parameters
    ----------
    d : array_like
        Distance(s) to the closest danger, d_A.
    d_min, d_max : float
        Full assistance below ``d_min``, none above ``d_max``; ``d_min < d_max``.

    Returns
    -------
    float or ndarray
        alpha_omega in [0, 1], non-increasing in ``d``; Lipschitz with constant
        ``pi / (2 (d_max - d_min))``.

    Raises
    ------
    ValueError
        Unless ``d_min < d_max``.
    """
    p = _danger_params(d_min, d_max)
    # A descending ramp from 0 at d_max to 1 at d_min is exactly (1 + cos(pi t)) / 2.
    return ramp(d, p["d_max"], p["d_min"])


def danger_activation_printed(d: ArrayLike, d_min: float, d_max: float) -> float | Array:
    """alpha_omega of (7.8) exactly as printed, for comparison only; reaches 2 at ``d_min``.

    0 for ``d > d_max``; ``1 + cos(pi/2 (d - d_min)/(d_max - d_min))`` on ``[d_min, d_max]``;
    1 otherwise. Use :func:`danger_activation`.
    """
    p = _danger_params(d_min, d_max)
    d = np.asarray(d, dtype=float)
    middle = 1.0 + np.cos(0.5 * np.pi * (d - p["d_min"]) / (p["d_max"] - p["d_min"]))
    out = np.select(
        [d > p["d_max"], (p["d_min"] <= d) & (d <= p["d_max"])],
        [np.zeros_like(d), middle],
        default=1.0,
    )
    return _as_output(out)


def translational_assistance(alpha_omega: ArrayLike) -> float | Array:
    """Translational assistance alpha_v = (1 - exp(-alpha_omega)) / 2 of (7.9).

    Increasing, with slope at most 1/2, mapping [0, 1] onto ``[0, (1 - e^-1)/2]``, about
    [0, 0.316]: by the thesis's design the robot never takes more than about a third of the
    translational control, even when ``alpha_omega = 1``.

    Parameters
    ----------
    alpha_omega : array_like
        Rotational assistance in [0, 1], from :func:`danger_activation`.

    Returns
    -------
    float or ndarray
        alpha_v in ``[0, (1 - e^-1)/2]``.

    Raises
    ------
    ValueError
        If ``alpha_omega`` is outside [0, 1] or not finite (e.g. fed by the printed (7.8)).
    """
    if isinstance(alpha_omega, float):  # the controller's one value a tick: numpy costs more than the math
        if not 0.0 <= alpha_omega <= 1.0:  # (NaN fails)
            raise ValueError("translational_assistance needs alpha_omega in [0, 1]")
        return -0.5 * math.expm1(-alpha_omega)
    a = np.asarray(alpha_omega, dtype=float)
    if not ((a >= 0.0) & (a <= 1.0)).all():
        raise ValueError("translational_assistance needs alpha_omega in [0, 1]")
    return _as_output(-0.5 * np.expm1(-a))
