#!/usr/bin/env python
"""Mutation score of one module against one test file, measured reproducibly with mutmut 3.

    python scripts/mutation_score.py qpctl/activation.py tests/test_activation.py [--max-children 2]

What it does:

1. copies the repository (sources, tests, pyproject, configs; not .venv, .git, out/, caches or an
   old mutants/ folder) into a fresh temporary directory, so mutmut never writes into the working
   tree;
2. appends a ``[tool.mutmut]`` table to the copy's pyproject.toml that mutates only MODULE
   (``only_mutate``; its whole top-level package is copied so the package imports from the copy)
   and runs only TESTS (``pytest_add_cli_args_test_selection``); every other top-level entry of
   the copy goes in ``also_copy`` so no test can import the live working tree through the
   editable install;
3. runs ``python -m mutmut run`` there with ``HYPOTHESIS_EXPLORE`` unset, so tests/conftest.py
   loads the Hypothesis ``ci`` profile (derandomised, hence no example database, so one mutant's failing
   examples cannot be replayed against another and two runs see the same examples), and
   ``PYTHONHASHSEED=0``;
4. reads mutmut's result file (``mutants/MODULE.meta``) and prints one JSON object: module,
   tests, mutmut version, counts per status, the equivalent mutants excluded (listed below, with
   reasons), the score ``killed / (total - excluded equivalents)`` and the surviving mutants.

Needs mutmut 3.x importable by the interpreter running this script (it is a test-time tool, not
a runtime dependency: ``pip install "mutmut>=3.10,<4"``). ``--show`` prints the diff of every
surviving mutant to stderr; ``--keep`` keeps the temporary copy for ``mutmut show`` and the log.

Mutant names (``qpctl.activation.x_ramp__mutmut_7``) number the mutations of one function in
source order, so editing a function renumbers its mutants: the script reports an excluded
equivalent that no longer exists, or that is no longer a survivor, under ``stale_equivalents``,
and the list below must then be revisited by reading ``--show`` output.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# Not copied: environments, VCS data, outputs and caches.
IGNORE = (
    ".venv",
    "venv",
    ".git",
    "out",
    "mutants",
    "__pycache__",
    ".hypothesis",
    ".pytest_cache",
    ".mypy_cache",
    ".ruff_cache",
    "*.egg-info",
    "build",
    "dist",
    "*.pyc",
)

# module -> mutant name -> why the mutant cannot change behaviour. Name them sparingly: a mutant
# belongs here only if no input, valid or invalid, can tell it from the original.
# Names are those of mutmut 3.10.0 on the sources of this commit; see stale_equivalents.
EQUIVALENT: dict[str, dict[str, str]] = {
    "qpctl/activation.py": {
        "qpctl.activation.x_danger_activation_printed__mutmut_41": (
            "d <= d_max -> d < d_max: at d = d_max the middle branch is 1 + cos(pi/2) = 1.0 "
            "exactly in float64, the same as the default 1.0 the mutant falls through to"
        ),
        "qpctl.activation.x_group_bearing_activation_printed__mutmut_39": (
            "x < x_min -> x <= x_min in the second case: x = x_min is taken by the first case "
            "(x_min <= x <= x_max, non-empty since x_min < x_max), which np.select tries first"
        ),
        "qpctl.activation.x_group_bearing_activation_printed__mutmut_44": (
            "x <= -x_min -> x <= +x_min in the third case: the added x in (-x_min, x_min] is "
            "already taken by the second case, or by the first at x = x_min"
        ),
        "qpctl.activation.x_group_distance_activation_printed__mutmut_56": (
            "default=0.0 removed: np.select's default is 0, and the float choices keep the "
            "result float64"
        ),
        "qpctl.activation.x_group_distance_activation_printed__mutmut_64": (
            "z < 2 z_min/3 -> z <= 2 z_min/3 in the second case: z = 2 z_min/3 is taken by the "
            "first case (non-empty since 2 z_min/3 < z_max is validated)"
        ),
    },
    "qpctl/inverse.py": {
        "qpctl.inverse.x__pinv__mutmut_7": (
            "full_matrices=False -> None: numpy's svd only tests its truth value "
            "(numpy/linalg/_linalg.py: `if full_matrices:`), and None is false"
        ),
        "qpctl.inverse.x_subsets__mutmut_8": (
            "weights > 0 -> >= 0 in the fractional set: zero activations are enumerated too, but "
            "every subset picking one has weight exactly 0 and is skipped, and the others get a "
            "factor 1 - 0 = 1; same results and same pseudo-inverses, only more loop iterations"
        ),
        "qpctl.inverse.x_subsets__mutmut_24": (
            "pick -> its complement: the same 2^m subsets with the same weights, enumerated in "
            "reverse order; the sum differs only by floating-point reassociation"
        ),
        "qpctl.inverse.x_continuous_pinv_projected__mutmut_26": (
            "clip(p, 0, 1) -> clip(p, None, 1): negative eigenvalues are then set to 0 by "
            "p[p <= EIG_SNAP] = 0, as clipping would have done"
        ),
        "qpctl.inverse.x_continuous_pinv_projected__mutmut_27": (
            "clip(p, 0, 1) -> clip(p, 0, None): eigenvalues above 1 are then set to 1 by "
            "p[p >= 1 - EIG_SNAP] = 1, as clipping would have done"
        ),
        "qpctl.inverse.x_continuous_pinv_projected__mutmut_32": (
            "clip(p, 0, 1) -> clip(p, 0, 2): eigenvalues above 1 are then set to 1 by "
            "p[p >= 1 - EIG_SNAP] = 1, as clipping would have done"
        ),
        "qpctl.inverse.x_continuous_pinv_projected__mutmut_33": (
            "p[p <= EIG_SNAP] = 0 -> = None, i.e. NaN: subsets() puts an index in no subset "
            "unless its weight is 1 or in (0, 1), so NaN is treated exactly like 0"
        ),
    },
    "qpctl/hqp.py": {
        "qpctl.hqp.x__level_problem__mutmut_121": '"ij,ij->i" -> "IJ,IJ->I": einsum labels are any letters, the same row-wise dot product',
        "qpctl.hqp.x__level_problem__mutmut_34": (
            "k = 0 if diagonal ... -> always count_nonzero(l != h): a diagonal is passed only for a "
            "level _separable accepted, all of whose rows have l == h, so the count is 0 anyway"
        ),
        "qpctl.hqp.x__solve__mutmut_30": (
            "daqp -> the other branch, which only adds filters for SparseConversionWarning and "
            "UserWarning: qpsolvers emits neither for daqp (its one warning needs a warm start, "
            "which daqp is never given: SolverSpec.warm_start False)"
        ),
        "qpctl.hqp.x__solve__mutmut_31": "as x__solve__mutmut_30 (daqp -> the other branch)",
        "qpctl.hqp.x__solve__mutmut_32": (
            "proxqp -> the other branch, which only adds warning filters: qpsolvers' proxqp "
            "interface and proxsuite emit no Python warning"
        ),
        "qpctl.hqp.x__solve__mutmut_33": "as x__solve__mutmut_32 (proxqp -> the other branch)",
        "qpctl.hqp.x__solve__mutmut_72": (
            "asarray(sol.x, dtype=float) -> dtype=None: every solver's sol.x is already a float64 "
            "ndarray (a None is refused just above)"
        ),
        "qpctl.hqp.x__solve__mutmut_74": "as x__solve__mutmut_72 (the dtype argument dropped)",
        "qpctl.hqp.x_solve_hqp__mutmut_56": (
            "C0.shape[0] -> C0.shape[1] in `... and (C0 @ u > d0).any()`: with no coupled rows that "
            "test is empty, hence False, whatever the first operand"
        ),
        "qpctl.hqp.x__descend__mutmut_41": (
            "t = min(1.0, min(..., initial=1.0)) -> min(2.0, ...): the inner min starts at 1.0, "
            "so t is at most 1 either way"
        ),
        "qpctl.hqp.x__descend__mutmut_49": (
            "initial=1.0 -> 2.0 in t's inner min: the outer min(1.0, ...) caps it at 1 either way"
        ),
        "qpctl.hqp.x__into_box__mutmut_47": '"ij,ij->i" -> "IJ,IJ->I": the same row norms (as x__level_problem__mutmut_121)',
        "qpctl.hqp.x__into_box__mutmut_91": (
            "np.finfo(float) -> np.finfo(None): numpy reads None as float64, the same eps (with a "
            "DeprecationWarning only)"
        ),
        "qpctl.hqp.xǁ_Heldǁrows__mutmut_1": (
            "len(blocks) > 1 -> >= 1: concatenating a single block gives an equal array"
        ),
        "qpctl.hqp.xǁ_Heldǁrows__mutmut_2": (
            "len(blocks) > 1 -> > 2: blocks start at 1 and add_inequalities adds them two at a "
            "time, so there are never exactly 2"
        ),
    },
}


def mutmut_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mutmut")
    except PackageNotFoundError:
        sys.exit(f'mutmut is not installed for {sys.executable}; pip install "mutmut>=3.10,<4"')


def status_names() -> dict:
    # mutmut's own exit-code -> status table, so the counts here match `mutmut results`.
    from mutmut.stats import status_by_exit_code

    return status_by_exit_code


def copy_repository(dest: Path) -> None:
    shutil.copytree(REPO, dest, ignore=shutil.ignore_patterns(*IGNORE), symlinks=True)


def write_config(root: Path, module: str, tests: str) -> None:
    pyproject = root / "pyproject.toml"
    text = pyproject.read_text(encoding="utf-8")
    if "mutmut" in tomllib.loads(text).get("tool", {}):
        sys.exit("pyproject.toml already has a [tool.mutmut] table; this script writes its own")
    parts = Path(module).parts
    source = parts[0]  # the top-level package (or the module itself if it sits at the root)
    also_copy = sorted(
        p.name for p in root.iterdir() if p.name not in (source, "pyproject.toml", "tests")
    )
    table = {
        "source_paths": [source],
        "only_mutate": [module],
        "also_copy": also_copy,
        "pytest_add_cli_args_test_selection": [tests],
        # No cache directory, and no plugin autoload surprises from the host environment.
        "pytest_add_cli_args": ["-p", "no:cacheprovider"],
        "use_git_change_detection": False,
    }
    lines = ["", "", "# written by scripts/mutation_score.py", "[tool.mutmut]"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in table.items()]
    pyproject.write_text(text + "\n".join(lines) + "\n", encoding="utf-8")


def run_mutmut(root: Path, max_children: int, log: Path) -> int:
    env = {k: v for k, v in os.environ.items() if not k.startswith("COVERAGE_PROCESS")}
    env.update(CI="true", PYTHONHASHSEED="0", PYTHONDONTWRITEBYTECODE="1")
    env.pop("PYTHONPATH", None)
    env.pop("HYPOTHESIS_PROFILE", None)
    env.pop("HYPOTHESIS_EXPLORE", None)  # the derandomised profile: every mutant sees the same examples
    cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(max_children)]
    with open(log, "w", encoding="utf-8") as out:
        done = subprocess.run(cmd, cwd=root, env=env, stdout=out, stderr=subprocess.STDOUT)
    return done.returncode


def show(root: Path, name: str) -> str:
    env = dict(os.environ, CI="true")
    r = subprocess.run(
        [sys.executable, "-m", "mutmut", "show", name],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
    )
    return r.stdout + r.stderr


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("module", help="module to mutate, relative to the repository: qpctl/hqp.py")
    ap.add_argument("tests", help="the test file to run, e.g. tests/test_hqp.py")
    ap.add_argument(
        "--max-children",
        "-j",
        type=int,
        default=os.cpu_count() or 2,
        help="parallel mutant workers (default: number of CPUs)",
    )
    ap.add_argument("--show", action="store_true", help="print survivors' diffs to stderr")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copy")
    args = ap.parse_args(argv)

    module = Path(args.module).as_posix()
    tests = Path(args.tests).as_posix()
    for rel in (module, tests):
        if not (REPO / rel).is_file():
            sys.exit(f"{rel} is not a file of the repository {REPO}")
    if not module.endswith(".py"):
        sys.exit("module must be a .py file")
    version = mutmut_version()
    if not version.startswith("3."):
        sys.exit(f"this script targets mutmut 3.x, found {version}")

    tmp = Path(tempfile.mkdtemp(prefix="mutation-score-"))
    root = tmp / "repo"
    try:
        copy_repository(root)
        write_config(root, module, tests)
        log = tmp / "mutmut.log"
        rc = run_mutmut(root, args.max_children, log)
        meta = root / "mutants" / (module + ".meta")
        if rc != 0 or not meta.is_file():
            sys.stderr.write(log.read_text(encoding="utf-8", errors="replace")[-6000:])
            sys.stderr.write(f"\nmutmut run failed (exit code {rc}); log in {log}\n")
            args.keep = True
            return 1

        exit_codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        status_of = status_names()
        status = {name: status_of[code] for name, code in sorted(exit_codes.items())}
        counts: dict[str, int] = {}
        for s in status.values():
            counts[s] = counts.get(s, 0) + 1

        declared = EQUIVALENT.get(module, {})
        excluded = {n: r for n, r in declared.items() if status.get(n) == "survived"}
        stale = {n: status.get(n, "absent") for n in declared if n not in excluded}
        survivors = [n for n, s in status.items() if s == "survived" and n not in excluded]
        total = len(status)
        killed = counts.get("killed", 0)
        denominator = total - len(excluded)
        report = {
            "module": module,
            "tests": tests,
            "mutmut_version": version,
            "max_children": args.max_children,
            "hypothesis_profile": "ci",
            "total": total,
            "killed": killed,
            "survived": counts.get("survived", 0),
            "timeout": counts.get("timeout", 0),
            "suspicious": counts.get("suspicious", 0),
            "no_tests": counts.get("no tests", 0),
            "skipped": counts.get("skipped", 0),
            "other": {
                s: c
                for s, c in counts.items()
                if s not in ("killed", "survived", "timeout", "suspicious", "no tests", "skipped")
            },
            "excluded_equivalent": len(excluded),
            "equivalents": excluded,
            "stale_equivalents": stale,
            "score": round(killed / denominator, 4) if denominator else None,
            "surviving": survivors,
        }
        if args.show:
            odd = [n for n, s in status.items() if s not in ("killed", "survived")]
            for name in survivors + odd:
                sys.stderr.write(f"--- {name}: {status[name]}\n{show(root, name)}\n")
        print(json.dumps(report, indent=2))
        return 0
    finally:
        if args.keep:
            sys.stderr.write(f"kept the copy in {root}\n")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
