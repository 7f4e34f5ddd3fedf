"""A non-editable install runs a scenario outside the checkout: the config files are package data.

The wheel is built offline (no build isolation, no index) from a copy of the sources, unzipped,
and ``python -m sim.cli run`` is started from another directory with only the unzipped wheel
and the environment's site-packages (for the dependencies) on the path.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
import setuptools

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "qpctl", "perception", "planners", "sim")


def _can_build_wheels() -> bool:
    # setuptools >= 70.1 has bdist_wheel; older ones need the wheel package
    version = tuple(int(x) for x in setuptools.__version__.split(".")[:2] if x.isdigit())
    return version >= (70, 1) or importlib.util.find_spec("wheel") is not None


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The unzipped wheel: what `pip install .` puts in site-packages."""
    if not _can_build_wheels():
        pytest.skip("building a wheel offline needs setuptools >= 70.1 or the wheel package")
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    for name in SOURCES:  # a copy: the build writes build/ and *.egg-info beside the sources
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            src.mkdir(exist_ok=True)
            shutil.copy2(path, src / name)
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "--no-build-isolation",
                           "-q", "-w", str(tmp / "dist")], cwd=src, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    (wheel,) = (tmp / "dist").glob("*.whl")
    site = tmp / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    return site


def _run(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    # the unzipped wheel first, then the environment's site-packages for numpy, pydantic, ...
    # (its editable finder comes after the path entries, so `sim` is the wheel's)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONPATH"] = os.pathsep.join([str(site), sysconfig.get_paths()["purelib"]])
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_the_wheel_holds_every_config_file(installed):
    shipped = sorted(p.relative_to(installed / "sim").as_posix() for p in (installed / "sim" / "configs").rglob("*.yaml"))
    ours = sorted(p.relative_to(REPO / "sim").as_posix() for p in (REPO / "sim" / "configs").rglob("*.yaml"))
    assert shipped == ours and "configs/scenarios/assisted_corridor_drift.yaml" in shipped


@pytest.mark.parametrize("scenario", ["assisted_corridor_drift", "configs/scenarios/assisted_corridor_drift.yaml"])
def test_an_installed_package_runs_a_built_in_scenario_from_another_directory(installed, tmp_path, scenario):
    where = _run(installed, tmp_path, "-c", "import qpctl, sim.config as c; print(qpctl.__file__); print(c.CONFIGS)")
    assert where.returncode == 0, where.stderr
    assert all(Path(line).is_relative_to(installed) for line in where.stdout.split()), where.stdout
    out = tmp_path / "out"
    proc = _run(installed, tmp_path, "-m", "sim.cli", "run", scenario, "--out", str(out), "--no-figure")
    assert proc.returncode == 0, proc.stderr
    result = json.loads((out / "result.json").read_text())
    assert result["metrics"]["reached_goal"] is True
    assert (out / "trajectory.csv").exists()
