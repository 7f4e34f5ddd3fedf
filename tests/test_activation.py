"""Property tests for qpctl.activation: (4.3), (4.15), (4.16), (6.14), (6.15), (7.8), (7.9).

Each corrected factor is described by a ``Case``: the function with its parameters drawn, its
Lipschitz constant, and its pieces (constant, rising or falling). The generic tests then check
range, continuity, monotonicity and exact values for every factor; the printed forms get tests
showing where they leave [0, 1].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qpctl.activation import (
    assistance_level,
    danger_activation,
    danger_activation_printed,
    group_bearing_activation,
    group_bearing_activation_printed,
    group_distance_activation,
    group_distance_activation_printed,
    intention_confidence,
    interval_activation,
    ramp,
    translational_assistance,
)

ALPHA_V_MAX = (1.0 - math.exp(-1.0)) / 2.0
TOL = 1e-12  # round-off allowance on values computed through cos and exp
MARGIN = 50.0  # how far past the outermost breakpoints the unbounded pieces are sampled

pos = st.floats(1e-2, 50.0, allow_nan=False, allow_infinity=False)
loc = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)


@dataclass(frozen=True)
class Piece:
    """An interval of the domain and the behaviour there: +1 rises, -1 falls, 0 is constant."""

    lo: float
    hi: float
    trend: int
    value: float | None = None  # exact value on a constant piece


@dataclass(frozen=True)
class Case:
    f: Callable
    lipschitz: float
    pieces: tuple[Piece, ...]
    exact: tuple[tuple[float, float], ...]  # (x, f(x)) up to TOL
    lo: float = 0.0  # range bounds
    hi: float = 1.0

    @property
    def domain(self) -> tuple[float, float]:
        return self.pieces[0].lo, self.pieces[-1].hi

    @property
    def tol(self) -> float:
        # Rounding x - x0 costs one ulp of |x|, which the ramp amplifies by its slope.
        return TOL + 8 * self.lipschitz * float(np.spacing(max(map(abs, self.domain)) + 1.0))


def half_cos_l(width: float) -> float:
    return math.pi / (2.0 * width)


@st.composite
def ramp_up(draw):
    x0, w = draw(loc), draw(pos)
    x1 = x0 + w
    return Case(
        lambda x: ramp(x, x0, x1),
        half_cos_l(w),
        (Piece(x0 - MARGIN, x0, 0, 0.0), Piece(x0, x1, +1), Piece(x1, x1 + MARGIN, 0, 1.0)),
        ((x0, 0.0), (x1, 1.0), ((x0 + x1) / 2, 0.5)),
    )


@st.composite
def ramp_down(draw):
    x1, w = draw(loc), draw(pos)
    x0 = x1 + w  # descending: 1 on the left, 0 on the right
    return Case(
        lambda x: ramp(x, x0, x1),
        half_cos_l(w),
        (Piece(x1 - MARGIN, x1, 0, 1.0), Piece(x1, x0, -1), Piece(x0, x0 + MARGIN, 0, 0.0)),
        ((x0, 0.0), (x1, 1.0), ((x0 + x1) / 2, 0.5)),
    )


@st.composite
def interval(draw):
    lower, w1, safe, w2 = draw(loc), draw(pos), draw(st.floats(0.0, 50.0)), draw(pos)
    ls = lower + w1
    us = ls + safe
    upper = us + w2
    return Case(
        lambda x: interval_activation(x, lower, ls, us, upper),
        half_cos_l(min(w1, w2)),
        (
            Piece(lower - MARGIN, lower, 0, 1.0),
            Piece(lower, ls, -1),
            Piece(ls, us, 0, 0.0),
            Piece(us, upper, +1),
            Piece(upper, upper + MARGIN, 0, 1.0),
        ),
        (((lower + ls) / 2, 0.5), ((us + upper) / 2, 0.5), (lower, 1.0), (upper, 1.0)),
    )


@st.composite
def intention(draw):
    r_u, w = draw(st.floats(0.0, 20.0)), draw(pos)
    r_s = r_u + w
    return Case(
        lambda r: intention_confidence(r, r_s, r_u),
        half_cos_l(w),
        (Piece(r_u - MARGIN, r_u, 0, 1.0), Piece(r_u, r_s, -1), Piece(r_s, r_s + MARGIN, 0, 0.0)),
        (((r_u + r_s) / 2, 0.5),),
    )


@st.composite
def level(draw):
    g = draw(st.floats(0.0, 20.0))
    return Case(
        lambda e: assistance_level(e, g),
        g,
        (Piece(-MARGIN, 0.0, -1), Piece(0.0, MARGIN, +1)),
        ((0.0, 0.0),),
    )


@st.composite
def group_distance(draw):
    a, w1, w2 = draw(st.floats(1e-2, 30.0)), draw(pos), draw(pos)  # a = z_min / 3
    z_star, z_min = a - w1, 3 * a
    z_max = 2 * a + w2
    return Case(
        lambda z: group_distance_activation(z, z_star, z_min, z_max),
        half_cos_l(min(w1, w2)),
        (
            Piece(z_star - MARGIN, z_star, 0, 0.0),
            Piece(z_star, a, +1),
            Piece(a, 2 * a, 0, 1.0),
            Piece(2 * a, z_max, -1),
            Piece(z_max, z_max + MARGIN, 0, 0.0),
        ),
        (((z_star + a) / 2, 0.5), ((2 * a + z_max) / 2, 0.5)),
    )


@st.composite
def group_bearing(draw):
    x_min, w = draw(st.floats(0.0, 30.0)), draw(pos)
    x_max = x_min + w
    return Case(
        lambda x: group_bearing_activation(x, x_min, x_max),
        half_cos_l(w),
        (
            Piece(-x_max - MARGIN, -x_max, 0, 1.0),
            Piece(-x_max, -x_min, -1),
            Piece(-x_min, x_min, 0, 0.0),
            Piece(x_min, x_max, +1),
            Piece(x_max, x_max + MARGIN, 0, 1.0),
        ),
        (((x_min + x_max) / 2, 0.5), (-(x_min + x_max) / 2, 0.5)),
    )


@st.composite
def danger(draw):
    d_min, w = draw(st.floats(0.0, 20.0)), draw(pos)
    d_max = d_min + w
    return Case(
        lambda d: danger_activation(d, d_min, d_max),
        half_cos_l(w),
        (
            Piece(d_min - MARGIN, d_min, 0, 1.0),
            Piece(d_min, d_max, -1),
            Piece(d_max, d_max + MARGIN, 0, 0.0),
        ),
        (((d_min + d_max) / 2, 0.5), (d_min, 1.0), (d_max, 0.0)),
    )


def translational():
    # (7.9) has no parameters; its domain is the range of (7.8).
    case = Case(
        translational_assistance,
        0.5,
        (Piece(0.0, 1.0, +1),),
        ((0.0, 0.0), (1.0, ALPHA_V_MAX)),
        lo=0.0,
        hi=ALPHA_V_MAX,
    )
    return st.just(case)


CASES = {
    "ramp_up": ramp_up(),
    "ramp_down": ramp_down(),
    "interval_activation (4.3)": interval(),
    "intention_confidence (4.15)": intention(),
    "assistance_level (4.16)": level(),
    "group_distance_activation (6.14)": group_distance(),
    "group_bearing_activation (6.15)": group_bearing(),
    "danger_activation (7.8)": danger(),
    "translational_assistance (7.9)": translational(),
}
names = pytest.mark.parametrize("name", list(CASES))


@names
@settings(deadline=None, max_examples=60)
@given(data=st.data())
def test_range(name, data):
    case = data.draw(CASES[name])
    a, b = case.domain
    xs = np.array(data.draw(st.lists(st.floats(a, b), min_size=1, max_size=50)))
    y = case.f(xs)
    assert isinstance(y, np.ndarray) and y.shape == xs.shape
    assert np.all((y >= case.lo) & (y <= case.hi))
    grid = case.f(np.linspace(a, b, 2001))
    assert np.all((grid >= case.lo) & (grid <= case.hi))


@names
@settings(deadline=None, max_examples=60)
@given(data=st.data())
def test_lipschitz_continuity(name, data):
    case = data.draw(CASES[name])
    a, b = case.domain
    x = data.draw(st.floats(a, b))
    y = min(max(x + data.draw(st.floats(-(b - a), b - a)), a), b)  # (7.9) is defined on [0, 1]
    assert abs(case.f(y) - case.f(x)) <= case.lipschitz * abs(y - x) + case.tol
    # A dense grid covers every breakpoint, where the printed forms jump.
    xs = np.linspace(a, b, 20001)
    assert np.max(np.abs(np.diff(case.f(xs)))) <= case.lipschitz * (xs[1] - xs[0]) + case.tol


@names
@settings(deadline=None, max_examples=60)
@given(data=st.data())
def test_monotone_on_each_piece(name, data):
    case = data.draw(CASES[name])
    for piece in case.pieces:
        inner = data.draw(st.lists(st.floats(piece.lo, piece.hi), max_size=30))
        xs = np.sort(np.concatenate([np.linspace(piece.lo, piece.hi, 201), inner]))
        y = case.f(xs)
        if piece.trend > 0:
            assert np.all(np.diff(y) >= -case.tol)
        elif piece.trend < 0:
            assert np.all(np.diff(y) <= case.tol)
        else:  # constant pieces are exact, not approximately 0 or 1
            assert np.all(y == piece.value)


@names
@settings(deadline=None, max_examples=60)
@given(data=st.data())
def test_exact_values(name, data):
    case = data.draw(CASES[name])
    for x, expected in case.exact:
        y = case.f(x)
        assert isinstance(y, float)
        assert y == pytest.approx(expected, abs=case.tol)


@names
@settings(deadline=None, max_examples=20)
@given(data=st.data())
def test_vectorised_matches_scalar(name, data):
    case = data.draw(CASES[name])
    a, b = case.domain
    xs = np.linspace(a, b, 12).reshape(3, 4)
    y = case.f(xs)
    assert y.shape == (3, 4)
    # numpy's vectorised sin may differ from the scalar one in the last ulp
    assert np.allclose(y, np.vectorize(lambda x: case.f(float(x)))(xs), rtol=0, atol=1e-15)


def test_a_float_and_a_0d_array_give_the_same_ramp_and_interval_weight():
    """The float path (math) and the array path (numpy) agree, NaN included."""
    for x in (-0.5, 0.0, 0.3, 1.0, 1.7, 2.0, 2.5, math.nan):
        for args in ((0.0, 2.0), (2.0, 0.0)):
            a, b = ramp(x, *args), ramp(np.array(x), *args)
            assert isinstance(a, float) and isinstance(b, float)
            assert a == b or (math.isnan(a) and math.isnan(b))
        a, b = interval_activation(x, 0.0, 0.5, 1.5, 2.0), interval_activation(np.array(x), 0.0, 0.5, 1.5, 2.0)
        assert isinstance(a, float) and (a == b or (math.isnan(a) and math.isnan(b)))


def test_ramp_half_cosine_formula():
    x = np.linspace(0.0, 2.0, 9)
    assert np.allclose(ramp(x, 0.0, 2.0), (1 - np.cos(np.pi * x / 2.0)) / 2)
    assert np.allclose(ramp(x, 2.0, 0.0), (1 + np.cos(np.pi * x / 2.0)) / 2)


def test_danger_matches_corrected_closed_form():
    d = np.linspace(1.0, 3.0, 11)
    assert np.allclose(danger_activation(d, 1.0, 3.0), (1 + np.cos(np.pi * (d - 1.0) / 2.0)) / 2)


def test_intention_confidence_interval_is_ru_le_r_le_rs():
    # The printed condition "r_u >= r >= r_s" is empty; the ramp lives on r_u <= r <= r_s.
    r_s, r_u = 3.0, 1.0
    r = np.linspace(r_u, r_s, 7)[1:-1]
    a = intention_confidence(r, r_s, r_u)
    assert np.all((a > 0) & (a < 1))
    assert np.allclose(a, (1 - np.cos(np.pi * (r - r_s) / (r_u - r_s))) / 2)


def test_assistance_level_formula_and_range():
    e = np.linspace(-5, 5, 101)
    a = assistance_level(e, 2.0)
    assert np.allclose(a, 1 - np.exp(-2.0 * np.abs(e)))
    assert np.all((a >= 0) & (a < 1))


@pytest.mark.parametrize(
    "call",
    [
        lambda: ramp(0.0, 1.0, 1.0),
        lambda: interval_activation(0.0, 0.0, 0.0, 1.0, 2.0),
        lambda: interval_activation(0.0, -2.0, 1.0, 0.0, 2.0),
        lambda: interval_activation(0.0, -2.0, -1.0, 1.0, 1.0),
        lambda: intention_confidence(0.0, 1.0, 2.0),
        lambda: assistance_level(0.0, -1.0),
        lambda: group_distance_activation(0.0, 1.0, 3.0, 5.0),  # z_star = z_min / 3
        lambda: group_distance_activation(0.0, 0.1, 3.0, 2.0),  # z_max = 2 z_min / 3
        lambda: group_bearing_activation(0.0, 1.0, 1.0),
        lambda: group_bearing_activation(0.0, -1.0, 1.0),
        lambda: danger_activation(0.0, 2.0, 1.0),
        lambda: translational_assistance(1.5),
        lambda: translational_assistance(np.array([0.2, np.nan])),
        lambda: translational_assistance(float("nan")),
        lambda: ramp(0.0, np.inf, 1.0),
    ],
)
def test_invalid_parameters_raise(call):
    with pytest.raises(ValueError):
        call()


# ---- the printed forms leave [0, 1]; the corrected ones do not ------------------------------


@settings(deadline=None, max_examples=40)
@given(d_min=st.floats(0.0, 20.0), w=pos)
def test_printed_78_reaches_2_and_jumps(d_min, w):
    d_max = d_min + w
    assert danger_activation_printed(d_min, d_min, d_max) == 2.0
    assert danger_activation(d_min, d_min, d_max) == 1.0
    # and drops from 1 to 0 at d_max instead of joining it continuously
    assert danger_activation_printed(d_max, d_min, d_max) == pytest.approx(1.0)
    assert danger_activation_printed(d_max * (1 + 1e-12) + 1e-12, d_min, d_max) == 0.0
    assert danger_activation(d_max, d_min, d_max) == 0.0
    d = np.linspace(d_min - 1, d_max + 1, 501)
    assert np.max(danger_activation_printed(d, d_min, d_max)) > 1.0
    assert np.max(danger_activation(d, d_min, d_max)) <= 1.0


def test_printed_78_would_be_rejected_by_79():
    with pytest.raises(ValueError):
        translational_assistance(danger_activation_printed(0.5, 0.5, 1.0))
    assert translational_assistance(danger_activation(0.5, 0.5, 1.0)) == pytest.approx(ALPHA_V_MAX)


@settings(deadline=None, max_examples=40)
@given(a=st.floats(1e-2, 30.0), w1=pos, w2=pos)
def test_printed_614_exceeds_1_and_goes_negative(a, w1, w2):
    z_star, z_min, z_max = a - w1, 3 * a, 2 * a + w2
    two_thirds = 2 * z_min / 3  # as the functions compute it, not 2 * a (rounding)
    printed = lambda z: group_distance_activation_printed(z, z_star, z_min, z_max)  # noqa: E731
    fixed = lambda z: group_distance_activation(z, z_star, z_min, z_max)  # noqa: E731
    assert printed(two_thirds) == pytest.approx(1.5)  # falling branch starts at 0.5 + cos 0
    assert printed(z_star) == pytest.approx(-0.5)  # rising branch starts at 0.5 - cos 0
    assert printed(z_max) == pytest.approx(0.5)  # and then drops to 0
    assert fixed(two_thirds) == 1.0 and fixed(z_star) == 0.0 and fixed(z_max) == 0.0
    z = np.concatenate([np.linspace(z_star - 1, z_max + 1, 1001), [z_star, two_thirds]])
    assert np.min(printed(z)) < 0.0 and np.max(printed(z)) > 1.0
    assert np.all((fixed(z) >= 0.0) & (fixed(z) <= 1.0))


@settings(deadline=None, max_examples=40)
@given(x_min=st.floats(0.0, 30.0), w=pos)
def test_printed_615_goes_negative_and_corrected_is_even(x_min, w):
    x_max = x_min + w
    assert group_bearing_activation_printed(x_min, x_min, x_max) == pytest.approx(-0.5)
    x = np.linspace(-x_max - 1, x_max + 1, 1001)
    fixed = group_bearing_activation(x, x_min, x_max)
    assert np.array_equal(fixed, group_bearing_activation(-x, x_min, x_max))
    assert np.all((fixed >= 0.0) & (fixed <= 1.0))


def test_printed_615_negative_branch_not_mirrored():
    x_min, x_max = 1.0, 2.0
    x = np.linspace(x_min, x_max, 101)
    pos_branch = group_bearing_activation_printed(x, x_min, x_max)
    neg_branch = group_bearing_activation_printed(-x, x_min, x_max)
    assert not np.allclose(pos_branch, neg_branch)
    # here the negative branch is 0.5 - cos(-pi) = 1.5 at -x_min, next to the 0 of the safe band
    assert group_bearing_activation_printed(-x_min, x_min, x_max) == pytest.approx(1.5)
    assert np.max(neg_branch) > 1.0
    fixed = group_bearing_activation(x, x_min, x_max)
    assert np.array_equal(fixed, group_bearing_activation(-x, x_min, x_max))


@settings(deadline=None, max_examples=40)
@given(d_min=st.floats(0.0, 20.0), w=pos, d=st.floats(-50.0, 100.0))
def test_79_composed_with_78(d_min, w, d):
    d_max = d_min + w
    a_v = translational_assistance(danger_activation(d, d_min, d_max))
    assert 0.0 <= a_v <= ALPHA_V_MAX
    # closer to danger never means less translational assistance
    assert translational_assistance(danger_activation(d - 0.1, d_min, d_max)) >= a_v - TOL


# ---- parameter checks: away from the boundaries, at them, and for the printed forms too ----


def _corrected_and_printed(corrected, printed):
    return [
        pytest.param(corrected, id=corrected.__name__),
        pytest.param(printed, id=printed.__name__),
    ]


@pytest.mark.parametrize(
    "f", _corrected_and_printed(group_distance_activation, group_distance_activation_printed)
)
@pytest.mark.parametrize(
    "z_star, z_min, z_max",
    [
        (1.0, 3.0, 5.0),  # z_star = z_min / 3: the rising ramp has zero width
        (2.0, 3.0, 5.0),  # z_star well above z_min / 3 (inside the plateau)
        (10.0, 3.0, 50.0),  # z_star above 3 z_min
        (0.1, 3.0, 2.0),  # z_max = 2 z_min / 3: the falling ramp has zero width
        (0.1, 3.0, 1.8),  # z_max below 2 z_min / 3 but above z_min / 2
        (0.1, 3.0, 0.5),  # z_max far below
        (-1.0, 0.0, 1.0),  # z_min = 0
        (-5.0, -3.0, 1.0),  # z_min < 0, although z_star < z_min / 3 < 2 z_min / 3 < z_max
        (-9.0, -3.0, -2.5),  # z_min < 0 with every other inequality of the ordering holding
    ],
)
def test_group_distance_parameters_rejected(f, z_star, z_min, z_max):
    with pytest.raises(ValueError, match="group_distance_activation needs"):
        f(0.5, z_star, z_min, z_max)


@pytest.mark.parametrize(
    "f", _corrected_and_printed(group_distance_activation, group_distance_activation_printed)
)
def test_group_distance_parameters_accepted_next_to_the_boundaries(f):
    eps = 1e-9
    for z_star, z_min, z_max in [(1.0 - eps, 3.0, 5.0), (0.1, 3.0, 2.0 + eps), (-1.0, 1e-6, 1.0)]:
        y = f(np.linspace(-2.0, 6.0, 81), z_star, z_min, z_max)
        assert np.all(np.isfinite(y))


@pytest.mark.parametrize(
    "f", _corrected_and_printed(group_bearing_activation, group_bearing_activation_printed)
)
@pytest.mark.parametrize(
    "x_min, x_max", [(1.0, 1.0), (2.0, 1.0), (30.0, 0.5), (-1e-9, 1.0), (-5.0, 1.0)]
)
def test_group_bearing_parameters_rejected(f, x_min, x_max):
    with pytest.raises(ValueError, match="group_bearing_activation needs 0 <= x_min < x_max"):
        f(0.5, x_min, x_max)


@pytest.mark.parametrize("f", _corrected_and_printed(danger_activation, danger_activation_printed))
@pytest.mark.parametrize("d_min, d_max", [(2.0, 2.0), (2.0, 1.0), (20.0, -3.0)])
def test_danger_parameters_rejected(f, d_min, d_max):
    with pytest.raises(ValueError, match="danger_activation needs d_min < d_max"):
        f(0.5, d_min, d_max)


@pytest.mark.parametrize(
    "call, message",
    [
        # each function checks its own requirement (not left to ramp) and names what it got
        (lambda: ramp(0.0, 1.0, 1.0), r"ramp needs x0 != x1"),
        (lambda: ramp(0.0, 1.0, np.nan), r"x1 must be finite, got nan"),
        (lambda: ramp(0.0, -np.inf, 1.0), r"x0 must be finite, got -inf"),
        (
            lambda: interval_activation(0.0, 0.0, 0.0, 1.0, 2.0),  # lower = lower_safe
            r"interval_activation needs lower < lower_safe <= upper_safe < upper, got "
            r"0\.0, 0\.0, 1\.0, 2\.0",
        ),
        (
            lambda: interval_activation(0.0, 1.5, 1.0, 2.0, 3.0),  # lower well above lower_safe
            r"interval_activation needs .* got 1\.5, 1\.0, 2\.0, 3\.0",
        ),
        (
            lambda: interval_activation(0.0, -2.0, -1.0, 1.0, 1.0),  # upper_safe = upper
            r"interval_activation needs .* got -2\.0, -1\.0, 1\.0, 1\.0",
        ),
        (
            lambda: interval_activation(0.0, -2.0, -1.0, 4.0, 1.0),  # upper well below
            r"interval_activation needs .* got -2\.0, -1\.0, 4\.0, 1\.0",
        ),
        (
            lambda: interval_activation(0.0, -2.0, 1.0, -1.0, 2.0),  # safe interval reversed
            r"interval_activation needs",
        ),
        (
            lambda: intention_confidence(0.0, 1.0, 1.0),  # r_u = r_s
            r"intention_confidence needs r_u < r_s, got r_u=1\.0, r_s=1\.0",
        ),
        (
            lambda: intention_confidence(0.0, 1.0, 7.0),
            r"intention_confidence needs r_u < r_s, got r_u=7\.0, r_s=1\.0",
        ),
        (lambda: assistance_level(0.0, -1e-9), r"assistance_level needs g >= 0, got -1e-09"),
        (lambda: assistance_level(0.0, -3.0), r"assistance_level needs g >= 0, got -3\.0"),
        (lambda: assistance_level(0.0, np.nan), r"g must be finite"),
        (
            lambda: group_distance_activation(0.0, 2.0, 3.0, 5.0),
            r"group_distance_activation needs z_min > 0, z_star < z_min/3 and 2 z_min/3 < z_max, "
            r"got z_star=2\.0, z_min=3\.0, z_max=5\.0",
        ),
        (
            lambda: group_bearing_activation(0.0, 2.0, 1.0),
            r"group_bearing_activation needs 0 <= x_min < x_max, got x_min=2\.0, x_max=1\.0",
        ),
        (
            lambda: danger_activation(0.0, 2.0, 2.0),
            r"danger_activation needs d_min < d_max, got d_min=2\.0, d_max=2\.0",
        ),
        (
            lambda: translational_assistance(-1e-9),
            r"^translational_assistance needs alpha_omega in \[0, 1\]$",
        ),
        (
            lambda: translational_assistance([0.5, 1.0 + 1e-12]),
            r"^translational_assistance needs alpha_omega in \[0, 1\]$",
        ),
    ],
)
def test_invalid_parameters_are_reported_by_name(call, message):
    with pytest.raises(ValueError, match="^" + message):  # (anchored: a mangled message fails)
        call()


def test_parameters_at_the_closed_ends_are_accepted():
    # The non-strict inequalities of each ordering are allowed with equality.
    x = np.linspace(-5.0, 5.0, 101)
    h = interval_activation(x, -2.0, 0.5, 0.5, 3.0)  # lower_safe = upper_safe: no safe band
    assert interval_activation(0.5, -2.0, 0.5, 0.5, 3.0) == 0.0 and np.all((h >= 0) & (h <= 1))
    assert np.all(h[np.abs(x - 0.5) > 1e-9] > 0.0)
    assert np.all(assistance_level(x, 0.0) == 0.0)  # g = 0: never any assistance
    b = group_bearing_activation([-1e-3, 0.0, 1e-3], 0.0, 2.0)  # x_min = 0: no dead band
    assert b[1] == 0.0 and b[0] > 0.0 and b[2] > 0.0
    assert translational_assistance([0.0, 1.0]).tolist() == [0.0, ALPHA_V_MAX]


# ---- output types: float for a scalar, float64 arrays for any real input ---------------------

ALL_FUNCTIONS = [
    pytest.param(lambda x: ramp(x, -1.0, 2.0), id="ramp"),
    pytest.param(lambda x: ramp(x, 2.0, -1.0), id="ramp_down"),
    pytest.param(lambda x: interval_activation(x, -3.0, -1.0, 1.0, 2.5), id="interval_activation"),
    pytest.param(lambda x: intention_confidence(x, 2.0, -0.5), id="intention_confidence"),
    pytest.param(lambda x: assistance_level(x, 0.7), id="assistance_level"),
    pytest.param(lambda x: group_distance_activation(x, -0.5, 3.0, 2.7), id="group_distance"),
    pytest.param(
        lambda x: group_distance_activation_printed(x, -0.5, 3.0, 2.7), id="group_distance_printed"
    ),
    pytest.param(lambda x: group_bearing_activation(x, 0.6, 2.2), id="group_bearing"),
    pytest.param(
        lambda x: group_bearing_activation_printed(x, 0.6, 2.2), id="group_bearing_printed"
    ),
    pytest.param(lambda x: danger_activation(x, -0.8, 1.3), id="danger"),
    pytest.param(lambda x: danger_activation_printed(x, -0.8, 1.3), id="danger_printed"),
    # |x| / 4 is exact in either precision and maps the grid [-3, 3] into [0, 1]
    pytest.param(lambda x: translational_assistance(np.abs(x) / np.float32(4)), id="alpha_v"),
]


@pytest.mark.parametrize("f", ALL_FUNCTIONS)
def test_scalar_in_plain_float_out(f):
    # "a float for a scalar": a Python float, not a numpy scalar or a 0-d array
    for x in [-2.9, -1.0, 0.0, 0.3, 1.7, 3.0, np.float64(0.3), np.float32(0.3), 2]:
        assert type(f(x)) is float


@pytest.mark.parametrize("f", ALL_FUNCTIONS)
def test_float32_and_integer_input_are_evaluated_in_float64(f):
    # Features from OpenCV arrive as float32 and grid indices as integers: both are evaluated
    # exactly as the same values in float64, and the result is a float64 array of the same shape.
    x32 = np.linspace(-3.0, 3.0, 97, dtype=np.float32).reshape(1, 97)
    x32[0, ::7] += np.float32(1e-3)  # values with no short binary expansion
    xint = np.arange(-3, 4).reshape(7, 1)
    for x in (x32, xint, xint.tolist()):
        y, ref = f(x), f(np.asarray(x, dtype=np.float64))
        assert isinstance(y, np.ndarray) and y.dtype == np.float64 and y.shape == np.shape(x)
        assert np.array_equal(y, ref)


# ---- the printed forms, piece by piece as typeset --------------------------------------------


def _printed_614(z, z_star, z_min, z_max):
    # (6.14) as printed, cases in the printed order, first match wins
    a, b = z_min / 3, 2 * z_min / 3
    if b <= z <= z_max:
        return 0.5 + math.cos(math.pi / 2 * (z - b) / (z_max - b))
    if a < z < b:
        return 1.0
    if z_star <= z <= a:
        return 0.5 - math.cos(math.pi / 2 * (z - z_star) / (a - z_star))
    return 0.0


def _printed_615(x, x_min, x_max):
    branch = 0.5 - math.cos(math.pi / 2 * (x - x_min) / (x_max - x_min))
    if x_min <= x <= x_max:
        return branch
    if -x_min < x < x_min:
        return 0.0
    if -x_max <= x <= -x_min:
        return branch  # the same expression, not mirrored
    return 1.0


def _printed_78(d, d_min, d_max):
    if d > d_max:
        return 0.0
    if d_min <= d <= d_max:
        return 1.0 + math.cos(math.pi / 2 * (d - d_min) / (d_max - d_min))
    return 1.0


def _grid_with(lo, hi, points):
    return np.unique(np.concatenate([np.linspace(lo, hi, 301), points]))


@pytest.mark.parametrize(
    "z_star, z_min, z_max", [(0.5, 3.0, 4.0), (-1.5, 6.0, 4.5), (0.0, 0.9, 7.0)]
)
def test_printed_614_closed_form(z_star, z_min, z_max):
    a, b = z_min / 3, 2 * z_min / 3
    z = _grid_with(z_star - 2.0, z_max + 2.0, [z_star, a, b, z_max])
    expected = [_printed_614(v, z_star, z_min, z_max) for v in z]
    got = group_distance_activation_printed(z, z_star, z_min, z_max)
    assert np.allclose(got, expected, rtol=0, atol=1e-12)
    # at z_min / 3 the rising branch has reached only 0.5 - cos(pi/2) = 0.5, then jumps to 1
    assert group_distance_activation_printed(a, z_star, z_min, z_max) == pytest.approx(0.5)
    assert group_distance_activation_printed(z_star - 1.0, z_star, z_min, z_max) == 0.0
    assert group_distance_activation_printed(z_max + 1.0, z_star, z_min, z_max) == 0.0


@pytest.mark.parametrize("x_min, x_max", [(1.0, 2.5), (0.0, 1.5), (3.0, 3.2)])
def test_printed_615_closed_form(x_min, x_max):
    x = _grid_with(-x_max - 2.0, x_max + 2.0, [-x_max, -x_min, x_min, x_max])
    expected = [_printed_615(v, x_min, x_max) for v in x]
    got = group_bearing_activation_printed(x, x_min, x_max)
    assert np.allclose(got, expected, rtol=0, atol=1e-12)
    # the positive branch ends at 0.5 at x_max and the function then jumps to 1
    assert group_bearing_activation_printed(x_max, x_min, x_max) == pytest.approx(0.5)
    assert group_bearing_activation_printed(x_max + 1e-9, x_min, x_max) == 1.0
    assert group_bearing_activation_printed(-x_max - 1e-9, x_min, x_max) == 1.0


@pytest.mark.parametrize("d_min, d_max", [(1.0, 3.0), (-2.0, 0.5), (0.0, 10.0)])
def test_printed_78_closed_form(d_min, d_max):
    d = _grid_with(d_min - 2.0, d_max + 2.0, [d_min, d_max])
    expected = [_printed_78(v, d_min, d_max) for v in d]
    assert np.allclose(danger_activation_printed(d, d_min, d_max), expected, rtol=0, atol=1e-12)
    assert danger_activation_printed(d_min - 1.0, d_min, d_max) == 1.0
    # halfway the printed branch is 1 + cos(pi/4), the corrected one (1 + cos(pi/2)) / 2
    mid = (d_min + d_max) / 2
    assert danger_activation_printed(mid, d_min, d_max) == pytest.approx(1 + math.sqrt(0.5))
    assert danger_activation(mid, d_min, d_max) == pytest.approx(0.5)


@pytest.mark.parametrize("a", [0.0, 1e-300, 0.3, 0.5, 1.0 - 1e-16, 1.0])
def test_the_scalar_translational_assistance_is_the_array_one(a):
    # (7.9) on a Python float skips numpy: the same value, to the last bit of expm1
    assert type(translational_assistance(a)) is float
    assert translational_assistance(a) == float(translational_assistance(np.array([a]))[0])
