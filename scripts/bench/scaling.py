"""Scaling: QP build and solve for about 10 ... 10000 cells (``corridor_world`` and
``field_world`` of :mod:`hybridplan.world.generators`), each solve in a subprocess with a
time-out.

Run as a script, this file is that subprocess: ``python scripts/bench/scaling.py NPZ SOLVER
[--eps EPS]`` solves one saved QP and prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import common  # noqa: F401  - sets OMP_NUM_THREADS before any solver loads
import numpy as np
import scipy.sparse as sp
from common import fail, median, table
from problems import csc, quality, solve_with

CSV = "scaling.csv"
WORLDS = ("corridor", "field")
SCALE_SOLVERS = (
    "banded",
    "clarabel",
    "clarabel-rel",
    "osqp",
    "proxsuite-sparse",
    "proxsuite-dense",
)
RATIO_KEYS = ("decompose_s", "build_ms", "lp_s")


def add_arguments(parser) -> None:
    """Sizes, worlds, solvers, time-out and the largest dense problem of the scaling runs."""
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000, 10000])
    parser.add_argument("--scale-worlds", nargs="+", default=list(WORLDS), choices=WORLDS)
    parser.add_argument(
        "--scale-solvers",
        nargs="+",
        default=list(SCALE_SOLVERS),
        choices=[*SCALE_SOLVERS, "lib-auto"],
    )
    parser.add_argument("--solve-timeout", type=float, default=300.0, help="per scaling solve [s]")
    parser.add_argument(
        "--dense-max",
        type=int,
        default=3000,
        help="largest n given to ProxSuite dense in the scaling runs",
    )


# ----------------------------------------------------------------------------- the worker
def save_qp(qp, path: Path) -> None:
    """Write a ``QProblem`` to an ``.npz`` file (sparse matrices as CSC arrays)."""
    d = {}
    for k in ("P", "A", "C"):
        M = csc(getattr(qp, k))
        d.update(
            {
                f"{k}_data": M.data,
                f"{k}_indices": M.indices,
                f"{k}_indptr": M.indptr,
                f"{k}_shape": np.array(M.shape),
            }
        )
    for k in ("q", "b", "l", "u"):
        d[k] = getattr(qp, k)
    np.savez(path, **d)


def load_qp(path: Path):
    """The ``QProblem`` written by :func:`save_qp`."""
    from hybridplan.smoothing.qp import QProblem

    z = np.load(path)
    M = {
        k: sp.csc_matrix(
            (z[f"{k}_data"], z[f"{k}_indices"], z[f"{k}_indptr"]), shape=tuple(z[f"{k}_shape"])
        )
        for k in ("P", "A", "C")
    }
    return QProblem(P=M["P"], q=z["q"], A=M["A"], b=z["b"], C=M["C"], l=z["l"], u=z["u"])


def _worker_repeats(qp) -> int:
    """Solves per scaling worker: the median of 3 after a first (warm-up) one below 10 000
    variables, a single solve above (a first call pays for lazy imports and caches)."""
    return 4 if qp.n < 10_000 else 1


def _preload() -> None:
    """Imports outside the timed region."""
    import scipy.optimize  # noqa: F401

    import hybridplan.smoothing.banded  # noqa: F401
    import hybridplan.smoothing.qp  # noqa: F401

    for mod in ("proxsuite", "clarabel", "osqp"):
        try:
            __import__(mod)
        except ImportError:
            pass


def _lp_answer(qp) -> dict:
    from hybridplan.smoothing.qp import lp_feasible

    t = time.perf_counter()
    feas = lp_feasible(qp)
    return {
        "time": time.perf_counter() - t,
        "status": "feasible" if feas else "infeasible",
        "ok": bool(feas),
    }


def _library_answer(qp) -> dict:
    from hybridplan.smoothing.qp import solve_qp

    times = []
    for _ in range(_worker_repeats(qp)):
        t = time.perf_counter()
        sol = solve_qp(qp)
        times.append(time.perf_counter() - t)
    return {
        "time": median(times[1:] or times),
        "status": f"{sol.status}/{sol.solver}",
        "ok": bool(sol.found),
        "iterations": sol.iterations,
        "objective": qp.objective(sol.x) if sol.found else None,
    }


def _direct_answer(qp, solver: str, eps: float) -> dict:
    runs = [solve_with(solver, qp, eps) for _ in range(_worker_repeats(qp))]
    r = runs[-1]
    r["time"] = median([x["time"] for x in runs[1:] or runs])
    res, _ = quality(qp, r["x"], 0.0)
    return {
        "time": r["time"],
        "status": r["status"],
        "ok": bool(r["ok"]),
        "iterations": r["iterations"],
        "residual": res,
        "objective": qp.objective(r["x"]) if r["x"] is not None else None,
    }


def worker(npz: str, solver: str, eps: float) -> None:
    """Subprocess entry: solve one saved QP (``solver``: ``lp`` for the feasibility LP,
    ``lib-auto`` for the library's ``solve_qp``, else a backend of :func:`solve_with`), print
    one JSON line with time [s], status, ok and, for solves, iterations and objective."""
    qp = load_qp(Path(npz))
    _preload()
    if solver == "lp":
        answer = _lp_answer(qp)
    elif solver == "lib-auto":
        answer = _library_answer(qp)
    else:
        answer = _direct_answer(qp, solver, eps)
    print(json.dumps(answer))


def run_worker(npz: Path, solver: str, eps: float, timeout: float) -> dict:
    """Run :func:`worker` in a fresh process; a time-out or a crash is a status, not an error."""
    cmd = [sys.executable, str(Path(__file__).resolve()), str(npz), solver, "--eps", str(eps)]
    t = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"time": float("nan"), "status": f"timeout>{timeout:g}s", "ok": False}
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode or not lines:
        msg = (p.stderr.strip().splitlines() or ["?"])[-1][:120]
        return {
            "time": float("nan"),
            "status": f"crash rc={p.returncode}: {msg}",
            "ok": False,
            "wall": time.perf_counter() - t,
        }
    return json.loads(lines[-1])


# ----------------------------------------------------------------------------- the section
def _scale_world(gen: str, target: int) -> dict:
    from hybridplan.world.generators import corridor_world, field_world

    if gen == "corridor":  # merged eroded cells ~ 1.45 x the generator's n_cells
        return corridor_world(max(3, round(target / 1.45)))
    # field: ~3 merged eroded cells per obstacle, the graph route crosses a fraction of them
    return field_world(max(1, round(target / 3)))


def _route(row: dict, gen: str, target: int):
    """Generate, decompose and route one scaling world, timing each step into ``row``;
    returns ``(world, corridor)``."""
    from hybridplan import world_from_dict
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor

    t = time.perf_counter()
    w = world_from_dict(_scale_world(gen, target))
    row["load_s"] = time.perf_counter() - t
    t = time.perf_counter()
    dec = decompose(w, "merged", w.clearance)
    row["decompose_s"] = time.perf_counter() - t
    row["dec_cells"] = len(dec.cells)
    t = time.perf_counter()
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    row["route_s"] = time.perf_counter() - t
    cor = make_corridor(dec, cells)
    row["route_cells"] = len(cor)
    print(
        f"  {gen} ~{target}: {row['dec_cells']} cells decomposed in "
        f"{row['decompose_s']:.2f} s, route of {len(cor)} cells",
        flush=True,
    )
    return w, cor


def _build_until_feasible(row: dict, w, cor, args, tmp: Path) -> Path | None:
    """Build the PWB QP with 1, 2, 3 segments per cell until the LP says feasible; returns the
    saved problem of the last count built (``row["lp"]`` tells whether it is feasible)."""
    from hybridplan.smoothing.pwb import build_pwb

    npz = None
    target = row["target"]
    for per_cell in (1, 2, 3):
        try:
            tb = []
            for _ in range(3 if target <= 1000 else 1):
                t = time.perf_counter()
                prob = build_pwb(
                    cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw
                )
                tb.append(time.perf_counter() - t)
            npz = tmp / f"{row['world']}-{target}-{per_cell}.npz"
            save_qp(prob.qp, npz)
            lp = run_worker(npz, "lp", args.eps, args.solve_timeout)
        except Exception as e:  # noqa: BLE001
            fail(f"scaling build {row['world']} {target} per_cell={per_cell}", e)
            break
        row.update(
            per_cell=per_cell,
            n=prob.qp.n,
            n_eq=prob.qp.n_eq,
            n_in=prob.qp.n_in,
            build_ms=1e3 * median(tb),
            lp_s=lp.get("time"),
            lp=lp["status"],
        )
        row.setdefault("lp_infeasible_s", 0.0)
        if lp["status"] == "feasible":
            break
        row["lp_infeasible_s"] += lp.get("time") or 0.0
    return npz


def _solve_all(row: dict, npz: Path, args) -> None:
    """Every scaling solver on the saved problem, each in its own process."""
    best = math.inf
    for name in args.scale_solvers:
        if name == "proxsuite-dense" and row["n"] > args.dense_max:
            row[f"{name}_s"] = float("nan")
            row[f"{name}_st"] = f"skipped n>{args.dense_max}"
            continue
        r = run_worker(npz, name, args.eps, args.solve_timeout)
        row[f"{name}_s"], row[f"{name}_st"] = r["time"], r["status"]
        row[f"{name}_it"] = r.get("iterations")
        if r.get("ok") and np.isfinite(r["time"]):
            best = min(best, r["time"])
        print(f"    n={row['n']}: {name} {r['status']} {r['time']:.4g} s", flush=True)
    row["best_solve_s"] = best if np.isfinite(best) else float("nan")
    row["build+best_s"] = row["build_ms"] / 1e3 + row["best_solve_s"]
    row["us_per_cell_build"] = 1e6 * row["build_ms"] / 1e3 / row["route_cells"]


def _ratio_keys(args) -> list[str]:
    return [*RATIO_KEYS, *(f"{s}_s" for s in args.scale_solvers), "best_solve_s", "build+best_s"]


def _ratios(rows: list[dict], args) -> list[dict]:
    """Per world: each time at the largest size over the time at 100 cells."""
    ratios = []
    for gen in args.scale_worlds:
        by = {r["target"]: r for r in rows if r["world"] == gen}
        lo, hi = by.get(100), by.get(max(args.sizes))
        if not lo or not hi or max(args.sizes) == 100:
            continue
        rr = {
            "world": gen,
            "ratio": f"t({max(args.sizes)})/t(100)",
            "cells_ratio": hi.get("route_cells", math.nan) / lo.get("route_cells", math.nan),
        }
        for k in _ratio_keys(args):
            a, b = lo.get(k), hi.get(k)
            rr[k] = b / a if a and b and np.isfinite(a) and np.isfinite(b) else float("nan")
        ratios.append(rr)
    return ratios


def _tables(rows: list[dict], ratios: list[dict], args) -> None:
    solvers = args.scale_solvers
    table(
        f"(d) scaling: QP build and solve [s] (eps_abs {args.eps:g}, time-out "
        f"{args.solve_timeout:g} s per solve)",
        rows,
        ["world", "target", "dec_cells", "route_cells", "decompose_s", "route_s", "per_cell"]
        + ["n", "n_in", "build_ms", "us_per_cell_build", "lp_s", "lp_infeasible_s"]
        + [f"{s}_s" for s in solvers]
        + ["best_solve_s", "build+best_s"],
        ".3g",
    )
    table(
        "(d) scaling: solver status / iterations",
        rows,
        ["world", "target", "n"] + [f"{s}_{k}" for s in solvers for k in ("st", "it")],
    )
    table(
        "(d) scaling ratios (nan: a side failed or timed out)",
        ratios,
        ["world", "ratio", "cells_ratio", *_ratio_keys(args)],
        ".3g",
    )


def run(args) -> list[dict]:
    """Build and solve times per world generator and size; prints the tables (d).

    Returns the rows of every size followed by the ratio rows.
    """
    rows = []
    with tempfile.TemporaryDirectory(prefix="hp-bench-") as tmp:
        for gen in args.scale_worlds:
            for target in args.sizes:
                row: dict = {"world": gen, "target": target}
                rows.append(row)
                try:
                    w, cor = _route(row, gen, target)
                except Exception as e:  # noqa: BLE001
                    fail(f"scaling world {gen} {target}", e)
                    continue
                npz = _build_until_feasible(row, w, cor, args, Path(tmp))
                if row.get("lp") == "feasible":
                    _solve_all(row, npz, args)
    ratios = _ratios(rows, args)
    _tables(rows, ratios, args)
    return rows + ratios


def main(argv: list[str] | None = None) -> int:
    """The worker's command line: ``NPZ SOLVER [--eps EPS]``."""
    ap = argparse.ArgumentParser(description="Solve one saved QP, print one JSON line.")
    ap.add_argument("npz")
    ap.add_argument("solver")
    ap.add_argument("--eps", type=float, default=1e-8)
    a = ap.parse_args(argv)
    worker(a.npz, a.solver, a.eps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
