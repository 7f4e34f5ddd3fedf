"""What a user reads without the source: docs/outputs.md names every field of result.json and
compare.json and every column of trajectory.csv; the figures label every axis with its unit,
share one time axis, draw the people of a group run; ``asc compare`` names its aggregates."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sim.cli import app
from sim.config import SCENARIOS

REPO = Path(__file__).resolve().parents[1]
DOCS = (REPO / "docs" / "outputs.md").read_text()
# one run of each task, cut short (the keys do not depend on the length)
SHORT = {"assisted_corridor_drift": 3.0, "doorway_4_2_3_case1": 3.0, "navigation_weak_right": 3.0,
         "group_walkers": 6.0, "intent_hallway": 3.0}


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def short_copy(tmp: Path, name: str, duration: float) -> Path:
    data = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    data["duration"] = duration
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("outputs")
    out = {}
    for name, duration in SHORT.items():
        res = invoke("run", short_copy(tmp, name, duration), "--out", tmp / name, "--no-figure")
        assert res.exit_code == 0, res.output
        out[name] = tmp / name
    return out


def documented(key: str) -> bool:
    """``key`` appears in docs/outputs.md as code, alone or in a list like `z_error`, `x_error`."""
    return f"`{key}`" in DOCS


def keys(obj, prefix: str = "") -> set[str]:
    found = set()
    for k, v in obj.items():
        found.add(k)
        if isinstance(v, dict) and k not in ("metrics", "faults"):
            found |= {f"{k}.{sub}" for sub in v}
        elif k == "metrics":
            found |= keys(v)
    return found


@pytest.mark.parametrize("name", list(SHORT))
def test_every_result_field_is_documented(runs, name):
    result = json.loads((runs[name] / "result.json").read_text())
    for key in keys(result):
        head, _, sub = key.partition(".")
        assert documented(head), key
        if sub:  # {median, p99} and {v, omega}: named in the field's row
            row = next(line for line in DOCS.splitlines() if line.startswith(f"| `{head}`"))
            assert sub in row, key


@pytest.mark.parametrize("name", list(SHORT))
def test_every_trajectory_column_is_documented_with_a_unit(runs, name):
    header = next(csv.reader((runs[name] / "trajectory.csv").open()))
    rows = {line.split("|")[1].strip(): line for line in DOCS.splitlines() if line.startswith("| `")}
    for column in header:
        row = next((line for cell, line in rows.items() if f"`{column}`" in cell), None)
        assert row is not None, column
        assert len(row.split("|")[2].strip()) > 0, f"{column}: no unit cell"


def test_docs_stand_alone():
    readme = (REPO / "README.md").read_text()
    assert "shared/" not in readme
    for link in re.findall(r"\]\(([^)#]+)\)", readme):
        assert (REPO / link).exists(), link


def test_user_exertion_is_in_radians_for_every_user():
    from sim.metrics import speed_gap, user_exertion

    rows = {"v_int": np.array([0.4, 0.4]), "v": np.array([0.3, 0.4]),
            "omega_int": np.array([-0.3, 0.2]), "omega": np.array([-0.1, 0.2])}
    # the weak-right user: only the turn below omega_th counts, 0.2 rad/s over 1 tick of 0.5 s
    assert user_exertion("weak_right", {"omega_th": -0.1}, rows, 0.5) == pytest.approx(0.1)
    # any other user: the turn-rate gap alone, never the speed gap (metres)
    assert user_exertion("drift", {}, rows, 0.5) == pytest.approx(0.1)
    assert speed_gap(rows, 0.5) == pytest.approx(0.05)


# -- figures ----------------------------------------------------------------------------------
@pytest.fixture
def figures(monkeypatch):
    """The figures ``plot`` and ``plot_comparison`` save, kept open for inspection."""
    from matplotlib.figure import Figure

    saved = []
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: saved.append(fig))
    return saved


def check_axes(fig, n_maps: int = 1) -> None:
    axes = fig.axes
    for a in axes:
        for label in (a.get_xlabel(), a.get_ylabel()):
            assert re.search(r"\[.+\]", label), f"no unit in {label!r}"
    the_map, panels = axes[0], axes[n_maps:]
    assert the_map.get_aspect() == 1.0  # equal aspect
    assert the_map.get_xlabel() == "x [m]" and the_map.get_ylabel() == "y [m]"
    assert all(a.get_xlabel() == "t [s]" for a in panels)
    assert len({a.get_xlim() for a in panels}) == 1  # one time axis
    shared = panels[0].get_shared_x_axes()
    assert all(shared.joined(panels[0], a) for a in panels) and not shared.joined(panels[0], the_map)


def test_run_figure_axes(tmp_path, figures):
    from sim.report import plot
    from sim.runner import run_variant

    run = run_variant(short_copy(tmp_path, "navigation_weak_right", 2.0))
    plot(run, tmp_path)
    (fig,) = figures
    check_axes(fig)
    v, omega = fig.axes[-2:]
    for a in (v, omega):  # the user's command and the command sent: other colour and other style
        user, sent = (next(ln for ln in a.get_lines() if ln.get_label() == lab) for lab in ("user's command", "command sent"))
        assert user.get_color() != sent.get_color() and user.get_linestyle() != sent.get_linestyle()
    assert [ln.get_color() for ln in v.get_lines()] == [ln.get_color() for ln in omega.get_lines()]
    assert any(ln.get_label() == "goal" for ln in fig.axes[0].get_lines())
    clearance = next(a for a in fig.axes if a.get_ylabel() == "clearance [m]")
    c = run.setup.controller  # d_A min and max of (7.8), named in the legend where no curve hides them
    named = " ".join(t.get_text() for t in clearance.get_legend().get_texts())
    assert f"{c.danger_min:g} to {c.danger_max:g} m" in named


def test_intention_figure_draws_the_predicted_goals_and_p_g(tmp_path, figures):
    from sim.report import plot
    from sim.runner import run_variant

    run = run_variant(short_copy(tmp_path, "intent_hallway", 6.0))
    plot(run, tmp_path)
    (fig,) = figures
    check_axes(fig)
    the_map = fig.axes[0]
    new = run.rows["goal_event"] == "predicted"
    drawn = [ln for ln in the_map.get_lines() if ln.get_label().startswith("predicted goal")]
    assert sum(len(ln.get_xdata()) for ln in drawn) == int(new.sum()) > 0
    np.testing.assert_allclose(np.sort(np.concatenate([ln.get_xdata() for ln in drawn])),
                               np.sort(run.rows["goal_x"][new]))
    assert any(ln.get_label() == "people (faint: at the start)" for ln in the_map.get_lines())
    p_g = next(ln for a in fig.axes[1:] for ln in a.get_lines() if ln.get_label() == "P_g, goal confidence")
    np.testing.assert_array_equal(p_g.get_ydata(), run.rows["goal_confidence"])


def test_group_figure_draws_people_o_space_and_meeting_point(tmp_path, figures):
    from matplotlib.patches import Circle

    from sim.report import plot
    from sim.runner import run_variant

    run = run_variant(short_copy(tmp_path, "group_pair", 2.0))
    plot(run, tmp_path)
    (fig,) = figures
    check_axes(fig)
    the_map = fig.axes[0]
    labels = {ln.get_label() for ln in the_map.get_lines()}
    assert {"O-space", "meeting point (at the end)"} <= labels
    assert sum(isinstance(p, Circle) for p in the_map.patches) >= 3  # two people and the O-space


def test_replayed_people_are_where_the_runner_had_them(tmp_path):
    from qpctl.fformation import BODY_RADIUS
    from sim.humans import footprint_distance
    from sim.report import replay_people
    from sim.runner import run_variant

    run = run_variant(short_copy(tmp_path, "group_walkers", 6.0))
    people = replay_people(run)
    r = run.rows
    for i in range(0, len(r["t"]), 10):
        pose = np.array([r["x"][i], r["y"][i], r["theta"][i]])
        d = footprint_distance(pose, run.setup.robot.footprint, people.tracks[i][:, :2]).min() - BODY_RADIUS
        assert d == pytest.approx(r["people_distance"][i], abs=1e-9)


def test_a_run_without_people_draws_none():
    """Every navigation run has a laser (its walls barrier): that is no reason to draw people."""
    from sim.config import Scenario, load_scenario, validate
    from sim.report import replay_people
    from sim.runner import prepare, simulate

    scn, base = load_scenario("door_riskrrt")
    setup = prepare(validate(Scenario, {**scn.model_dump(mode="json"), "planner": None, "duration": 1.0}, "s"), base)
    assert setup.laser is not None and replay_people(simulate(setup)) is None


# -- asc compare -------------------------------------------------------------------------------
def test_compare_names_its_aggregates(tmp_path, figures):
    path = short_copy(tmp_path, "assisted_corridor_drift", 2.0)
    res = invoke("compare", path, "--modes", "none,analytic", "--trials", "2", "--out", tmp_path)
    assert res.exit_code == 0, res.output
    lines = [json.loads(line) for line in res.stdout.strip().splitlines()]
    assert [line["mode"] for line in lines] == ["none", "analytic"]
    data = json.loads((tmp_path / "compare.json").read_text())
    assert data["trials"] == 2 and len(data["modes"]["none"]) == 2
    for line in lines:
        assert line["trials"] == 2
        for key in set(line) - {"mode", "trials"}:
            assert re.search(r"_(total|min|mean|trials)$", key) or key == "trials_with_collision", key
            assert documented(key), key
    rows = data["modes"]["analytic"]
    agg = data["summary"]["analytic"]
    assert agg["collisions_total"] == sum(r["collisions"] for r in rows)
    assert agg["min_clearance_min"] == min(r["min_clearance"] for r in rows)
    (fig,) = figures
    check_axes(fig)


def test_compare_no_figure(tmp_path):
    path = short_copy(tmp_path, "assisted_corridor_drift", 1.0)
    res = invoke("compare", path, "--modes", "none", "--out", tmp_path, "--no-figure")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "compare.json").exists() and not (tmp_path / "comparison.png").exists()


# -- figures a user can read: no text on another --------------------------------------------
# a short run of each task, in two of its modes (the comparison figure draws both)
FIGURE_RUNS = {"assisted_corridor_drift": ("analytic", "qp"), "doorway_4_2_3_case1": ("analytic", "qp"),
               "navigation_weak_right": ("analytic", "none"), "door_riskrrt": ("qp", "autonomous"),
               "intent_hallway": ("analytic", "qp"), "group_walkers": ("qp", "autonomous")}


@pytest.fixture(scope="module")
def mode_runs():
    from sim.config import Scenario, load_scenario, validate
    from sim.runner import prepare, simulate

    out = {}
    for name, modes in FIGURE_RUNS.items():
        scn, base = load_scenario(name)
        scn = validate(Scenario, {**scn.model_dump(mode="json"), "duration": 2.0}, name)
        out[name] = {m: simulate(prepare(scn, base, m, 0)) for m in modes}
    return out


def test_the_overlap_check_finds_texts_on_texts_and_on_legends():
    """The check on a figure drawn to overlap: two annotations on one point, a figure text over a
    legend; and not a legend's texts on their own box, nor texts apart."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from figure_text import drawn_items, outside, overlaps

    fig = Figure(figsize=(4, 3))
    a = fig.add_subplot()
    a.plot([0, 1], [0, 1], label="a line")
    a.plot([0, 1], [1, 0], label="another line")
    legend = a.legend(loc="upper left")
    a.annotate("one", (0.5, 0.5))
    a.annotate("two", (0.5, 0.5))
    a.annotate("apart", (0.9, 0.1))
    FigureCanvasAgg(fig).draw()  # where the legend is, in figure pixels
    box = legend.get_window_extent()
    fig.text(box.x1 - 5, box.y0 + 5, "on the legend", transform=None)
    fig.text(1.01, 0.5, "cut off")
    items = drawn_items(fig)
    found = overlaps(items)
    assert any("'one'" in f and "'two'" in f for f in found)
    assert any("'on the legend'" in f and "legend box" in f for f in found)
    assert not any("'apart'" in f for f in found)
    assert not any("'a line'" in f and "legend box" in f for f in found)
    assert outside(fig, items) == ["figure text 'cut off' leaves the figure"]


