"""The ``asc`` command line.

Every error a user can cause (a bad option, file or value) ends in one line on stderr,
``error: ...``, and exit status 2, never a traceback.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Optional

import typer
from typer.core import TyperGroup

from .config import BASE_MODELS, CONFIGS, ConfigError, Scenario, builtin_scenarios, load_scenario, scenario_path

DEFAULT_SCENARIO = CONFIGS / "scenarios" / "assisted_corridor_drift.yaml"
BENCH = Path(__file__).resolve().parents[1] / "bench"  # in a source checkout, beside the packages
DISTRIBUTION = "assistive-shared-control"


class _OneLineErrors(TyperGroup):
    """Usage errors (``--seed abc``, ``--trials 0``) as one ``error:`` line and exit status 2,
    like the errors of the commands themselves, instead of typer's framed block. A bare ``asc``
    still prints the help."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        argv = sys.argv[1:] if args is None else list(args)
        if not standalone_mode or not argv:
            return super().main(args=argv, prog_name=prog_name, complete_var=complete_var,
                                standalone_mode=standalone_mode, **extra)
        try:
            rc = super().main(args=argv, prog_name=prog_name, complete_var=complete_var,
                              standalone_mode=False, **extra)
        except typer.TyperException as exc:  # click's exceptions (typer vendors click)
            typer.echo(f"error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except typer.Abort:
            typer.echo("error: aborted", err=True)
            sys.exit(1)
        sys.exit(rc if isinstance(rc, int) else 0)


app = typer.Typer(cls=_OneLineErrors, add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Assistive shared control: run scenarios.")


def task_modes() -> dict[str, tuple[str, ...]]:
    """The modes of each task, as the controller module defines them (its ``TASK_MODES``:
    a mapping from task to its modes, a sequence or a registry keyed by mode name); empty when
    the controller names none, so that ``asc list`` and ``--help`` still work."""
    from qpctl import controller

    table = getattr(controller, "TASK_MODES", None)
    if not isinstance(table, Mapping):
        return {}
    return {str(task): tuple(str(m) for m in modes) for task, modes in table.items()}


def _modes_help(what: str) -> str:
    """``what``, then the modes of each task (an option's help)."""
    table = task_modes()
    if not table:
        return what
    return f"{what}; the modes of each task: " + "; ".join(f"{task}: {', '.join(modes)}" for task, modes in table.items())


def _fail(msg: str) -> None:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(2)


def _version() -> str:
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:  # imported from a checkout that was never installed
        return "unknown (not installed)"


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"asc ({DISTRIBUTION}) {_version()}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True,
                                 help="print the version and exit"),
) -> None:
    """Assistive shared control (thesis chapters 3, 4, 6 and 7)."""


SCENARIO_FILES = "a file the scenario names (robot, camera or sensor config)"


@contextmanager
def _config_errors(what: str = SCENARIO_FILES) -> Iterator[None]:
    """What reading and checking config files can raise, as one line and exit 2; ``what``
    names the files for a decoding error, whose message names none."""
    try:
        yield
    except ConfigError as exc:
        _fail(str(exc))
    except UnicodeDecodeError:
        _fail(f"{what} is not YAML text")
    except OSError as exc:
        _fail(f"cannot read {exc.filename or 'a config file'}: {exc.strerror or exc}")


def _load(scenario: Path) -> tuple[Scenario, Path]:
    """The scenario of the file (or built-in name) ``scenario``; anything but a readable YAML
    text file ends here with one line."""
    path = scenario_path(scenario)
    if path.is_dir():
        _fail(f"{path} is a folder, not a scenario file (asc list names the built-in scenarios)")
    if path.exists():
        try:
            path.read_bytes().decode("utf-8")
        except UnicodeDecodeError:
            _fail(f"{path} is not a scenario file: not YAML text (a binary file or an image?)")
        except OSError as exc:
            _fail(f"cannot read {path}: {exc.strerror}")
    with _config_errors():
        return load_scenario(path)


