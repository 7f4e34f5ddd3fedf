"""Tests for the ``asc`` command line (sim/cli.py), through typer's CliRunner on ``sim.cli.app``.

sim/cli.py has no ``if __name__ == "__main__"`` block, so ``python -m sim.cli`` would not run the
app; the console script itself is not used either (CI installs another virtualenv). CliRunner
runs the same ``app`` object the ``asc`` entry point names.

The contract is docs/outputs.md (files and keys written by ``asc run``) and the rule that
errors a user can cause end in one clear line and exit status 2, never a traceback.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from sim.cli import app

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "configs" / "scenarios" / "assisted_corridor_drift.yaml"
PNG = b"\x89PNG\r\n\x1a\n"
COLUMNS = "t,x,y,theta,v,omega,v_op,omega_op,alpha_v,alpha_omega".split(",")
METRICS = ("collisions", "social_encroachments", "user_exertion", "reached_goal", "time_to_goal",
           "min_clearance", "bound_violations", "solve_time_us")


def scenario_data(**changes) -> dict:
    data = yaml.safe_load(SCENARIO.read_text())
    data["duration"] = 5.0
    # the robot config path is relative to the repository; make it absolute for a copy elsewhere
    data["robot"]["config"] = str(REPO / data["robot"]["config"])
    for key, value in changes.items():
        data[key] = value
    return data


def write_scenario(tmp_path: Path, data: dict, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def invoke(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


def _strict_json(text: str):
    def no_constant(name):
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=no_constant)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("run")
    path = write_scenario(tmp, scenario_data())
    out = tmp / "out"
    res = invoke("run", path, "--out", out)
    return res, out


def test_run_exits_0(short_run):
    res, out = short_run
    assert res.exit_code == 0, res.output
    assert res.exception is None
    summary = _strict_json(res.stdout.strip().splitlines()[-1])
    assert summary["scenario"] == "assisted_corridor_drift" and summary["mode"] == "analytic"


def test_run_writes_result_json(short_run):
    _, out = short_run
    result = _strict_json((out / "result.json").read_text())  # no NaN / Infinity in the file
    for key in ("scenario", "mode", "seed", "final_pose", "metrics", "faults"):
        assert key in result, key
    assert result["scenario"] == "assisted_corridor_drift"
    assert result["mode"] == "analytic" and result["seed"] == 0
    assert len(result["final_pose"]) == 3 and all(isinstance(v, float) for v in result["final_pose"])
    m = result["metrics"]
    for key in METRICS:
        assert key in m, key
    assert isinstance(m["collisions"], int) and m["collisions"] >= 0
    assert isinstance(m["social_encroachments"], int) and m["social_encroachments"] >= 0
    assert isinstance(m["reached_goal"], bool)
    assert m["user_exertion"] >= 0.0
    assert m["time_to_goal"] is None or m["time_to_goal"] >= 0.0
    assert set(m["solve_time_us"]) >= {"median", "p99"}
    assert 0.0 < m["solve_time_us"]["median"] <= m["solve_time_us"]["p99"]
    # level 0 of the QP form is never left, and the assisted chair does not touch the wall
    assert m["bound_violations"] == 0
    assert m["collisions"] == 0 and m["min_clearance"] > 0.0
    assert isinstance(result["faults"], dict)
    assert not [f for f in result["faults"] if f.startswith(("internal_error", "qp_"))]


def test_run_writes_trajectory_csv(short_run):
    _, out = short_run
    text = (out / "trajectory.csv").read_text()
    rows = list(csv.reader(text.splitlines()))
    header, body = rows[0], rows[1:]
    for col in COLUMNS:
        assert col in header, col
    assert len(body) == round(5.0 / 0.05) + 1  # one row per tick, t = 0 .. duration
    assert all(len(r) == len(header) for r in body)
    bad = re.compile(r"^[+-]?(nan|inf|infinity)$", re.IGNORECASE)
    assert not any(bad.match(cell.strip()) for r in body for cell in r), "NaN/inf text in trajectory.csv"
    idx = {c: header.index(c) for c in COLUMNS}
    ts = [float(r[idx["t"]]) for r in body]
    assert ts[0] == 0.0 and all(b > a for a, b in zip(ts, ts[1:]))
    for r in body:
        for c in COLUMNS:
            float(r[idx[c]])  # every contract column has a number on every row
        assert 0.0 <= float(r[idx["alpha_v"]]) <= 1.0 and 0.0 <= float(r[idx["alpha_omega"]]) <= 1.0


def test_run_writes_figure_png(short_run):
    _, out = short_run
    data = (out / "figure.png").read_bytes()
    assert data.startswith(PNG) and len(data) > len(PNG) + 100


def test_mode_and_seed_override_the_scenario(tmp_path):
    path = write_scenario(tmp_path, scenario_data())
    out = tmp_path / "out"
    res = invoke("run", path, "--mode", "none", "--seed", "7", "--out", out, "--no-figure")
    assert res.exit_code == 0, res.output
    result = _strict_json((out / "result.json").read_text())
    assert result["mode"] == "none" and result["seed"] == 7
    assert not (out / "figure.png").exists()
    # mode none: the chair does what the (limited) user asks, no assistance applied
    rows = list(csv.DictReader((out / "trajectory.csv").read_text().splitlines()))
    assert all(float(r["alpha_v"]) == 0.0 and float(r["alpha_omega"]) == 0.0 for r in rows)
    assert all(r["v"] == r["v_op"] and r["omega"] == r["omega_op"] for r in rows)


def test_mode_override_changes_the_run(tmp_path):
    path = write_scenario(tmp_path, scenario_data())
    a, b = tmp_path / "a", tmp_path / "b"
    assert invoke("run", path, "--out", a, "--no-figure").exit_code == 0
    assert invoke("run", path, "--mode", "autonomous", "--out", b, "--no-figure").exit_code == 0
    ra, rb = (_strict_json((d / "result.json").read_text()) for d in (a, b))
    assert ra["mode"] == "analytic" and rb["mode"] == "autonomous"
    assert ra["final_pose"] != rb["final_pose"]


# -- errors a user can cause: exit 2, one line, no traceback -------------------------------------
def assert_user_error(res, out: Path, *words: str) -> None:
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    assert isinstance(res.exception, SystemExit), repr(res.exception)
    assert "Traceback" not in res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error:")
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not (out / "result.json").exists()


def test_missing_scenario_file(tmp_path):
    out = tmp_path / "out"
    assert_user_error(invoke("run", tmp_path / "no_such.yaml", "--out", out), out, "not found")


def test_invalid_yaml(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nworld: {corridor: [1, 2\n")
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out, "YAML")


def test_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out)


@pytest.mark.parametrize(
    "change, word",
    [
        ({"colour": "red"}, "colour"),  # unknown top-level key
        ({"world": {"corridor": {"widht": 1.8}}}, "widht"),  # unknown nested key
        ({"dt": -0.05}, "dt"),  # negative control period
        ({"dt": 0.0}, "dt"),
        ({"duration": -1.0}, "duration"),
        ({"mode": "nonsense"}, "mode"),  # unknown mode in the file
        ({"mode": "analytic_uniform"}, "analytic_uniform"),  # a navigation mode, not a corridor one
        ({"task": "flying"}, "task"),
        ({"task": "doorway_passing"}, "door"),  # doorway task in a corridor without doors
        ({"duration": float("nan")}, "duration"),  # NaN would reach the loop
        ({"world": {"people": [{"pose": [3.0, 0.0, 0.0]}]}}, "group_joining"),  # people are not simulated here
        ({"task": "group_joining", "mode": "autonomous",
          "world": {"groups": [{"members": [[5.0, 5.0, 0.0], [5.0, 5.0, 3.0]]}]}}, "same place"),
        ({"task": "group_joining", "mode": "autonomous",
          "world": {"groups": [{"members": [[5.0, 5.0, 0.0], [6.0, 5.0, 3.1]]}],
                    "people": [{"path": [[0.0, 0.0], [0.0, 0.0], [3.0, 0.0]]}]}}, "repeat"),
    ],
)
def test_bad_scenario_values(tmp_path, change, word):
    path = write_scenario(tmp_path, scenario_data(**change))
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out, word)


def test_calibration_error_on_unknown_camera_role(tmp_path):
    data = scenario_data()
    data["robot"]["calibration_error"] = {"rear_camera": {"h": 0.02}}
    path = write_scenario(tmp_path, data)
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out, "rear_camera")


def test_missing_robot_config(tmp_path):
    data = scenario_data()
    data["robot"]["config"] = str(tmp_path / "no_robot.yaml")
    path = write_scenario(tmp_path, data)
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out, "not found")


# Regression: at e08386d, sim/runner.py prepare() re-validated the --mode/--seed override with
# Scenario.model_validate, whose pydantic ValidationError is not a ConfigError, so sim/cli.py run()
# let it through: exit status 1 and a traceback instead of exit 2 and one line.
@pytest.mark.parametrize("mode", ["nonsense", "analytic_uniform"])
def test_bad_mode_option(tmp_path, mode):
    # an unknown mode, and a mode that corridor_following does not accept
    path = write_scenario(tmp_path, scenario_data())
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--mode", mode, "--out", out), out, mode)


@pytest.fixture
def bench_dir(tmp_path, monkeypatch):
    """A bench/ of three scripts: one that prints its JSON object, one that fails, and a helper
    (no __main__ block) that is not a benchmark."""
    import sim.cli

    (tmp_path / "ok.py").write_text('import json, os\nif __name__ == "__main__":\n'
                                    '    print("warming up")\n'
                                    '    print(json.dumps({"benchmark": "ok", "blas": os.environ["OPENBLAS_NUM_THREADS"]}))\n')
    (tmp_path / "bad.py").write_text('import sys\nif __name__ == "__main__":\n    print("boom", file=sys.stderr)\n'
                                     '    sys.exit(3)\n')
    (tmp_path / "helper.py").write_text("X = 1\n")
    (tmp_path / "nan.py").write_text("if __name__ == '__main__':\n    print('{\"x\": NaN}')\n")
    (tmp_path / "chatty.py").write_text("import json, warnings\nif __name__ == '__main__':\n"
                                        "    print(json.dumps({'benchmark': 'chatty'}))\n    print('done')\n"
                                        "    warnings.warn('unrelated')\n")
    monkeypatch.setattr(sim.cli, "BENCH", tmp_path)
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    return tmp_path


def test_bench_prints_each_benchmarks_json_object_on_one_line(bench_dir):
    res = invoke("bench", "ok")
    assert res.exit_code == 0, res.output
    assert [_strict_json(ln) for ln in res.stdout.splitlines()] == [{"benchmark": "ok", "blas": "1"}]


def test_bench_runs_every_benchmark_and_reports_a_failure(bench_dir):
    res = invoke("bench")
    assert res.exit_code == 1
    # a line after the JSON object does not hide it; the helper is not run
    assert [_strict_json(ln)["benchmark"] for ln in res.stdout.splitlines()] == ["chatty", "ok"]
    assert res.stderr.strip().splitlines() == ["error: benchmark bad (exit 3): boom",
                                               "error: benchmark nan (exit 0): no JSON object in its output"]


@pytest.mark.parametrize("where", ["unknown name", "no bench folder"])
def test_bench_bad_input(bench_dir, monkeypatch, tmp_path, where):
    import sim.cli

    if where == "no bench folder":
        monkeypatch.setattr(sim.cli, "BENCH", tmp_path / "missing")
        assert_user_error(invoke("bench"), tmp_path, "source checkout")
    else:
        assert_user_error(invoke("bench", "helper"), tmp_path, "'helper'", "bad, chatty, nan, ok")


# -- files that are not scenarios, options out of range, impossible starts ------------------------
@pytest.mark.parametrize("content", [bytes(range(256)) * 4, PNG + b"\x00\x00\x00\rIHDR" + bytes(200)],
                         ids=["binary", "png"])
def test_a_scenario_that_is_not_yaml_text(tmp_path, content):
    path = tmp_path / "scenario.yaml"
    path.write_bytes(content)
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out, "not YAML text")


def test_a_scenario_that_is_a_folder(tmp_path):
    out = tmp_path / "out"
    assert_user_error(invoke("run", tmp_path, "--out", out), out, "folder")


@pytest.mark.parametrize("args, word", [(("--seed", "-1"), "--seed"), (("--seed", "abc"), "--seed"),
                                        (("--no-such-option",), "no-such-option")])
def test_bad_options_are_one_line(tmp_path, args, word):
    path = write_scenario(tmp_path, scenario_data())
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, *args, "--out", out), out, word)


def test_a_negative_seed_in_the_file(tmp_path):
    path = write_scenario(tmp_path, scenario_data(seed=-1))
    out = tmp_path / "out"
    assert_user_error(invoke("run", path, "--out", out), out, "seed")


def test_compare_bad_trials_is_one_line(tmp_path):
    out = tmp_path / "out"
    assert_user_error(invoke("compare", write_scenario(tmp_path, scenario_data()), "--trials", "0", "--out", out),
                      out, "--trials")


def group_data(start, **world) -> dict:
    return scenario_data(task="group_joining", mode="autonomous",
                         world={"corridor": {"width": 30.0, "length": 40.0},
                                "groups": [{"members": [[19.5, 0.0, 1.5708], [20.5, 0.0, 1.5708]]}], **world},
                         robot={"config": str(REPO / "configs/robots/wheelchair.yaml"), "start": start})


@pytest.mark.parametrize("data, words", [
    (scenario_data(robot={"config": str(REPO / "configs/robots/wheelchair.yaml"), "start": [1.0, 1.2, 0.0]}),
     ("robot.start", "not inside the corridor")),  # the reference point inside the wall
    (scenario_data(robot={"config": str(REPO / "configs/robots/wheelchair.yaml"), "start": [1.0, 0.7, 0.0]}),
     ("robot.start", "overlaps the wall")),  # the footprint's side through the wall
    (scenario_data(robot={"config": str(REPO / "configs/robots/wheelchair.yaml"), "start": [2.0, 0.0, 1.5708]},
                   world={"walls": [[1.0, 0.5, 3.0, 0.5]]}),
     ("robot.start", "overlaps the wall")),  # an extra wall segment across the footprint
    (group_data([20.0, 0.5, 0.0]), ("robot.start", "world.groups.0.members.0")),
    (group_data([15.0, 3.0, 0.0], people=[{"pose": [15.3, 3.0, 0.0]}]), ("robot.start", "world.people.0")),
    (group_data([15.0, 3.0, 0.0], people=[{"path": [[14.8, 3.2], [10.0, 3.2]]}]), ("robot.start", "world.people.0")),
], ids=["point_in_wall", "footprint_in_wall", "footprint_across_extra_wall", "group_member", "person", "walker"])
def test_an_impossible_start_is_refused_at_load(tmp_path, data, words):
    out = tmp_path / "out"
    assert_user_error(invoke("run", write_scenario(tmp_path, data), "--out", out), out, *words)


def test_every_builtin_scenario_starts_clear():
    from sim.config import _resolve, builtin_scenarios, load_scenario
    from sim.runner import prepare

    for name in builtin_scenarios():
        scn, base = load_scenario(name)
        if scn.world.replay is not None and not _resolve(scn.world.replay.data, base).is_dir():
            continue  # a recording this checkout does not have (tests/test_replayed.py runs it where it is)
        prepare(scn, base)  # raises ConfigError on a bad start


# -- what the command line tells about itself -----------------------------------------------------
def test_version():
    from importlib.metadata import version

    res = invoke("--version")
    assert res.exit_code == 0 and res.stdout.strip().endswith(version("assistive-shared-control"))


def test_list_names_every_task_mode_and_scenario():
    from qpctl.controller import TASK_MODES
    from sim.config import builtin_scenarios

    res = invoke("list")
    assert res.exit_code == 0, res.output
    for task, modes in TASK_MODES.items():
        assert f"  {task}: {', '.join(modes)}" in res.stdout
    for name in builtin_scenarios():
        assert re.search(rf"^  {name} +\w+, \w+$", res.stdout, re.MULTILINE), name
    assert "robot models (robot.model): unicycle, omnidirectional;" in res.stdout


def test_list_reads_the_modes_from_the_controller(monkeypatch):
    import qpctl.controller

    monkeypatch.setattr(qpctl.controller, "TASK_MODES", {"corridor_following": {"none": object(), "new_mode": object()}})
    assert "corridor_following: none, new_mode" in invoke("list").stdout
    monkeypatch.delattr(qpctl.controller, "TASK_MODES")
    res = invoke("list")
    assert res.exit_code == 0 and "lists no modes" in res.stdout


def test_mode_help_lists_the_modes():
    from qpctl.controller import TASK_MODES

    text = " ".join(invoke("run", "--help").stdout.replace("│", " ").split())
    for modes in TASK_MODES.values():
        for m in modes:
            assert m in text, m


def test_a_builtin_scenario_runs_by_name(tmp_path):
    res = invoke("run", "corridor_3_2_4_case1", "--out", tmp_path, "--no-figure")
    assert res.exit_code == 0, res.output
    assert _strict_json((tmp_path / "result.json").read_text())["scenario"] == "corridor_3_2_4_case1"


# -- asc perceive: image sizes, read from the header before decoding ------------------------------
def png_header(width: int, height: int) -> bytes:
    """A PNG whose header says ``width`` x ``height`` and whose pixels are missing: decoding it
    would fail, so a refusal that names the size was made from the header alone."""
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    return (PNG + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00")) + chunk(b"IEND", b""))


def camera_file(tmp_path: Path, width: int, height: int) -> Path:
    path = tmp_path / f"camera_{width}x{height}.yaml"
    path.write_text(yaml.safe_dump({"width": width, "height": height, "fx": width * 0.7, "fy": width * 0.7,
                                    "cx": width / 2, "cy": height / 2, "h": 0.8}))
    return path


@pytest.mark.parametrize("size, words", [((8000, 8000), ("8000 x 8000", "4096 x 4096")),
                                         ((40000, 40000), ("decompression bomb",))])
def test_perceive_refuses_a_huge_image_from_its_header(tmp_path, size, words):
    import time

    image = tmp_path / "huge.png"
    image.write_bytes(png_header(*size))
    t0 = time.perf_counter()
    res = invoke("perceive", image, "--camera", camera_file(tmp_path, *size))
    assert time.perf_counter() - t0 < 2.0
    assert_user_error(res, tmp_path, "huge.png", *words)


def test_perceive_refuses_an_image_far_smaller_than_the_camera(tmp_path):
    import cv2
    import numpy as np

    image = tmp_path / "tiny.png"
    cv2.imwrite(str(image), np.zeros((1, 1, 3), np.uint8))
    res = invoke("perceive", image, "--camera", camera_file(tmp_path, 640, 480))
    assert_user_error(res, tmp_path, "tiny.png", "1 x 1", "far smaller", "640 x 480")


def test_perceive_takes_a_half_size_image(tmp_path):
    import cv2
    import numpy as np

    image = tmp_path / "half.png"
    cv2.imwrite(str(image), np.full((240, 320, 3), 128, np.uint8))
    res = invoke("perceive", image, "--camera", camera_file(tmp_path, 640, 480), "--json")
    assert res.exit_code == 0, res.output
    assert _strict_json(res.stdout.strip())["valid"] is False  # a blank image has no corridor


def test_perceive_camera_file_that_is_binary(tmp_path):
    cam = tmp_path / "camera.yaml"
    cam.write_bytes(bytes(range(256)))
    assert_user_error(invoke("perceive", tmp_path / "x.png", "--camera", cam), tmp_path, "camera.yaml", "not YAML text")


# -- robot.model: the bases a floor-plan world carries ---------------------------------------------
NAVIGATION = REPO / "configs" / "scenarios" / "navigation_weak_right.yaml"


def _navigation(tmp_path: Path, model: str, mode: str = "qp", task: str = "navigation") -> Path:
    data = yaml.safe_load(NAVIGATION.read_text())
    data.update(duration=8.0, task=task, mode=mode)
    data["robot"]["model"] = model
    if task != "navigation":
        data["user"] = {"model": "ideal"}
    return write_scenario(tmp_path, data, f"{model}_{mode}.yaml")


@pytest.mark.parametrize("mode", ["qp", "qp_linear"])
def test_an_omnidirectional_base_drives_as_the_wheelchair_when_nobody_asks_for_vy(tmp_path, mode):
    """The user and the route follower give (forward, turn), mapped by the base's D to
    (vx, 0, omega); with no barrier asking to slide, its exact flow is the unicycle's arc, so
    the whole run equals the wheelchair's, with a vy column of zeros."""
    runs = {}
    for model in ("unicycle", "omnidirectional"):
        out = tmp_path / model
        res = invoke("run", _navigation(tmp_path, model, mode), "--out", out, "--no-figure")
        assert res.exit_code == 0, res.output
        runs[model] = list(csv.DictReader((out / "trajectory.csv").read_text().splitlines()))
        assert _strict_json((out / "result.json").read_text())["metrics"]["bound_violations"] == 0
    uni, omni = runs["unicycle"], runs["omnidirectional"]
    assert len(uni) == len(omni) and all(float(r["vy"]) == 0.0 for r in omni + uni)
    for a, b in zip(uni, omni):
        for key in ("x", "y", "theta", "v", "omega", "alpha_v", "alpha_omega"):
            assert abs(float(a[key]) - float(b[key])) <= 1e-9, key


def test_a_model_the_world_cannot_carry_is_one_line(tmp_path):
    out = tmp_path / "out"
    assert_user_error(invoke("run", _navigation(tmp_path, "planar_arm"), "--out", out), out, "robot", "model")


def test_a_mode_written_for_the_wheelchair_refuses_another_base_in_one_line(tmp_path):
    out = tmp_path / "out"
    path = _navigation(tmp_path, "omnidirectional", "qp", task="corridor_following")
    assert_user_error(invoke("run", path, "--out", out), out, "robot.model", "is for unicycle, not omnidirectional")
