"""The PWB QP as :func:`hybridplan.solve` builds it (graph route, its safe regions, the first
segment counts): build and screened solve against full solves of the same QP (the library's,
ProxSuite dense/sparse, OSQP, Clarabel); ``--qp-repeats`` runs, ``--eps`` for the direct calls."""

from __future__ import annotations

import time

from common import bundled_worlds, fail, median, table
from problems import SOLVERS, pipeline_problem, quality, solve_with

CSV = "pwb_qp.csv"
TIMES = ("build", "solve", "total", "lib_full", *SOLVERS)


def _cases() -> list[dict]:
    """The pipeline's problem of every bundled world, built and solved once."""
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb

    cases = []
    for path in bundled_worlds():
        try:
            w, a, kw, kind = pipeline_problem(path)
            prob = build_pwb(*a, **kw)
            sol, _ = solve_pwb(prob)
            cases.append({"path": path, "a": a, "kw": kw, "kind": kind, "qp": prob.qp, "sol": sol})
        except Exception as e:  # noqa: BLE001
            fail(f"pwbqp on {path.stem}", e)
    return cases


def _measure_once(c: dict, tm: dict, eps: float) -> None:
    """One build + screened solve, one full library solve and one solve per direct backend."""
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb
    from hybridplan.smoothing.qp import solve_qp

    t = time.perf_counter()
    prob = build_pwb(*c["a"], **c["kw"])
    t1 = time.perf_counter()
    solve_pwb(prob)
    t2 = time.perf_counter()
    tm["build"].append(t1 - t)
    tm["solve"].append(t2 - t1)
    tm["total"].append(t2 - t)
    t = time.perf_counter()
    c["full"] = solve_qp(c["qp"])
    tm["lib_full"].append(time.perf_counter() - t)
    for name in SOLVERS:
        r = solve_with(name, c["qp"], eps)
        tm[name].append(r["time"])
        c[f"{name}_x"] = r["x"]


def _row(c: dict, tm: dict) -> dict:
    qp, sol = c["qp"], c["sol"]
    row = {
        "world": c["path"].stem,
        "corridor": c["kind"],
        "n": qp.n,
        "n_in": qp.n_in,
        "working": sol.info.get("working_rows"),
        "rounds": sol.info.get("rounds"),
        "solver": sol.solver,
        "build_ms": 1e3 * median(tm["build"]),
        "solve_ms": 1e3 * median(tm["solve"]),
        "build+solve_ms": 1e3 * median(tm["total"]),
        "lib_full_ms": 1e3 * median(tm["lib_full"]),
        "lib_full_solver": c["full"].solver if "full" in c else None,
    }
    f_ref = qp.objective(sol.x)
    for name in SOLVERS:
        row[f"{name}_ms"] = 1e3 * median(tm[name])
        row[f"{name}_df"] = quality(qp, c.get(f"{name}_x"), f_ref)[1]
        row[f"{name}/screened"] = row[f"{name}_ms"] / row["solve_ms"]
    row["lib_full/screened"] = row["lib_full_ms"] / row["solve_ms"]
    return row


def run(args) -> list[dict]:
    """Times of the pipeline's PWB QP per bundled world; prints the two tables (a)."""
    cases = _cases()
    # repeats round-robin over the worlds and solvers, so that a slow spell of the machine
    # spreads over all of them instead of one world's figures
    times = [{k: [] for k in TIMES} for _ in cases]
    for _ in range(args.qp_repeats):
        for c, tm in zip(cases, times, strict=True):
            try:
                _measure_once(c, tm, args.eps)
            except Exception as e:  # noqa: BLE001
                fail(f"pwbqp on {c['path'].stem}", e)
    rows = [_row(c, tm) for c, tm in zip(cases, times, strict=True)]
    table(
        f"(a) the pipeline's PWB QP: build + screened ProxSuite solve vs full solves [ms], "
        f"median of {args.qp_repeats} (eps_abs {args.eps:g} for the direct calls)",
        rows,
        ["world", "corridor", "n", "n_in", "working", "rounds", "build_ms", "solve_ms"]
        + ["build+solve_ms", "lib_full_ms", "lib_full_solver"]
        + [f"{s}_ms" for s in SOLVERS],
        ".3g",
    )
    table(
        "(a) ratios: full solve time / screened solve time; |f - f_screened| / max(1, |f|)",
        rows,
        ["world", "lib_full/screened"]
        + [f"{s}/screened" for s in SOLVERS]
        + [f"{s}_df" for s in SOLVERS],
        ".3g",
    )
    return rows
