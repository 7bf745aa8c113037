"""The paper's PWB QP of each bundled world (cells of the graph route, the first LP-feasible
number of segments per cell) solved by ProxSuite dense, ProxSuite sparse, OSQP and Clarabel at
the same absolute tolerance ``--eps``: times, ratios to ProxSuite, objective agreement; plus the
cost of the smoother's attempts (1, 2, 3 segments per cell)."""

from __future__ import annotations

import time

from common import bundled_worlds, fail, median, table
from problems import SOLVERS, quality, solve_with, world_problem

#: Two CSV files: the solver comparison and the smoother's attempts.
CSV = ("qp_solvers.csv", "qp_attempts.csv")


def _direct_columns(row: dict, qp, name: str, args, f_ref: float) -> None:
    """Time, status, iterations and quality of ``--qp-repeats`` direct solves by ``name``."""
    runs = [
        solve_with(name, qp, args.eps, warm=name.startswith("proxsuite"))
        for _ in range(args.qp_repeats)
    ]
    r0 = runs[-1]
    row[f"{name}_ms"] = 1e3 * median([r["time"] for r in runs])
    row[f"{name}_status"] = r0["status"]
    row[f"{name}_iter"] = r0["iterations"]
    row[f"{name}_res"], row[f"{name}_df"] = quality(qp, r0["x"], f_ref)
    if "warm_time" in r0:
        row[f"{name}_warm_ms"] = 1e3 * median([r["warm_time"] for r in runs])
        row[f"{name}_setup_ms"] = 1e3 * median([r["setup_time"] for r in runs])
        row[f"{name}_solve_ms"] = 1e3 * median([r["solve_time"] for r in runs])


def _library_column(row: dict, qp, backend: str, repeats: int) -> None:
    """The library's own path (with its residual check): ``solve_qp(qp, backend=...)``."""
    from hybridplan.smoothing.qp import solve_qp

    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        solve_qp(qp, backend=backend)
        ts.append(time.perf_counter() - t)
    row[f"lib_{backend}_ms"] = 1e3 * median(ts)


def _world_row(path, args) -> tuple[dict | None, list[dict]]:
    """The row of one world (None if its problem or reference solve failed) and its attempts."""
    from hybridplan.smoothing.qp import solve_qp

    try:
        w, cor, per_cell, prob, attempts = world_problem(path)
    except Exception as e:  # noqa: BLE001
        fail(f"qp problem of {path.stem}", e)
        return None, []
    qp = prob.qp
    try:
        f_ref = qp.objective(solve_qp(qp).x)
    except Exception as e:  # noqa: BLE001
        fail(f"reference solve {path.stem}", e)
        return None, attempts
    row = {"world": path.stem, "cells": len(cor), "per_cell": per_cell}
    row.update(n=qp.n, n_eq=qp.n_eq, n_in=qp.n_in, f_ref=f_ref)
    for name in SOLVERS:
        try:
            _direct_columns(row, qp, name, args, f_ref)
        except Exception as e:  # noqa: BLE001
            fail(f"{name} on {path.stem}", e)
    for be in ("auto", "clarabel"):
        try:
            _library_column(row, qp, be, args.qp_repeats)
        except Exception as e:  # noqa: BLE001
            fail(f"solve_qp(backend={be}) on {path.stem}", e)
    base = row.get("proxsuite-dense_ms")
    for name in SOLVERS:
        if base and f"{name}_ms" in row:
            row[f"{name}/pxd"] = row[f"{name}_ms"] / base
    return row, attempts


def _tables(rows: list[dict], attempts: list[dict], args) -> None:
    table(
        f"(b) PWB QP alone, eps_abs {args.eps:g}: set-up + solve [ms], median of {args.qp_repeats}",
        rows,
        ["world", "cells", "per_cell", "n", "n_eq", "n_in"]
        + [f"{s}_ms" for s in SOLVERS]
        + ["proxsuite-dense_warm_ms", "proxsuite-sparse_warm_ms", "lib_auto_ms", "lib_clarabel_ms"],
        ".3g",
    )
    table(
        "(b) ratios to ProxSuite dense (time / time of proxsuite-dense)",
        rows,
        ["world"] + [f"{s}/pxd" for s in SOLVERS],
        ".3g",
    )
    table(
        "(b) ProxSuite's own split (compute_timings) [ms]: set-up (preconditioner, first "
        "factorisation) and iterations",
        rows,
        ["world", "n"]
        + [
            f"proxsuite-{k}_{p}_ms" for k in ("dense", "sparse") for p in ("setup", "solve", "warm")
        ],
        ".3g",
    )
    table(
        "(b) status, iterations, max residual, |f - f_ref| / max(1, |f_ref|) "
        "(f_ref: the library's verified solve_qp)",
        rows,
        ["world", "f_ref"] + [f"{s}_{k}" for s in SOLVERS for k in ("status", "iter", "res", "df")],
        ".2g",
    )
    table(
        "(b) the smoother's attempts (solve_qp per number of segments per cell)",
        attempts,
        ["world", "per_cell", "n", "status", "solver", "solve_qp_ms", "tried"],
        ".3g",
    )


def run(args) -> dict[str, list[dict]]:
    """Solver comparison on the paper's QP of every bundled world; prints the tables (b).

    Returns ``{"qp_solvers.csv": rows, "qp_attempts.csv": attempts}``.
    """
    rows, attempts = [], []
    for path in bundled_worlds():
        row, att = _world_row(path, args)
        attempts += att
        if row is not None:
            rows.append(row)
    _tables(rows, attempts, args)
    return {CSV[0]: rows, CSV[1]: attempts}
