"""Benchmark (not a test): the strict-priority QP against references it did not write, and
its constraint-satisfaction properties, on many random cases (default 100,000). Prints one
JSON object.

    python bench/qp_fuzz.py [N] [SEED] [--others M]
    python bench/qp_fuzz.py --replay I [I ...] [--seed SEED]


Cases come from ``tests/hqp_reference.random_case``: m in {2, 3, 6, 7, 12} commands, 1 to 4
levels of equality rows, interval rows or both, full or deficient rank, levels scaled over
four orders of magnitude, boxes far (inactive) or tight (active). Where every row is an
equality and the box is far (and does not bind it), the reference is the closed-form
elimination optimum; elsewhere
an independent cascade holding levels by elimination with other solvers (proxqp, then
clarabel, then daqp where the one before refuses a level; ``references`` counts each). ``wrong`` counts results marked optimal that are
lexicographically worse than the reference (``first_worse_level``: at a level, by more than
1e-6 of the residual plus 1e-9 of the level's scale s = sqrt(sum rho |a|^2) max(1, |u|), the
reference not worse above by more than rounding, read from the exact difference of the
objectives); ``wrong_at_1e-6_of_scale`` the same with 1e-6 s as the only tolerance (a
residual near 0 computed through a squared objective is known to sqrt(machine epsilon) s,
about 1.5e-8 s, in any QP solver); ``wrong_residual_form`` the count by residuals alone
(``lexicographically_worse``, the reference taken as not worse above within 1e-9 of its
residual: blind to a row the reference leaves unmet inside a level of large residual);
``not_optimal`` results whose status says a level was not solved (honest, not wrong). The
default solver runs on every case with its fallbacks, each solver alone on the first M
(default 20,000).

``--replay`` draws the same cases (seed 0 unless ``--seed``) and, for each case I listed (a
``default_wrong_cases`` entry), prints one JSON object: the default's status and residuals, and
per reference solver that solves it, f_ours - f_ref at each level in exact rational arithmetic
(``exact_objective``: no rounding, where ``first_worse_level`` reads a difference only to its
noise bound) and the judge's verdict.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from hqp_reference import (  # noqa: E402
    elimination_optimum, exact_objective, first_worse_level, level_scale, lexicographically_worse,
    random_case, reference_cascade,
)

from qpctl.hqp import DEFAULT_SOLVER, SOLVERS, solve_hqp  # noqa: E402
from qpctl.task import track  # noqa: E402

# the cascade's solvers in order, the next where one refuses a level (at the reference's 1e-12
# tolerances proxqp stops at its iteration limit and clarabel at "almost solved" on about 4 % of
# the cases); none is the default solver, so every reference is independent of it
REFERENCE_SOLVERS = ("proxqp", "clarabel", "daqp")


def judge(levels, lo, hi, kind):
    """(residuals, scales, u, who) of the reference for one case, or None when it fails."""
    u, res = elimination_optimum(levels, lo.size) if kind == "equality_free" else (None, None)
    who = "elimination"
    if u is None or np.any(u < lo) or np.any(u > hi):  # (a far box can still bind a huge optimum)
        for who in REFERENCE_SOLVERS:
            try:
                u, res = reference_cascade(levels, lo, hi, who)
                break
            except RuntimeError:
                continue
        else:
            return None
    return res, [level_scale(lv, u) for lv in levels], u, who


def properties(r, levels, lo, hi, rng, bad):
    """Level 0, priority against the levels alone, the user in full control, determinism."""
    if np.any(r.u < lo - 1e-9) or np.any(r.u > hi + 1e-9):
        bad["level0"] += 1
    v_op = rng.uniform(-2, 2, lo.size)
    if np.max(np.abs(solve_hqp([[track("user", v_op)]], lo, hi).u - np.clip(v_op, lo, hi))) > 1e-7:
        bad["user_full_control"] += 1
    if not np.array_equal(solve_hqp(levels, lo, hi).u, r.u):
        bad["determinism"] += 1


def replay(cases: list[int], seed: int) -> None:
    """The module docstring's ``--replay``: one JSON line per case."""
    rng = np.random.default_rng(seed)
    for i in range(max(cases) + 1):
        levels, lo, hi, kind = random_case(rng)
        if i not in cases:
            continue
        r = solve_hqp(levels, lo, hi)
        out = {"case": i, "kind": kind, "commands": int(lo.size), "levels": len(levels), "status": r.status,
               "residuals": [lv.residual for lv in r.levels], "references": {}}
        for who in REFERENCE_SOLVERS:
            try:
                u_ref, res = reference_cascade(levels, lo, hi, who)
            except RuntimeError as exc:
                out["references"][who] = str(exc)
                continue
            out["references"][who] = {
                "residuals": [float(x) for x in res],
                "exact_f_ours_minus_ref": [float(exact_objective(lv, r.u) - exact_objective(lv, u_ref)) for lv in levels],
                "first_worse_level": first_worse_level(levels, r.u, u_ref, [level_scale(lv, u_ref) for lv in levels])}
        print(json.dumps(out))