def check_text(fig) -> None:
    """No text of ``fig`` on another or on another axes' legend, none cut off by the figure's
    edge, and the map drawn at equal aspect (metres per pixel the same in x and y)."""
    from figure_text import drawn_items, outside, overlaps

    items = drawn_items(fig)
    names = " ".join(it.name for it in items)
    for kind in ("axes 0 (y [m]) x tick label", "axes 0 (y [m]) y tick label", "legend text", "figure text"):
        assert kind in names, f"no {kind} drawn: the check would see nothing"
    problems = overlaps(items) + outside(fig, items)
    assert not problems, "\n".join(problems)
    the_map = fig.axes[0]
    (x0, x1), (y0, y1) = the_map.get_xlim(), the_map.get_ylim()
    box = the_map.bbox
    assert box.width / (x1 - x0) == pytest.approx(box.height / (y1 - y0), rel=1e-3)


@pytest.mark.parametrize("name", list(FIGURE_RUNS))
def test_run_figure_text_does_not_overlap(mode_runs, name, figures, tmp_path):
    from sim.report import plot

    plot(next(iter(mode_runs[name].values())), tmp_path)
    (fig,) = figures
    check_axes(fig)
    check_text(fig)


@pytest.mark.parametrize("name", list(FIGURE_RUNS))
def test_comparison_figure_text_does_not_overlap(mode_runs, name, figures, tmp_path):
    from sim.report import plot_comparison

    plot_comparison(mode_runs[name], tmp_path)
    (fig,) = figures
    check_axes(fig)
    check_text(fig)


def test_a_map_that_leaves_the_corridor_has_ticks_beyond_its_walls(mode_runs, figures, tmp_path):
    """door_riskrrt's goal is 1.5 m beyond the door: the map's y ticks reach it (they were the
    corridor's walls and centre line alone, -0.9, 0, 0.9, over a map down to -3.4 m)."""
    from sim.report import plot

    run = mode_runs["door_riskrrt"]["qp"]
    plot(run, tmp_path)
    (fig,) = figures
    the_map = fig.axes[0]
    lo, hi = the_map.get_ylim()
    ticks = [t for t in the_map.get_yticks() if lo <= t <= hi]
    assert min(ticks) < -run.setup.world.width / 2 - 1.0
