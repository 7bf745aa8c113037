"""Per-stage timings of :func:`hybridplan.solve` (route graph and ompl, tracking on) on every
bundled world: medians of ``--repeats`` runs after a warm-up one [ms]."""

from __future__ import annotations

import time

from common import bundled_worlds, fail, median, table

CSV = "stages.csv"
#: The pipeline's stages, in the order of the table; other timing keys follow, sorted.
STAGES = ("decompose", "route", "smooth", "verify", "timing", "tracking", "metrics", "total")
ROUTES = ("graph", "ompl")


def add_arguments(parser) -> None:
    """``--repeats``: solve() runs per world and route."""
    parser.add_argument("--repeats", type=int, default=7, help="solve() repeats per world/route")


def _warm_cases() -> list[dict]:
    """One case per bundled world and route, each solved once (lazy imports, caches)."""
    from hybridplan import load_world, solve

    cases = []
    for path in bundled_worlds():
        for route in ROUTES:
            try:
                w = load_world(path)
                solve(w, route=route, track=True)
                cases.append({"path": path, "route": route, "world": w, "runs": [], "wall": []})
            except Exception as e:  # noqa: BLE001
                fail(f"stages {path.stem} route={route}", e)
    return cases


def _run_round_robin(cases: list[dict], repeats: int) -> None:
    """Repeats taken round-robin over the worlds and routes: a slow spell of the machine
    spreads over all of them instead of one world's figures."""
    from hybridplan import solve

    for _ in range(repeats):
        for c in cases:
            try:
                t = time.perf_counter()
                res = solve(c["world"], route=c["route"], track=True, seed=0)
                c["wall"].append(time.perf_counter() - t)
                c["runs"].append(res)
            except Exception as e:  # noqa: BLE001
                fail(f"stages {c['path'].stem} route={c['route']}", e)


def _row(c: dict) -> dict:
    """Medians [ms] of one case's runs; sizes and status of its last run."""
    runs = c["runs"]
    res = runs[-1]
    row = {
        "world": c["path"].stem,
        "via": c["route"],
        "status": res.status,
        "cells": len(res.cells),
        "n_var": res.metrics.get("n_variables"),
        "solver": res.metrics.get("qp_solver"),
    }
    timed = {k for r in runs for k in r.metrics.get("timings", {})}
    for k in list(STAGES) + sorted(timed - set(STAGES)):
        row[k] = 1e3 * median([r.metrics.get("timings", {}).get(k) for r in runs])
    for k in ("qp_build_time", "qp_solve_time", "curvature_time"):
        if any(k in r.metrics for r in runs):
            row[k.replace("_time", "")] = 1e3 * median([r.metrics.get(k) for r in runs])
    row["wall"] = 1e3 * median(c["wall"])
    return row


def run(args) -> list[dict]:
    """Stage timings of every bundled world x route; prints table (a), returns its rows."""
    cases = _warm_cases()
    _run_round_robin(cases, args.repeats)
    rows = [_row(c) for c in cases if c["runs"]]
    extra = (*STAGES, "qp_build", "qp_solve", "curvature", "wall")
    cols = (
        ["world", "via", "status", "cells", "n_var"]
        + [c for c in extra if any(c in r for r in rows)]
        + ["solver"]
    )
    table(
        f"(a) hybridplan.solve stage timings [ms], median of {args.repeats}, track on",
        rows,
        cols,
        ".1f",
    )
    return rows
