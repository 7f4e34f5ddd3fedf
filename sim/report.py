"""Figures and result files of a run (docs/outputs.md describes the files): like the thesis's
figures, the map with the trajectory (and the people, O-spaces and meeting point of a group run),
then on one time axis the task's features, the activations and assistance, the clearances, and
v and omega sent against the user's command.

Colours name quantities, the same in every panel: the command sent is blue and solid, the user's
command orange and dashed (colour and line style both tell them apart)."""

from __future__ import annotations

import csv
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qpctl.fformation import BODY_RADIUS

from .geometry import footprint_world
from .humans import SOCIAL_COLUMNS, Crowd, target_meeting
from .intention import INTENT_COLUMNS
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
    extra = list(GROUP_COLUMNS) + [c for c in SOCIAL_COLUMNS if c not in GROUP_COLUMNS] + list(INTENT_COLUMNS)
    columns = list(COLUMNS) + [c for c in extra if c in run.rows]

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


SENT, USER = "tab:blue", "tab:orange"  # the command sent, the user's command
WALL, PERSON, OSPACE, MEETING, GOAL = "k", "tab:purple", "tab:green", "tab:red", "tab:red"
PREDICTED = "tab:olive"  # the predicted short-term goals and their confidence P_g
DANGER = "0.5"  # the distances d_A min and max of (7.8)
TIME_PANEL = 1.6  # in, the height of each time panel
WALL_NEAR = 3.0  # m: a group run's figure shows the wall clearance when it comes this close
FIG_WIDTH = 9.0  # in


@dataclass(frozen=True)
class People:
    """Where the people of a group run were at each tick, replayed from the scenario with the
    chair's recorded poses (walkers stop for the chair, so they need its path)."""

    tracks: np.ndarray  # (ticks, identities, 3): x, y, theta; NaN while a replayed person is absent
    o_spaces: list[tuple[np.ndarray, float]]  # each group's O-space at the start: centre, radius
    o_spaces_end: list[tuple[np.ndarray, float]]  # and at the end
    meeting: np.ndarray | None  # (3,) the first group's meeting pose at the end of the run (None: no group)


def replay_people(run: Run) -> People | None:
    """The people of ``run`` (None for a run without people), stepped as the runner steps them."""
    setup, r = run.setup, run.rows
    if not setup.people:
        return None
    scn = setup.scenario
    crowd = Crowd.from_spec([p.model_dump() for p in scn.world.people], [g.model_dump() for g in scn.world.groups],
                            setup.replay)
    corners = setup.robot.footprint.corners()
    poses = np.column_stack([r["x"], r["y"], r["theta"]])
    tracks, start = [], [(g.formation().o_center.copy(), g.formation().o_radius) for g in crowd.groups]
    for i in range(len(poses)):
        now = np.full((crowd.identities, 3), np.nan)  # by identity: NaN while absent (replayed people come and go)
        now[crowd.ids()] = crowd.poses()
        tracks.append(now)
        if i + 1 < len(poses):  # the runner steps the people with the pose after the tick
            crowd.step(scn.dt, footprint_world(poses[i + 1], corners))
    end = [(g.formation().o_center.copy(), g.formation().o_radius) for g in crowd.groups]
    meeting = (np.asarray(target_meeting(crowd, poses[-1], setup.laser[0], setup.robot.footprint).pose, dtype=float)
               if crowd.groups else None)
    return People(np.asarray(tracks), start, end, meeting)


def _goal(run: Run) -> np.ndarray | None:
    """The goal drawn on a navigation run's map (the runner's default when the scenario has none)."""
    scn = run.setup.scenario
    if scn.task != "navigation":
        return None
    return np.array(scn.user.goal if scn.user.goal is not None else (run.setup.world.length - 2.0, 0.0))


def _extent(run: Run, paths: dict[str, Run], people: People | None) -> tuple[np.ndarray, np.ndarray]:
    """The map's corners (x, y): every path, person, O-space, meeting point and goal, 1 m
    around, and both walls of a corridor."""
    pts = [np.column_stack([p.rows["x"], p.rows["y"]]) for p in paths.values()]
    if people is not None:
        xy = people.tracks[:, :, :2].reshape(-1, 2)
        pts.append(xy[np.isfinite(xy[:, 0])])
        if people.meeting is not None:
            pts.append(people.meeting[None, :2])
        pts += [c[None, :] + rad * np.array([[1, 1], [-1, -1]]) for c, rad in people.o_spaces + people.o_spaces_end]
    goal = _goal(run)
    if goal is not None:
        pts.append(goal[None, :])
    walls = np.asarray(run.setup.scenario.world.walls, dtype=float).reshape(-1, 4)
    pts.append(walls.reshape(-1, 2))  # the extra walls: a hallway beside the corridor
    pts = np.vstack(pts)
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    if people is None:
        half = run.setup.world.width / 2
        lo[1], hi[1] = min(lo[1], -half - 0.3), max(hi[1], half + 0.3)
    return lo, hi