@app.command("list")
def list_() -> None:
    """The tasks, the modes of each, and the built-in scenarios (run them by name: asc run NAME)."""
    typer.echo("tasks and their modes (qpctl.controller):")
    for task, modes in (task_modes() or {"(the controller module lists no modes)": ()}).items():
        typer.echo(f"  {task}: {', '.join(modes)}")
    typer.echo(f"robot models (robot.model): {', '.join(BASE_MODELS)}; the non-unicycle ones run the modes "
               "written for any robot (configs/modes.yaml)")
    typer.echo("scenarios (task, default mode):")
    names = builtin_scenarios()
    width = max(map(len, names), default=0)
    for name in names:
        with _config_errors():
            scn, _ = load_scenario(name)
        typer.echo(f"  {name:<{width}}  {scn.task}, {scn.mode}")


@app.command()
def run(
    scenario: Path = typer.Argument(DEFAULT_SCENARIO, help="scenario YAML, or a built-in scenario's name (asc list)"),
    mode: Optional[str] = typer.Option(None, help=_modes_help("override the scenario's mode")),
    seed: Optional[int] = typer.Option(None, min=0, help="override the scenario's seed (a non-negative integer)"),
    out: Path = typer.Option(Path("out"), help="output folder"),
    figure: bool = typer.Option(True, help="write figure.png"),
) -> None:
    """Run SCENARIO and write OUT/result.json, OUT/trajectory.csv and OUT/figure.png
    (docs/outputs.md describes every field and column)."""
    from rich.progress import Progress

    from .report import plot, write_result, write_trajectory
    from .runner import prepare, simulate

    scn, base = _load(scenario)
    with _config_errors():
        setup = prepare(scn, base, mode, seed)
    with Progress(transient=True) as bar:
        task = bar.add_task(scn.name, total=scn.duration)
        result = simulate(setup, progress=lambda t: bar.update(task, completed=t))
    try:
        write_result(result, out)
        write_trajectory(result, out)
        if figure:
            plot(result, out)
    except OSError as exc:
        _fail(f"cannot write results to {out}: {exc.strerror}")
    m = result.result["metrics"]
    typer.echo(json.dumps({"scenario": scn.name, "mode": setup.scenario.mode, "collisions": m["collisions"],
                           "min_clearance": round(m["min_clearance"], 4), "bound_violations": m["bound_violations"],
                           "reached_goal": m["reached_goal"], "out": str(out)}))


@app.command()
def compare(
    scenario: Path = typer.Argument(DEFAULT_SCENARIO, help="scenario YAML, or a built-in scenario's name (asc list)"),
    modes: str = typer.Option("none,analytic,qp_projection,qp_interval", help=_modes_help("comma-separated modes")),
    trials: int = typer.Option(1, min=1, help="seeds 0..trials-1 per mode"),
    out: Path = typer.Option(Path("out/compare"), help="output folder"),
    figure: bool = typer.Option(True, help="write comparison.png"),
) -> None:
    """Run SCENARIO in several modes and seeds; write OUT/compare.json and OUT/comparison.png,
    and print one line per mode with the metrics aggregated over its trials (docs/outputs.md)."""
    from rich.progress import Progress

    from .metrics import aggregate
    from .report import _atomic_write, plot_comparison
    from .runner import prepare, simulate

    names = [m.strip() for m in modes.split(",") if m.strip()]
    if not names:
        _fail("--modes: name at least one mode")
    scn, base = _load(scenario)
    with _config_errors():
        setups = {m: [prepare(scn, base, m, seed) for seed in range(trials)] for m in names}
    table, first = {}, {}
    with Progress(transient=True) as bar:
        task = bar.add_task(f"{scn.name}: {len(names)} modes x {trials} trials", total=len(names) * trials * scn.duration)
        done = 0.0
        for m, runs in setups.items():
            results = []
            for s in runs:
                results.append(simulate(s, progress=lambda t: bar.update(task, completed=done + t)))
                done += scn.duration
            first[m] = results[0]
            table[m] = [r.result["metrics"] for r in results]
    summary = {m: aggregate(rows) for m, rows in table.items()}
    try:
        _atomic_write(out / "compare.json", lambda fh: json.dump(
            {"scenario": scn.name, "trials": trials, "summary": summary, "modes": table}, fh, indent=2,
            allow_nan=False, default=float))
        if figure:
            plot_comparison(first, out)
    except OSError as exc:
        _fail(f"cannot write results to {out}: {exc.strerror}")
    for m, agg in summary.items():
        typer.echo(json.dumps({"mode": m, **{k: round(v, 4) if isinstance(v, float) else v for k, v in agg.items()}}))


