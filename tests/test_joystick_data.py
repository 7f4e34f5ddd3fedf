"""The WHILL joystick traces (intent.joystick_data) and scripts/fit_joystick.py's fits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from evaluation import load_script
from scipy.signal import lfilter

from intent.joystick_data import DT, Segment, parse_trace, trace_name, travel_directions

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "wheelchair_joystick"
HAVE_DATA = len(list(DATA.glob("user*_s*.csv"))) == 12


def _row(v, w, turn, fwd, circuit, pressure=7):
    return ",".join([str(pressure)] * 24 + [str(v), str(w), "0.1", "0.9", "0.4", str(turn), str(fwd), circuit])


def test_parse_skips_short_rows_and_splits_at_circuit_changes():
    text = "\n".join([
        "0.08,0.91,0.39,0.0,0.0,huit",  # the incomplete first row of the real files
        _row(0.1, 0.2, 0.3, 0.4, "huit"),
        _row(0.2, 0.3, 0.4, 0.5, "huit"),
        _row(0.0, 0.5, 1.0, 0.0, "rot"),
    ])
    segs = parse_trace(text, "user9", "s1")
    assert [s.circuit for s in segs] == ["huit", "rot"] and [s.size for s in segs] == [2, 1]
    np.testing.assert_array_equal(segs[0].axes, [[0.4, 0.3], [0.5, 0.4]])  # (forward, turn)
    np.testing.assert_array_equal(segs[0].odom, [[0.1, 0.2], [0.2, 0.3]])  # (v, omega)
    assert segs[1].driver == "user9" and segs[1].level == "s1"


def test_parse_names_the_bad_line():
    text = _row(0.1, 0.2, 0.3, 0.4, "huit") + "\n" + _row("x", 0.2, 0.3, 0.4, "huit")
    with pytest.raises(ValueError, match="line 2"):
        parse_trace(text, "user1", "s1")
    assert trace_name("/a/b/user3_s3.csv") == ("user3", "s3")
    with pytest.raises(ValueError):
        trace_name("user3.csv")


def test_dead_reckoning_closes_a_circle():
    """v = 0.3 m/s, omega = 0.6 rad/s: a circle of radius 0.5 m, closed after 2 pi / 0.6 s."""
    n = int(round(2 * np.pi / 0.6 / DT)) + 1
    seg = Segment("u", "s1", "rot", np.zeros((n, 2)), np.tile([0.3, 0.6], (n, 1)))
    x = seg.poses
    centre = np.array([0.0, 0.5])
    np.testing.assert_allclose(np.hypot(*(x[:, :2] - centre).T), 0.5, atol=1e-12)
    k = np.arange(n)
    np.testing.assert_allclose(x[:, 0], 0.5 * np.sin(0.6 * k * DT), atol=1e-12)
    rel, moved = travel_directions(x, 5, 0.05)
    # the chord of an arc turns by half the arc's angle
    np.testing.assert_allclose(rel, 0.5 * 0.6 * 5 * DT, atol=1e-12)
    assert moved.all()
    rel, moved = travel_directions(np.zeros((10, 3)), 3, 0.2)
    assert not moved.any() and np.isnan(rel).all()


def test_fit_response_recovers_a_known_lag():
    """A chair that follows the stick with gain 0.6, dead time 0.2 s and time constant 0.3 s."""
    fit = load_script("fit_joystick")
    rng = np.random.default_rng(3)
    segs = []
    for _ in range(4):
        u = np.repeat(rng.uniform(-1, 1, 40), 8)  # held for 0.8 s each
        alpha = 1 - np.exp(-DT / 0.3)
        drive = np.concatenate([np.zeros(3), u[:-3]])  # dead time 2 steps: u_k-2 reaches y_k+1
        y = lfilter([alpha * 0.6], [1.0, -(1.0 - alpha)], drive)
        segs.append(Segment("u", "s1", "huit", np.column_stack([np.zeros_like(u), u]),
                            np.column_stack([np.zeros_like(u), y])))
    r = fit.fit_response(segs, 1, 1)
    assert r["gain"] == pytest.approx(0.6, abs=1e-3) and r["dead_time_s"] == pytest.approx(0.2)
    assert r["tau_s"] == pytest.approx(0.3, abs=1e-3) and r["r2_free_run"] > 0.9999


def test_fit_script_missing_data_is_one_line_and_status_2(tmp_path, capsys):
    fit = load_script("fit_joystick")
    assert fit.main(["--data", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fit_joystick:")


@pytest.mark.skipif(not HAVE_DATA, reason=f"WHILL joystick traces not found at {DATA}")
def test_real_traces_match_their_readme():
    """The column mapping against the data's README: omega follows the turn axis (correlation
    0.92-0.98 after a 0.2-0.3 s lag), and full deflection gives about 0.6 rad/s at s1 and
    1.2 rad/s at s3."""
    fit = load_script("fit_joystick")
    segs = fit.load(DATA)
    assert len({s.driver for s in segs}) == 6 and {s.level for s in segs} == {"s1", "s3"}
    assert sum(s.size for s in segs) * DT / 60 == pytest.approx(56.3, abs=0.1)
    for level, omega_full in (("s1", 0.6), ("s3", 1.2)):
        mine = [s for s in segs if s.level == level and s.circuit == "huit"]
        turn = np.concatenate([s.axes[:-2, 1] for s in mine])
        omega = np.concatenate([s.odom[2:, 1] for s in mine])
        assert np.corrcoef(turn, omega)[0, 1] > 0.92
        r = fit.fit_response([s for s in segs if s.level == level], 1, 1)
        assert r["gain"] == pytest.approx(omega_full, rel=0.1)


def test_the_stick_filter_of_the_fit_is_the_predictors():
    """scripts/fit_joystick.py reads the stick through intent.stick_filter as the predictor does:
    unchanged at tau = 0, reset in the deadband, first order by the 10 Hz time stamps."""
    fit = load_script("fit_joystick")
    axes = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    assert np.array_equal(fit.filtered_axes(axes, 0.0), axes)
    out = fit.filtered_axes(axes, 0.2)
    assert np.array_equal(out[[0, 1, 3, 4]], axes[[0, 1, 3, 4]])  # a push after a release starts from itself
    assert out[2] == pytest.approx([1.0, 0.0])


@pytest.mark.skipif(not HAVE_DATA, reason=f"WHILL joystick traces not found at {DATA}")
def test_the_predictors_stick_filter_costs_the_real_drivers_almost_nothing():
    """intent.goals.GoalParams.stick_tau (0.2 s) on the real traces: while they turn, the share of
    instants whose stick points within 30 degrees of where the chair goes over the next 2 s drops
    by less than half a point (0.9548 to 0.9541), where a filter of 1 s costs more than one
    (0.9383)."""
    from intent.goals import GoalParams

    fit = load_script("fit_joystick")
    segs = fit.load(DATA)
    h = int(round(2.0 / DT))

    def within(tau):
        e = fit.direction_errors(segs, h, tau=tau)
        return float(np.mean(np.abs(e.e[e.turning]) <= np.radians(30)))

    raw, default, heavy = within(0.0), within(GoalParams().stick_tau), within(1.0)
    assert raw - default < 0.005
    assert raw - heavy > 0.01