def main() -> None:
    if "--replay" in sys.argv:
        seed = int(sys.argv[sys.argv.index("--seed") + 1]) if "--seed" in sys.argv else 0
        listed = sys.argv[sys.argv.index("--replay") + 1:]
        cases = listed[:next((k for k, a in enumerate(listed) if a.startswith("--")), len(listed))]
        if not cases or not all(a.isdigit() for a in cases):
            print("qp_fuzz: --replay needs the case numbers (non-negative integers) to replay", file=sys.stderr)
            sys.exit(2)
        replay([int(a) for a in cases], seed)
        return
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 100_000
    seed = int(args[1]) if len(args) > 1 else 0
    others = int(sys.argv[sys.argv.index("--others") + 1]) if "--others" in sys.argv else 20_000
    rng = np.random.default_rng(seed)
    prop_rng = np.random.default_rng(seed + 1)
    keys = [f"{DEFAULT_SOLVER}+fallbacks"] + list(SOLVERS)
    count = {k: {"cases": 0, "wrong": 0, "wrong_at_1e-6_of_scale": 0, "wrong_residual_form": 0, "not_optimal": 0,
                 "fallbacks": 0} for k in keys}
    bad = {"level0": 0, "user_full_control": 0, "determinism": 0, "reference_failed": 0}
    kinds = {"equality_free": 0, "general": 0}
    references: dict[str, int] = {}
    wrong_cases: list[int] = []  # the default's wrong cases, to replay one: random_case after i draws
    t0 = time.perf_counter()
    for i in range(n):
        levels, lo, hi, kind = random_case(rng)
        ref = judge(levels, lo, hi, kind)
        if ref is None:
            bad["reference_failed"] += 1
            continue
        kinds[kind] += 1
        res, scales, u_ref, who = ref
        references[who] = references.get(who, 0) + 1
        for key in keys:
            if key in SOLVERS and i >= others:
                continue
            solver, fallback = (DEFAULT_SOLVER, None) if "+" in key else (key, ())
            r = solve_hqp(levels, lo, hi, solver, **({} if fallback is None else {"fallback": fallback}))
            c = count[key]
            c["cases"] += 1
            c["fallbacks"] += bool(r.fallbacks)
            if not r.ok:
                c["not_optimal"] += 1
            else:
                got = [lv.residual for lv in r.levels]
                wrong = first_worse_level(levels, r.u, u_ref, scales) is not None
                c["wrong"] += wrong
                if wrong and "+" in key:
                    wrong_cases.append(i)
                c["wrong_at_1e-6_of_scale"] += first_worse_level(levels, r.u, u_ref, scales, rtol=0.0, atol=1e-6) is not None
                c["wrong_residual_form"] += lexicographically_worse(got, res, scales) is not None
            if "+" in key and i % 10 == 0:
                properties(r, levels, lo, hi, prop_rng, bad)
    print(json.dumps({"benchmark": "qp_fuzz", "cases": n, "kinds": kinds, "references": references, "per_solver": count, "violations": bad,
                      "default_wrong_cases": wrong_cases[:100],
                      "seconds": round(time.perf_counter() - t0, 1)}))


if __name__ == "__main__":
    main()
