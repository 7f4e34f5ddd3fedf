"""The ``asc`` command line."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Optional

import typer

from .config import CONFIGS, ConfigError, load_scenario

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Assistive shared control: run scenarios.")

DEFAULT_SCENARIO = CONFIGS / "scenarios" / "assisted_corridor_drift.yaml"
BENCH = Path(__file__).resolve().parents[1] / "bench"  # in a source checkout, beside the packages


def _fail(msg: str) -> None:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(2)


@app.callback()
def main() -> None:
    """Assistive shared control (thesis chapters 3, 4 and 7)."""


@app.command()
def run(
    scenario: Path = typer.Argument(DEFAULT_SCENARIO, help="scenario YAML"),
    mode: Optional[str] = typer.Option(None, help="override the scenario's mode"),
    seed: Optional[int] = typer.Option(None, help="override the scenario's seed"),
    out: Path = typer.Option(Path("out"), help="output folder"),
    figure: bool = typer.Option(True, help="write figure.png"),
) -> None:
    """Run SCENARIO and write OUT/result.json, OUT/trajectory.csv and OUT/figure.png."""
    from rich.progress import Progress

    from .report import plot, write_result, write_trajectory
    from .runner import prepare, simulate

    try:
        scn, base = load_scenario(scenario)
        setup = prepare(scn, base, mode, seed)
    except ConfigError as exc:
        _fail(str(exc))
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
    scenario: Path = typer.Argument(DEFAULT_SCENARIO, help="scenario YAML"),
    modes: str = typer.Option("none,analytic,qp_projection,qp_interval", help="comma-separated modes"),
    trials: int = typer.Option(1, min=1, help="seeds 0..trials-1 per mode"),
    out: Path = typer.Option(Path("out/compare"), help="output folder"),
) -> None:
    """Run SCENARIO in several modes and seeds; write OUT/compare.json and OUT/comparison.png."""
    from .report import _atomic_write, plot_comparison
    from .runner import prepare, simulate

    names = [m.strip() for m in modes.split(",") if m.strip()]
    try:
        scn, base = load_scenario(scenario)
        setups = {m: [prepare(scn, base, m, seed) for seed in range(trials)] for m in names}
    except ConfigError as exc:
        _fail(str(exc))
    table, first = {}, {}
    for m, runs in setups.items():
        results = [simulate(s) for s in runs]
        first[m] = results[0]
        table[m] = [r.result["metrics"] for r in results]
    try:
        _atomic_write(out / "compare.json", lambda fh: json.dump(
            {"scenario": scn.name, "modes": table}, fh, indent=2, allow_nan=False, default=float))
        plot_comparison(first, out)
    except OSError as exc:
        _fail(f"cannot write results to {out}: {exc.strerror}")
    for m, rows in table.items():
        typer.echo(json.dumps({"mode": m, "collisions": sum(r["collisions"] for r in rows),
                               "min_clearance": round(min(r["min_clearance"] for r in rows), 4),
                               "clamped_ticks": sum(r["clamped_ticks"] for r in rows),
                               "bound_violations": sum(r["bound_violations"] for r in rows)}))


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

    try:
        cam = load_camera(camera)
    except ConfigError as exc:
        _fail(str(exc))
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
