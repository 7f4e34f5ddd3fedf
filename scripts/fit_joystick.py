"""Fit the joystick-direction likelihood and a simulated user to real drivers (issue 11, item 3).

Data: ../shared/data/wheelchair_joystick (a WHILL chair, 6 drivers, 2 speed settings, 10 Hz;
format in ``intent/joystick_data.py``). Poses are dead-reckoned from the wheel odometry. The
direction error e is the bearing of the chair's displacement over the next H seconds (relative
to its heading at k) minus the stick's direction at k (``intent.goals.stick_direction``), at the
instants where the stick is out of its deadband and the chair travels at least 0.2 m.

Prints one JSON object:

* ``response``: per setting and axis, the stick -> odometry response as a first-order lag with
  a dead time, y_k+1 = y_k + alpha (g u_k-d - y_k): gain g, dead time d dt, time constant
  tau = -dt / ln(1 - alpha), and the R^2 of the model run on the stick alone;
* ``direction``: per horizon (1, 2, 3 s) and setting, the spread of e (median and 90th
  percentile of |e| in degrees, share within 30 degrees), the least-squares gain k of
  travel = k stick, and the lag (0-1.5 s) after which the chair's next-H-seconds travel best
  matches the stick (largest mean cos e);
* ``speed``: e at H = 2 s binned by the chair's speed: von Mises concentration and spread;
* ``likelihood``: held-out mean log density of e (nats per instant, leave one driver out) for
  (7.4)'s triangle (1 - |e| / pi) / pi, a von Mises, a Laplace, a von Mises + uniform mixture and
  a von Mises whose concentration grows with the deflection; parameters fitted on all drivers;
* ``maxent``: the learned C_U (intent.irl, default features) against (7.4) on predicting the
  next 2 s of travel: held-out mean log probability of the direction travelled among 72
  candidate directions (nats; log(1/72) = -4.28 is a uniform guess), the median error of the
  most probable direction, and the share of instants where it is within 30 degrees; theta
  fitted on all drivers;
* ``stick_filter``: the same e at H = 2 s with the stick read through the predictor's low-pass
  filter (intent.stick_filter) at time constants 0-0.5 s: its spread (all instants and while
  turning) and, while turning, the mean log density of the default fitted likelihood
  (intent.goals.FittedDirectionLikelihood), which was fitted on the raw stick;
* ``simulated_user``: per setting the magnitudes (forward deflection while driving, turn
  deflection while turning, the commands they give), the stick noise (the deviation from its own
  1-s moving mean while driving: standard deviation sigma, lag-1 correlation rho, correlation
  time -dt / ln rho) and the lag (the response above). The user's own reaction time cannot be
  identified: the data has no goals or obstacles to react to.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python scripts/fit_joystick.py [--data DIR] [--figure PNG]

A missing data folder or a malformed file ends in one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from scipy.signal import lfilter
from scipy.special import i0e

from intent.goals import FittedDirectionLikelihood, stick_direction
from intent.irl import FeatureMap, concatenate, fit_maxent, goal_probabilities, ring_demonstrations
from intent.joystick_data import DT, Segment, parse_trace, trace_name, travel_directions
from intent.stick_filter import StickFilter
from qpctl.frames import wrap_angle

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "wheelchair_joystick"
DEADBAND = 0.05
MIN_TRAVEL = 0.2  # m: below this the direction of travel is not defined
HORIZONS = (1.0, 2.0, 3.0)  # s
EVAL_HORIZON = 2.0  # s, the "next 2 s of travel" of issue 11
N_RING = 72
MAX_LAG = 15  # steps (1.5 s)
TURNING = 0.1  # |turn axis| from which an instant counts as turning
STICK_TAUS = (0.0, 0.1, 0.2, 0.3, 0.5)  # s, the stick filter's time constants compared
FIT = FittedDirectionLikelihood()


def load(folder: Path) -> list[Segment]:
    files = sorted(folder.glob("user*_s*.csv"))
    if not files:
        raise FileNotFoundError(f"no userN_sK.csv files in {folder}")
    out: list[Segment] = []
    for f in files:
        out.extend(parse_trace(f.read_text(), *trace_name(f.name)))
    return out


# --- the chair's response to the stick --------------------------------------------------------


def fit_response(segments: list[Segment], out_col: int, in_col: int) -> dict:
    """First-order lag with dead time (module docstring): the one-step least squares for each
    dead time, the dead time of least residual; scored by the free-run R^2 (the model driven by
    the stick alone over each whole segment, from rest)."""
    best = None
    for d in range(0, 11):
        rows, rhs = [], []
        for s in segments:
            y, u = s.odom[:, out_col], s.axes[:, in_col]
            k = np.arange(d, s.size - 1)
            rows.append(np.column_stack([u[k - d], -y[k]]))
            rhs.append(y[k + 1] - y[k])
        A, b = np.vstack(rows), np.concatenate(rhs)
        coef, *_ = np.linalg.lstsq(A, b, rcond=None)
        res = float(np.sum((A @ coef - b) ** 2))
        if best is None or res < best[0]:
            best = (res, d, coef)
    _, d, (ag, alpha) = best
    res = tot = 0.0
    for s in segments:
        y, u = s.odom[:, out_col], s.axes[:, in_col]
        drive = np.concatenate([np.zeros(d + 1), u[: s.size - d - 1]])  # u_{k-d} reaches y_{k+1}
        sim = lfilter([ag], [1.0, -(1.0 - alpha)], drive)
        res += float(np.sum((sim - y) ** 2))
        tot += float(np.sum((y - y.mean()) ** 2))
    return {
        "gain": round(float(ag / alpha), 4),
        "dead_time_s": round(d * DT, 2),
        "tau_s": round(float(-DT / np.log(1.0 - alpha)), 3),
        "r2_free_run": round(1.0 - res / tot, 4),
    }


# --- direction errors ------------------------------------------------------------------------


@dataclass(frozen=True)
class Errors:
    e: np.ndarray  # direction error [rad]
    stick: np.ndarray  # stick direction relative to heading [rad]
    travel: np.ndarray
    deflection: np.ndarray
    speed: np.ndarray  # chair speed |v| at k [m/s]
    driver: np.ndarray
    turning: np.ndarray  # the stick has a turn component (|turn| >= TURNING) and the chair moves

    def subset(self, m: np.ndarray) -> Errors:
        return Errors(*(getattr(self, f)[m] for f in self.__dataclass_fields__))


def filtered_axes(axes: np.ndarray, tau: float) -> np.ndarray:
    """The stick through the predictor's filter (intent.stick_filter, reset in the deadband).
    The predictor filters the command v_op; ``to_box`` maps the stick to it linearly in each
    half-plane, so the two agree while each axis keeps its sign."""
    f = StickFilter(tau)
    out = np.empty_like(axes)
    for k, a in enumerate(axes):
        if np.hypot(*a) <= DEADBAND:
            f.reset()
            out[k] = a
        else:
            out[k] = f(k * DT, a)
    return out


def direction_errors(segments: list[Segment], horizon: int, lag: int = 0, tau: float = 0.0) -> Errors:
    """e at each usable instant: travel from k + lag over ``horizon`` steps vs the stick at k
    (filtered with time constant ``tau``; the instants are those of the raw stick)."""
    parts = []
    for s in segments:
        if s.size <= horizon + lag:
            continue
        travel, moved = travel_directions(s.poses[lag:], horizon, MIN_TRAVEL)
        n = travel.size
        axes = s.axes[:n]
        stick = stick_direction(filtered_axes(s.axes, tau)[:n] if tau > 0 else axes)
        ok = moved & (np.hypot(axes[:, 0], axes[:, 1]) > DEADBAND)
        parts.append((wrap_angle(travel - stick)[ok], stick[ok], travel[ok], np.hypot(*axes[ok].T),
                      np.abs(s.odom[:n, 0][ok]), np.full(ok.sum(), s.driver), np.abs(axes[ok, 1]) >= TURNING))
    cols = [np.concatenate(c) for c in zip(*parts)]
    return Errors(*cols)


def spread(e: np.ndarray) -> dict:
    a = np.degrees(np.abs(e))
    return {
        "n": int(e.size),
        "median_abs_deg": round(float(np.median(a)), 2),
        "p90_abs_deg": round(float(np.percentile(a, 90)), 2),
        "within_30deg": round(float(np.mean(a <= 30.0)), 4),
    }


def direction_summary(segments: list[Segment]) -> dict:
    out = {}
    for h_s in HORIZONS:
        h = int(round(h_s / DT))
        row = {}
        for level in ("s1", "s3"):
            seg = [s for s in segments if s.level == level]
            err = direction_errors(seg, h)
            gain = float(err.travel @ err.stick / (err.stick @ err.stick))
            lag_score = [float(np.mean(np.cos(direction_errors(seg, h, L).e))) for L in range(MAX_LAG + 1)]
            row[level] = {
                **spread(err.e),
                "gain_travel_per_stick": round(gain, 3),
                "after_gain": spread(wrap_angle(err.travel - gain * err.stick)),
                "best_lag_s": round(int(np.argmax(lag_score)) * DT, 2),
                "turning": spread(err.e[err.turning]),
            }
        out[f"{h_s:g}s"] = row
    return out


# --- likelihood shapes -----------------------------------------------------------------------


def _vm_logpdf(e, kappa):
    return kappa * (np.cos(e) - 1.0) - np.log(2 * np.pi * i0e(kappa))


def _laplace_logpdf(e, b):
    # truncated to (-pi, pi]
    return -np.abs(e) / b - np.log(2 * b * (1.0 - np.exp(-np.pi / b)))


def _mix_logpdf(e, kappa, w):
    return np.logaddexp(np.log1p(-w) + _vm_logpdf(e, kappa), np.log(w) - np.log(2 * np.pi))


def _tri_logpdf(e):
    with np.errstate(divide="ignore"):
        return np.log(np.maximum(1.0 - np.abs(e) / np.pi, 0.0) / np.pi)


def _speed_vm_logpdf(e, a, k0, k1):
    return _vm_logpdf(e, np.exp(k0) + np.exp(k1) * a)


SHAPES = {
    "triangle_7_4": (0, lambda p, e, a: _tri_logpdf(e)),
    "von_mises": (1, lambda p, e, a: _vm_logpdf(e, np.exp(p[0]))),
    "laplace": (1, lambda p, e, a: _laplace_logpdf(e, np.exp(p[0]))),
    "von_mises_uniform": (2, lambda p, e, a: _mix_logpdf(e, np.exp(p[0]), 1.0 / (1.0 + np.exp(-p[1])))),
    "von_mises_speed": (2, lambda p, e, a: _speed_vm_logpdf(e, a, p[0], p[1])),
}


def _fit_shape(name: str, e, a) -> np.ndarray:
    k, f = SHAPES[name]
    if k == 0:
        return np.zeros(0)
    res = minimize(lambda p: -np.mean(f(p, e, a)), np.zeros(k), method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 4000})
    return res.x


def _readable(name: str, p: np.ndarray) -> dict:
    if name == "von_mises":
        return {"kappa": round(float(np.exp(p[0])), 3)}
    if name == "laplace":
        return {"b_rad": round(float(np.exp(p[0])), 4)}
    if name == "von_mises_uniform":
        return {"kappa": round(float(np.exp(p[0])), 3), "uniform_weight": round(float(1 / (1 + np.exp(-p[1]))), 4)}
    if name == "von_mises_speed":
        return {"kappa_0": round(float(np.exp(p[0])), 3), "kappa_per_deflection": round(float(np.exp(p[1])), 3)}
    return {}


def likelihood_summary(err: Errors) -> dict:
    drivers = sorted(set(err.driver))
    out = {}
    for name, (_, f) in SHAPES.items():
        held = []
        for d in drivers:
            tr, te = err.driver != d, err.driver == d
            p = _fit_shape(name, err.e[tr], err.deflection[tr])
            held.append(f(p, err.e[te], err.deflection[te]))
        p = _fit_shape(name, err.e, err.deflection)
        ll = np.concatenate(held)
        out[name] = {
            "held_out_mean_log_density": round(float(np.mean(ll)), 4) if np.all(np.isfinite(ll)) else None,
            "held_out_zero_density_share": round(float(np.mean(~np.isfinite(ll))), 5),
            "params": _readable(name, p),
        }
    return out


def stick_filter_summary(segments: list[Segment]) -> dict:
    """What the predictor's stick filter costs a real driver: e at H = 2 s with the stick
    filtered, per time constant: its spread while turning and the held-out fitted likelihood's
    mean log density (the von Mises + uniform of ``likelihood.turning``, fitted on the raw
    stick, as intent.goals.FittedDirectionLikelihood uses it)."""
    h = int(round(EVAL_HORIZON / DT))
    out = {}
    for tau in STICK_TAUS:
        err = direction_errors(segments, h, tau=tau)
        t = err.turning
        out[f"{tau:g}s"] = {"all": spread(err.e), "turning": spread(err.e[t]),
                            "turning_mean_log_density_fitted": round(float(np.mean(_mix_logpdf(
                                err.e[t], FIT.kappa, FIT.uniform))), 4)}
    return out


def speed_summary(err: Errors) -> dict:
    edges = [0.0, 0.1, 0.2, 0.3, 0.5, 0.8, 1.3]
    out = {}
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (err.speed >= lo) & (err.speed < hi)
        if m.sum() < 50:
            continue
        p = _fit_shape("von_mises", err.e[m], err.deflection[m])
        out[f"{lo:g}-{hi:g}"] = {**spread(err.e[m]), "kappa": round(float(np.exp(p[0])), 2)}
    return out


# --- the learned cost against (7.4) on the next 2 s of travel --------------------------------


def maxent_summary(segments: list[Segment]) -> dict:
    h = int(round(EVAL_HORIZON / DT))
    features = FeatureMap()
    per_driver, turning = {}, {}
    for s in segments:
        r = ring_demonstrations(features, s.poses, s.axes, h, N_RING, DEADBAND, MIN_TRAVEL)
        per_driver.setdefault(s.driver, []).append(r.demos)
        turning.setdefault(s.driver, []).append(np.abs(s.axes[r.steps, 1]) >= TURNING)
    by_driver = {d: concatenate(v) for d, v in per_driver.items()}
    thesis = np.zeros(features.size)
    thesis[features.names.index("triangular")] = 1.0  # exp(-C) = (7.4)
    scores = {"learned": [], "thesis_7_4": []}
    errors = {"learned": [], "thesis_7_4": []}
    step = 360.0 / N_RING
    turn = np.concatenate([np.concatenate(turning[d]) for d in by_driver])
    for d, test in by_driver.items():
        train = concatenate([v for k, v in by_driver.items() if k != d])
        theta = fit_maxent(train).theta
        for name, t in (("learned", theta), ("thesis_7_4", thesis)):
            p = goal_probabilities(t, test)
            scores[name].append(np.log(p[:, 0]))
            # index 0 is the true direction; index j is j * step degrees counter-clockwise of it
            j = np.argmax(p, axis=1)
            errors[name].append(np.minimum(j, N_RING - j) * step)
    fit = fit_maxent(concatenate(list(by_driver.values())))
    out = {"n": int(sum(v.size for v in by_driver.values())), "ring": N_RING,
           "uniform_log_prob": round(float(-np.log(N_RING)), 4)}
    for name in scores:
        ll, err = np.concatenate(scores[name]), np.concatenate(errors[name])
        out[name] = {
            sub: {"n": int(m.sum()), "held_out_mean_log_prob": round(float(np.mean(ll[m])), 4),
                  "map_error_median_deg": round(float(np.median(err[m])), 2),
                  "map_error_p90_deg": round(float(np.percentile(err[m], 90)), 2),
                  "map_within_30deg": round(float(np.mean(err[m] <= 30.0)), 4)}
            for sub, m in (("all", np.ones_like(turn)), ("turning", turn))
        }
    out["theta"] = dict(zip(features.names, np.round(fit.theta, 4).tolist()))
    out["converged"] = fit.converged
    return out


# --- the simulated user -----------------------------------------------------------------------


def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    k = np.ones(n) / n
    return np.convolve(np.pad(x, n // 2, mode="edge"), k, mode="valid")


def noise_fit(segments: list[Segment], col: int) -> dict:
    res = []
    for s in segments:
        a = s.axes[:, col]
        r = a - _moving_mean(a, 11)
        driving = s.axes[:, 0] > 0.2
        res.append((r[driving], r[:-1][driving[:-1] & driving[1:]], r[1:][driving[:-1] & driving[1:]]))
    r, r0, r1 = (np.concatenate(c) for c in zip(*res))
    rho = float(np.corrcoef(r0, r1)[0, 1])
    return {"sigma": round(float(np.std(r)), 4), "rho_lag1": round(rho, 4),
            "correlation_time_s": round(float(-DT / np.log(rho)), 3) if 0 < rho < 1 else None}


def magnitudes(segments: list[Segment], response: dict) -> dict:
    ax = np.vstack([s.axes for s in segments])
    fwd = ax[:, 0][ax[:, 0] > 0.2]
    turn = np.abs(ax[:, 1][(np.abs(ax[:, 1]) > 0.1) & (ax[:, 0] > 0.2)])
    spin = np.abs(ax[:, 1][(np.abs(ax[:, 1]) > 0.1) & (np.abs(ax[:, 0]) <= 0.2)])
    g_v, g_w = response["v"]["gain"], response["omega"]["gain"]
    return {
        "driving_share": round(float(np.mean(ax[:, 0] > 0.2)), 4),
        "forward_deflection_median": round(float(np.median(fwd)), 3),
        "forward_deflection_p90": round(float(np.percentile(fwd, 90)), 3),
        "forward_full_share": round(float(np.mean(fwd >= 0.95)), 4),
        "turn_while_driving_median": round(float(np.median(turn)), 3),
        "turn_while_driving_p90": round(float(np.percentile(turn, 90)), 3),
        "turn_on_spot_median": round(float(np.median(spin)), 3),
        "v_median_mps": round(float(np.median(fwd) * g_v), 3),
        "omega_turning_median_radps": round(float(np.median(turn) * g_w), 3),
    }


def simulated_user(segments: list[Segment]) -> dict:
    out = {}
    for level in ("s1", "s3"):
        seg = [s for s in segments if s.level == level]
        response = {"v": fit_response(seg, 0, 0), "omega": fit_response(seg, 1, 1)}
        out[level] = {
            "response": response,
            "magnitudes": magnitudes(seg, response),
            "noise": {"forward": noise_fit(seg, 0), "turn": noise_fit(seg, 1)},
        }
    return out


def figure(err: Errors, lik: dict, path: Path) -> None:
    """Left: e at 2 s while turning against (7.4) and the fitted von Mises + uniform; right: the
    90th percentile of |e| against the stick deflection while turning."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    turning = err.subset(err.turning)
    e = np.linspace(-np.pi, np.pi, 721)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].hist(np.degrees(turning.e), bins=np.linspace(-180, 180, 73), density=True, color="0.7",
               label="real drivers, turning")
    per_deg = np.pi / 180
    ax[0].plot(np.degrees(e), np.exp(_tri_logpdf(e)) * per_deg, label="(7.4) triangle")
    p = lik["von_mises_uniform"]["params"]
    ax[0].plot(np.degrees(e), np.exp(_mix_logpdf(e, p["kappa"], p["uniform_weight"])) * per_deg,
               label="von Mises + uniform (fit)")
    ax[0].set_yscale("log")
    ax[0].set_xlabel("travel over the next 2 s minus stick direction [deg]")
    ax[0].set_ylabel("density [1/deg]")
    ax[0].legend(fontsize=8)
    a = np.degrees(np.abs(turning.e))
    bins = np.linspace(0.1, 1.4, 14)
    mid, p90 = [], []
    for lo, hi in zip(bins[:-1], bins[1:]):
        m = (turning.deflection >= lo) & (turning.deflection < hi)
        if m.sum() >= 50:
            mid.append(0.5 * (lo + hi))
            p90.append(np.percentile(a[m], 90))
    ax[1].plot(mid, p90, "o-")
    ax[1].set_xlabel("stick deflection |a|")
    ax[1].set_ylabel("90th percentile |error| while turning [deg]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args(argv)
    try:
        segments = load(args.data)
    except (OSError, ValueError) as exc:
        print(f"fit_joystick: {exc}", file=sys.stderr)
        return 2
    err2 = direction_errors(segments, int(round(EVAL_HORIZON / DT)))
    lik = {"all": likelihood_summary(err2), "turning": likelihood_summary(err2.subset(err2.turning))}
    result = {
        "data": {"segments": len(segments), "rows": int(sum(s.size for s in segments)),
                 "minutes": round(sum(s.size for s in segments) * DT / 60, 1)},
        "direction": direction_summary(segments),
        "speed": speed_summary(err2),
        "likelihood": lik,
        "maxent": maxent_summary(segments),
        "stick_filter": stick_filter_summary(segments),
        "simulated_user": simulated_user(segments),
    }
    if args.figure is not None:
        figure(err2, lik["turning"], args.figure)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