@app.command()
def perceive(
    images: list[Path] = typer.Argument(..., help="image files"),
    camera: Path = typer.Option(..., help="camera YAML (configs/cameras/*.yaml)"),
    as_json: bool = typer.Option(False, "--json", help="one JSON object per image and line"),
    overlay: Optional[Path] = typer.Option(None, help="write IMAGE-stem_overlay.png here (figures 3.4, 3.14)"),
    width: Optional[float] = typer.Option(None, min=0.01, help="known corridor width [m]: recovers a hidden boundary"),
) -> None:
    """Corridor (x_f, theta_m) and doorpost (phi_d, r) features of each image (3.2.1, 3.3.2).

    An image that cannot be read (or does not fit the camera) is reported in one line and the
    others are still processed; the exit status is then 2.
    """
    from .perceive import load_camera, perceive_file

    with _config_errors(f"camera file {camera}"):
        cam = load_camera(camera)
    failed = 0
    for path in images:
        try:
            row = perceive_file(path, cam, overlay, width)
        except (OSError, ValueError) as exc:
            failed += 1
            typer.echo(f"error: {path}: {exc}", err=True)
            continue
        if as_json:
            typer.echo(json.dumps(row, allow_nan=False))
        else:
            vp = "none" if row["vp_px"] is None else f"({row['vp_px'][0]:.1f}, {row['vp_px'][1]:.1f})"
            typer.echo(f"{path}: valid={row['valid']} vp={vp} x_f={row['x_f']} theta_m={row['theta_m']} "
                       f"doorposts={len(row['doorposts'])}")
    if failed:
        raise typer.Exit(2)


def _benchmarks() -> list[str]:
    """The scripts of BENCH that run as a benchmark (the others are their shared helpers)."""
    main = re.compile(r"""__name__\s*==\s*["']__main__["']""")
    return sorted(p.stem for p in BENCH.glob("*.py") if main.search(p.read_text()))


def _json_object(stdout: str) -> dict | None:
    """The last line of ``stdout`` that is a JSON object in standard JSON (no NaN), if any."""
    def refuse(name: str):
        raise ValueError(name)

    for line in reversed(stdout.strip().splitlines()):
        try:
            row = json.loads(line, parse_constant=refuse)
        except ValueError:
            continue
        if isinstance(row, dict):
            return row
    return None


@app.command()
def bench(names: Optional[list[str]] = typer.Argument(None, help="benchmarks (bench/NAME.py); all when none")) -> None:
    """Run the benchmarks of bench/, each in its own process, and print the JSON object each
    prints, one per line, with one BLAS thread unless OPENBLAS_NUM_THREADS says otherwise.
    Timings need a quiet machine; the exit status is 1 when a benchmark fails."""
    import subprocess
    import sys

    known = _benchmarks() if BENCH.is_dir() else []
    if not known:
        _fail(f"no benchmarks at {BENCH}: asc bench runs from a source checkout")
    unknown = [n for n in names or [] if n not in known]
    if unknown:
        _fail(f"unknown benchmark {unknown[0]!r}: choose from {', '.join(known)}")
    failed = False
    for name in names or known:
        proc = subprocess.run([sys.executable, f"{name}.py"], cwd=BENCH, capture_output=True, text=True,
                              check=False, env={"OPENBLAS_NUM_THREADS": "1", **os.environ})
        row = _json_object(proc.stdout) if proc.returncode == 0 else None
        if row is None:
            failed = True
            why = ("no JSON object in its output" if proc.returncode == 0
                   else (proc.stderr.strip().splitlines() or ["no message"])[-1])
            typer.echo(f"error: benchmark {name} (exit {proc.returncode}): {why}", err=True)
            continue
        typer.echo(json.dumps(row))
    if failed:
        raise typer.Exit(1)

if __name__ == "__main__":
    app()
