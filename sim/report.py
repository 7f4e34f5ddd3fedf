"""Figures and result files of a run: like the thesis's figures, the trajectory, the features
with their activations, the assistance and v, omega against the user's."""

from __future__ import annotations

import csv
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from .geometry import footprint_world
from .runner import COLUMNS, GROUP_COLUMNS, Run


def _atomic_write(path: Path, write) -> None:
    """Write through a temporary file in the same folder, then rename: a result file is either
    the old one or the complete new one, never a truncated one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            write(fh)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a result file reads like any other
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_result(run: Run, out: Path) -> None:
    _atomic_write(out / "result.json", lambda fh: json.dump(run.result, fh, indent=2, allow_nan=False, default=float))


def write_trajectory(run: Run, out: Path) -> None:
    columns = list(COLUMNS) + [c for c in GROUP_COLUMNS if c in run.rows]

    def write(fh):
        w = csv.writer(fh)
        w.writerow(columns)
        n = len(run.rows["t"])
        for i in range(n):
            w.writerow([_fmt(run.rows[c][i]) for c in columns])

    _atomic_write(out / "trajectory.csv", write)


def _fmt(v) -> str:
    if isinstance(v, (str, np.str_)):
        return str(v)
    v = float(v)
    return "" if not np.isfinite(v) else f"{v:.6g}"


def plot(run: Run, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r, setup = run.rows, run.setup
    fig, ax = plt.subplots(4, 1, figsize=(9, 12), gridspec_kw={"height_ratios": [1.4, 1, 1, 1.2]})
    a = ax[0]
    for s in setup.world.segments:
        a.plot([s[0], s[2]], [s[1], s[3]], "k-", lw=2)
    posts = setup.world.doorposts()
    if len(posts):
        a.plot(posts[:, 0], posts[:, 1], "ks", ms=5)
    a.plot(r["x"], r["y"], "b-", lw=1.2, label="reference point")
    step = max(1, len(r["t"]) // 12)
    for i in range(0, len(r["t"]), step):
        poly = footprint_world(np.array([r["x"][i], r["y"][i], r["theta"][i]]), setup.robot.footprint.corners())
        a.fill(poly[:, 0], poly[:, 1], fc="none", ec="0.6", lw=0.6)
    a.set_aspect("equal")
    x0, x1 = np.min(r["x"]) - 1.0, np.max(r["x"]) + 1.5
    a.set_xlim(x0, x1)
    a.set_ylim(-setup.world.width / 2 - 0.8, setup.world.width / 2 + 0.3)
    a.set_title(f"{run.result['scenario']}  (task {run.result['task']}, mode {run.result['mode']}, "
                f"user {run.result['user']})")
    a.legend(loc="upper right", fontsize=8)
    t = r["t"]
    a = ax[1]
    if setup.scenario.task == "doorway_passing":
        a.plot(t, r["phi_d"], label="phi_d")
        a.plot(t, r["phi_star"], "--", label="phi_d*")
        a.plot(t, r["r"], label="r [m]")
        a.set_ylabel("doorpost")
    else:
        a.plot(t, r["x_f"], label="x_f")
        a.plot(t, r["theta_m"], label="theta_m [rad]")
        a.plot(t, r["h_xf"], ":", label="h_xf")
        a.plot(t, r["h_theta_m"], ":", label="h_theta_m")
        a.set_ylabel("features, activations")
    a.legend(fontsize=8, ncol=4)
    a = ax[2]
    a.plot(t, r["alpha_v"], label="alpha_v")
    a.plot(t, r["alpha_omega"], label="alpha_omega")
    if setup.scenario.task == "doorway_passing":
        a.plot(t, r["alpha_I"], ":", label="alpha_I")
        a.plot(t, r["alpha_L"], ":", label="alpha_L")
    a.plot(t, r["clearance"], "k--", lw=0.8, label="clearance [m]")
    a.set_ylabel("assistance")
    a.legend(fontsize=8, ncol=5)
    a = ax[3]
    a.plot(t, r["v"], "b-", label="v")
    a.plot(t, r["v_op"], "b:", label="v_op")
    a.plot(t, r["omega"], "r-", label="omega")
    a.plot(t, r["omega_op"], "r:", label="omega_op")
    a.set_xlabel("t [s]")
    a.set_ylabel("command")
    a.legend(fontsize=8, ncol=4)
    fig.tight_layout()
    path = out / "figure.png"
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_comparison(runs: dict[str, Run], out: Path) -> Path:
    """One scenario across modes: trajectories, assistance, v and omega against the user's, and
    the acceleration each mode asks for before the rate clamp against the bound (where an
    analytic blend needs clamping and a QP, which has the bound inside, does not)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(runs.values()))
    setup, dt = first.setup, first.setup.scenario.dt
    du = setup.robot.limits.du_max
    fig, ax = plt.subplots(5, 1, figsize=(9, 15), gridspec_kw={"height_ratios": [1.3, 1, 1, 1, 1.2]})
    for s in setup.world.segments:
        ax[0].plot([s[0], s[2]], [s[1], s[3]], "k-", lw=2)
    for name, run in runs.items():
        r = run.rows
        ax[0].plot(r["x"], r["y"], lw=1.2, label=name)
        ax[1].plot(r["t"], r["alpha_omega"], lw=1, label=f"{name} alpha_omega")
        ax[2].plot(r["t"], r["v"], lw=1, label=f"{name} v")
        ax[3].plot(r["t"], r["omega"], lw=1, label=f"{name} omega")
        acc = np.abs(np.diff(r["omega_blend"], prepend=r["omega_blend"][0])) / dt
        ax[4].plot(r["t"], acc, lw=1, label=f"{name} |d omega_blend/dt|")
    ax[2].plot(first.rows["t"], first.rows["v_op_raw"], "k:", lw=1, label="user v")
    ax[3].plot(first.rows["t"], first.rows["omega_op_raw"], "k:", lw=1, label="user omega")
    ax[4].axhline(du[1], color="r", ls="--", lw=1, label="rate bound")
    # a corridor is tens of metres long and under 3 m wide: equal axes would flatten the paths
    ax[0].set_ylim(-setup.world.width / 2 - 0.1, setup.world.width / 2 + 0.1)
    ax[0].set_xlabel("x [m]")
    ax[0].set_title(f"{first.result['scenario']}: modes compared (user {first.result['user']})")
    for a, lab in zip(ax, ["y [m]", "alpha_omega", "v [m/s]", "omega [rad/s]", "rad/s^2"]):
        a.set_ylabel(lab)
        a.legend(fontsize=7, ncol=3)
    ax[4].set_xlabel("t [s]")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "comparison.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