def _map_height(lo: np.ndarray, hi: np.ndarray) -> float:
    """The map panel's height [in] at equal aspect in the figure's width (less the legend's),
    clipped: a corridor is long and narrow, a hall may be tall."""
    dx, dy = hi - lo
    return float(np.clip(0.7 * FIG_WIDTH * dy / dx, 0.6, 6.0)) + 0.7


def _draw_map(a, run: Run, paths: dict[str, Run], people: People | None, lo: np.ndarray, hi: np.ndarray) -> None:
    """Walls, doorposts, people, O-spaces, meeting point or goal, and each run's path, at equal
    aspect over ``lo``..``hi``."""
    from matplotlib.patches import Circle
    from matplotlib.ticker import MaxNLocator

    setup = run.setup
    for s in setup.world.segments:
        a.plot([s[0], s[2]], [s[1], s[3]], color=WALL, lw=2)
    a.plot([], [], color=WALL, lw=2, label="walls")
    posts = setup.world.doorposts()
    if len(posts):
        a.plot(posts[:, 0], posts[:, 1], "s", color=WALL, ms=5, label="doorposts")
    colours = [SENT] if len(paths) == 1 else [f"C{i}" for i in range(len(paths))]
    for (name, p), c in zip(paths.items(), colours):
        r = p.rows
        a.plot(r["x"], r["y"], color=c, lw=1.3, label=name)
        if len(paths) > 1:  # several runs' footprints would hide each other's paths
            continue
        step = max(1, len(r["t"]) // 12)
        for i in range(0, len(r["t"]), step):
            poly = footprint_world(np.array([r["x"][i], r["y"][i], r["theta"][i]]), setup.robot.footprint.corners())
            a.fill(poly[:, 0], poly[:, 1], fc="none", ec=c, lw=0.5, alpha=0.5)
    if people is not None:
        for k in range(people.tracks.shape[1]):
            tr = people.tracks[:, k]
            tr = tr[np.isfinite(tr[:, 0])]  # the ticks the person was there
            if not len(tr):
                continue
            if np.ptp(tr[:, 0]) + np.ptp(tr[:, 1]) > 1e-6:
                a.plot(tr[:, 0], tr[:, 1], ":", color=PERSON, lw=1)
            for pose, alpha in ((tr[0], 0.35), (tr[-1], 0.9)):
                a.add_patch(Circle(pose[:2], BODY_RADIUS, fc=PERSON, ec="none", alpha=alpha))
                a.arrow(pose[0], pose[1], 0.4 * np.cos(pose[2]), 0.4 * np.sin(pose[2]), color=PERSON, width=0.02)
        a.plot([], [], "o", color=PERSON, label="people (faint: at the start)")
        for (c0, r0), (c1, r1) in zip(people.o_spaces, people.o_spaces_end):
            a.add_patch(Circle(c1, r1, fc="none", ec=OSPACE, lw=1.2))
            if np.hypot(*(c1 - c0)) > 1e-6:  # a moving group: its O-space at the start, dashed
                a.add_patch(Circle(c0, r0, fc="none", ec=OSPACE, lw=0.8, ls="--"))
        if people.o_spaces:
            a.plot([], [], color=OSPACE, label="O-space")
        m = people.meeting
        if m is not None and run.setup.scenario.task == "group_joining":
            a.plot(m[0], m[1], "*", color=MEETING, ms=12, label="meeting point (at the end)")
            a.arrow(m[0], m[1], 0.5 * np.cos(m[2]), 0.5 * np.sin(m[2]), color=MEETING, width=0.02)
    if len(paths) == 1 and "goal_x" in run.rows:
        _draw_predictions(a, run.rows)
    goal = _goal(run)
    if goal is not None:
        a.plot(*goal, "x", color=GOAL, ms=10, mew=2, label="goal")
    a.set_xlim(lo[0], hi[0])
    a.set_ylim(lo[1], hi[1])
    a.set_aspect("equal", adjustable="box")
    a.xaxis.set_major_locator(MaxNLocator(nbins=12, steps=[1, 2, 5, 10]))
    half = setup.world.width / 2
    inside = max(hi[1], -lo[1]) - 1.0 <= half + 1e-9  # every point drawn (_extent: 1 m around) between the walls
    if people is None and not setup.scenario.world.walls and inside:
        # a corridor's map is too flat for more than its walls and centre line; one whose path
        # or goal leaves by a door gets the usual ticks
        a.set_yticks([-half, 0.0, half])
    else:
        a.yaxis.set_major_locator(MaxNLocator(nbins=8, steps=[1, 2, 5, 10]))
    a.tick_params(labelsize=8)
    a.set_xlabel("x [m]", fontsize=8)
    a.set_ylabel("y [m]", fontsize=8)
    _legend(a)


def _draw_predictions(a, r) -> None:
    """The predicted short-term goals: each new prediction (olive, hollow for a random goal,
    filled for a known one) joined to where the chair stood when it was made."""
    new = np.flatnonzero(np.asarray(r["goal_event"]) == "predicted")
    for known, marker, name in ((0.0, "o", "predicted goal (random)"), (1.0, "D", "predicted goal (known)")):
        k = new[np.asarray(r["goal_known"], dtype=float)[new] == known]
        if not k.size:
            continue
        for i in k:
            a.plot([r["x"][i], r["goal_x"][i]], [r["y"][i], r["goal_y"][i]], color=PREDICTED, lw=0.5, alpha=0.5)
        face = "none" if known == 0 else PREDICTED
        a.plot(r["goal_x"][k], r["goal_y"][k], marker, color=PREDICTED, ms=5, mfc=face, ls="none", label=name)


def _legend(a) -> None:
    """A legend outside the axes, on the right, where it hides no curve."""
    a.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7, frameon=False)


