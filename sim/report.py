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
from .runner import COLUMNS, Run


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
    def write(fh):
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        n = len(run.rows["t"])
        for i in range(n):
            w.writerow([_fmt(run.rows[c][i]) for c in COLUMNS])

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