def _danger_band(a, d_min: float, d_max: float) -> None:
    """The interval [d_A min, d_A max] of (7.8), over which the assistance falls from 1 to 0: a
    grey band between dash-dotted edges, named in the legend. (A label at each edge collided
    with the other, with the curves or with the axes' top as each run's clearances set the
    scale.)"""
    from matplotlib.colors import to_rgba

    a.axhspan(d_min, d_max, fc=to_rgba(DANGER, 0.15), ec=DANGER, lw=0.8, ls="-.",
              label=f"d_A min to max: {d_min:g} to {d_max:g} m")


def _panels(run: Run) -> list[tuple[str, list[tuple[str, str, dict]]]]:
    """The time panels of a run's figure: (y label with unit, [(column, legend label, style)])."""
    task, r = run.setup.scenario.task, run.rows
    act = "activation, assistance [0-1]"
    user = dict(color=USER, ls="--", lw=1.2)
    sent = dict(color=SENT, ls="-", lw=1.4)
    panels: list = []
    if task == "doorway_passing":
        panels += [("phi_d [rad]", [("phi_d", "phi_d, doorpost bearing", dict(color="C2")),
                                    ("phi_star", "phi_d*, its target", dict(color="C3", ls="--"))]),
                   ("r [m]", [("r", "r measured", dict(color="C2")), ("r_true", "r true", dict(color="C3", ls="--"))]),
                   (act, [("alpha_v", "alpha_v", dict(color="C0")), ("alpha_omega", "alpha_omega", dict(color="C1")),
                          ("alpha_I", "alpha_I", dict(color="C4", ls=":")), ("alpha_L", "alpha_L", dict(color="C5", ls=":"))]),
                   ("clearance [m]", [("clearance", "footprint to walls and posts", dict(color="k")),
                                      ("door_clearance", "footprint to the door's posts", dict(color="C7", ls="--"))])]
    elif task == "group_joining":
        near_wall = float(np.min(r["clearance"])) < WALL_NEAR  # else the walls' curve flattens the others
        panels += [("distance [m]", [("meeting_error", "to the meeting point", dict(color="C3")),
                                     ("people_distance", "footprint to the nearest person", dict(color="C4")),
                                     ("o_space_clearance", "footprint to the O-space", dict(color="C2"))]
                    + ([("clearance", "footprint to the walls", dict(color="k", lw=0.8))] if near_wall else [])),
                   ("facing error [rad]", [("facing_error", "facing error", dict(color="C5"))])]
    else:
        panels += [("x_f [normalised image coord.]", [("x_f", "x_f", dict(color="C2"))]),
                   ("theta_m [rad]", [("theta_m", "theta_m", dict(color="C3"))]),
                   (act, [("alpha_v", "alpha_v", dict(color="C0")), ("alpha_omega", "alpha_omega", dict(color="C1")),
                          ("h_xf", "h(x_f), activation", dict(color="C2", ls=":")),
                          ("h_theta_m", "h(theta_m), activation", dict(color="C3", ls=":")),
                          ("goal_confidence", "P_g, goal confidence", dict(color=PREDICTED, ls="-.")),
                          ("goal_margin", "goal's posterior margin", dict(color=PREDICTED, ls=":"))]),
                   ("clearance [m]", [("clearance", "footprint to the walls", dict(color="k")),
                                      ("people_distance", "footprint to the nearest person", dict(color=PERSON))])]
    panels += [("v [m/s]", [("v_op_raw", "user's command", user), ("v", "command sent", sent)]),
               ("omega [rad/s]", [("omega_op_raw", "user's command", user), ("omega", "command sent", sent)])]
    return [(lab, [c for c in cols if c[0] in r]) for lab, cols in panels]


def plot(run: Run, out: Path) -> Path:
    """OUT/figure.png: the map, then the time panels of :func:`_panels` on one time axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r, setup = run.rows, run.setup
    panels = _panels(run)
    paths, people = {"path of the reference point": run}, replay_people(run)
    lo, hi = _extent(run, paths, people)
    heights = [_map_height(lo, hi)] + [TIME_PANEL] * len(panels)
    fig = plt.figure(figsize=(FIG_WIDTH, sum(heights) + 0.6), layout="constrained")
    grid = fig.add_gridspec(len(heights), 1, height_ratios=heights)
    _draw_map(fig.add_subplot(grid[0]), run, paths, people, lo, hi)
    fig.suptitle(f"{run.result['scenario']}  (task {run.result['task']}, mode {run.result['mode']}, "
                 f"user {run.result['user']})", fontsize=10)
    t, first = r["t"], None
    for k, (label, cols) in enumerate(panels):
        a = fig.add_subplot(grid[k + 1], sharex=first)
        first = first or a
        for col, name, style in cols:
            a.plot(t, r[col], label=name, **{"lw": 1.1, **style})
        if label == "clearance [m]" and setup.scenario.task == "navigation":
            _danger_band(a, setup.controller.danger_min, setup.controller.danger_max)
        a.set_ylabel(label, fontsize=8)
        a.set_xlabel("t [s]", fontsize=8)
        a.set_xlim(0.0, float(t[-1]) if t[-1] > 0 else 1.0)
        a.grid(alpha=0.3)
        _legend(a)
    path = out / "figure.png"
    out.mkdir(parents=True, exist_ok=True)
    fig.align_ylabels()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_comparison(runs: dict[str, Run], out: Path) -> Path:
    """One scenario across modes (one colour per mode in every panel, the user's command black
    and dotted): paths, assistance, v and omega, and the turn-rate change each mode asks for
    before the rate clamp against the bound (where an analytic blend needs clamping and a QP,
    which has the bound inside, does not)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(runs.values()))
    setup, dt = first.setup, first.setup.scenario.dt
    du = setup.robot.limits.du_max
    labels = ["alpha_omega, assistance [0-1]", "v [m/s]", "omega [rad/s]", "|d omega_blend / dt| [rad/s^2]"]
    people = replay_people(first)
    lo, hi = _extent(first, runs, people)
    heights = [_map_height(lo, hi)] + [TIME_PANEL] * len(labels)
    fig = plt.figure(figsize=(FIG_WIDTH, sum(heights) + 0.6), layout="constrained")
    grid = fig.add_gridspec(len(heights), 1, height_ratios=heights)
    _draw_map(fig.add_subplot(grid[0]), first, runs, people, lo, hi)
    ax = [fig.add_subplot(grid[1])]
    ax += [fig.add_subplot(grid[k], sharex=ax[0]) for k in range(2, len(heights))]
    for i, (name, run) in enumerate(runs.items()):
        r, c = run.rows, f"C{i}"
        ax[0].plot(r["t"], r["alpha_omega"], color=c, lw=1, label=name)
        ax[1].plot(r["t"], r["v"], color=c, lw=1, label=name)
        ax[2].plot(r["t"], r["omega"], color=c, lw=1, label=name)
        ax[3].plot(r["t"], np.abs(np.diff(r["omega_blend"], prepend=r["omega_blend"][0])) / dt, color=c, lw=1, label=name)
    ax[1].plot(first.rows["t"], first.rows["v_op_raw"], "k:", lw=1.2, label="user's command")
    ax[2].plot(first.rows["t"], first.rows["omega_op_raw"], "k:", lw=1.2, label="user's command")
    ax[3].axhline(du[1], color="r", ls="--", lw=1, label="rate bound")
    fig.suptitle(f"{first.result['scenario']}: modes compared (user {first.result['user']}, seed "
                 f"{first.result['seed']})", fontsize=10)
    t_end = max(float(run.rows["t"][-1]) for run in runs.values())
    for a, lab in zip(ax, labels):
        a.set_ylabel(lab, fontsize=8)
        a.set_xlabel("t [s]", fontsize=8)
        a.set_xlim(0.0, t_end or 1.0)
        a.grid(alpha=0.3)
        _legend(a)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "comparison.png"
    fig.align_ylabels()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
