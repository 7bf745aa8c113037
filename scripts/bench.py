"""Benchmarks of hybridplan: pipeline stages, the PWB QP against other solvers, PWB-QP vs
PWB-NL, scaling in the number of cells, and CLI start-up time.

Run by hand (never in CI; its output is not committed)::

    OMP_NUM_THREADS=1 python scripts/bench.py --out results/bench
    python scripts/bench.py --only qp,scaling --sizes 10 100 1000 --solve-timeout 120

Sections (``--only``, comma separated, default all):

* ``stages``  per-stage timings of :func:`hybridplan.solve` (route graph and ompl, tracking on)
  on every bundled world: medians of ``--repeats`` runs [ms];
* ``pwbqp``   the PWB QP as the pipeline builds it (graph route, safe regions): build and
  screened solve against full solves (the library's, ProxSuite dense/sparse, OSQP, Clarabel);
* ``qp``      the paper's PWB QP of each bundled world (cells of the graph route, the first
  LP-feasible number of segments per cell) solved by ProxSuite dense, ProxSuite sparse, OSQP and
  Clarabel at the same absolute tolerance ``--eps`` (default 1e-8): times, ratios to ProxSuite,
  objective agreement; plus the cost of the smoother's attempts (1, 2, 3 segments per cell);
* ``nl``      PWB-QP (build + solve) against PWB-NL (SLSQP) on the pipeline's problem, NL
  started at the QP optimum and at the QP's own guess; and the smooth stage of both methods;
* ``scaling`` QP build and solve for about 10 ... 10000 cells (``worldgen.corridor_world`` and
  ``field_world``), each solve in a subprocess with a time-out;
* ``startup`` ``hybridplan --help`` and ``hybridplan validate worlds/sparse.yaml`` (median of 10).

Only public functions are called, each behind try/except: when the library changes, a failing
piece prints what failed and the rest still runs. Tables go to stdout, CSV files to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before ProxSuite loads: 1 thread is fastest here

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("decompose", "route", "smooth", "verify", "timing", "tracking", "metrics", "total")
SOLVERS = ("proxsuite-dense", "proxsuite-sparse", "osqp", "clarabel")


# ----------------------------------------------------------------------------- helpers
def _median(xs):
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return statistics.median(xs) if xs else float("nan")


def _fail(what: str, e: BaseException) -> None:
    print(f"  !! {what} failed: {type(e).__name__}: {e}", flush=True)
    if os.environ.get("BENCH_DEBUG"):
        traceback.print_exc()


def _fmt(v, spec=".3g"):
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else format(v, spec)
    return str(v)


def table(title: str, rows: list[dict], cols: list[str], spec: str = ".3g") -> None:
    """Print ``rows`` as an aligned text table."""
    print(f"\n== {title}")
    if not rows:
        print("  (no rows)")
        return
    cells = [[_fmt(r.get(c), spec) for c in cols] for r in rows]
    w = [max(len(c), *(len(x[i]) for x in cells)) for i, c in enumerate(cols)]
    print("  " + "  ".join(c.rjust(w[i]) for i, c in enumerate(cols)))
    for x in cells:
        print("  " + "  ".join(v.rjust(w[i]) for i, v in enumerate(x)))
    sys.stdout.flush()


def write_csv(out: Path, name: str, rows: list[dict]) -> None:
    if not rows:
        return
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(out / name, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    print(f"  -> {out / name}")


def bundled_worlds() -> list[Path]:
    return sorted((ROOT / "worlds").glob("*.yaml"))


def machine_info() -> dict:
    info = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cores": os.cpu_count(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from importlib import metadata

    for pkg in ("proxsuite", "osqp", "clarabel", "scipy", "numpy", "shapely", "ompl", "toppra"):
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            info[pkg] = None
    try:

        def git(*argv: str) -> str:
            cmd = ["git", "-C", str(ROOT), *argv]
            return subprocess.run(cmd, capture_output=True, text=True, timeout=10).stdout.strip()

        rev = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "hybridplan")
        info["git"] = rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    import hybridplan

    info["hybridplan_path"] = str(Path(hybridplan.__file__).parent)
    return info


# ----------------------------------------------------------------------------- QP solvers
def _csc(M) -> sp.csc_matrix:
    """Sparse CSC whatever the library handed over (sparse matrix or dense array)."""
    return sp.csc_matrix(M)


def _stack_constraints(prob):
    """``l <= [A; C] x <= u`` form (equalities as l = u = b)."""
    M = sp.vstack([_csc(prob.A), _csc(prob.C)]).tocsc()
    return M, np.concatenate([prob.b, prob.l]), np.concatenate([prob.b, prob.u])


def solve_with(name: str, prob, eps: float, warm: bool = False) -> dict:
    """Solve ``prob`` (a QProblem) with one backend called directly, at ``eps`` absolute.

    Times include the solver's set-up (factorisation) and solve, not the conversion of the
    matrices to the backend's format. Returns time [s], status, iterations, x.
    """
    n, n_eq, n_in = prob.n, prob.n_eq, prob.n_in
    out: dict = {"solver": name}
    if name.startswith("proxsuite"):
        import proxsuite

        dense = name == "proxsuite-dense"
        mod = proxsuite.proxqp.dense if dense else proxsuite.proxqp.sparse
        conv = (lambda M: _csc(M).toarray()) if dense else _csc
        H, A, C = conv(prob.P), conv(prob.A) if n_eq else None, conv(prob.C) if n_in else None
        t0 = time.perf_counter()
        qp = mod.QP(n, n_eq, n_in)
        qp.settings.eps_abs, qp.settings.eps_rel = eps, 0.0
        qp.settings.verbose = False
        qp.settings.compute_timings = True
        qp.init(
            H,
            prob.q,
            A,
            prob.b if n_eq else None,
            C,
            prob.l if n_in else None,
            prob.u if n_in else None,
        )
        qp.solve()
        out["time"] = time.perf_counter() - t0
        st = str(qp.results.info.status).split(".")[-1]
        out.update(
            status=st,
            ok=st == "PROXQP_SOLVED",
            iterations=int(qp.results.info.iter),
            x=np.array(qp.results.x),
            setup_time=1e-6 * qp.results.info.setup_time,
            solve_time=1e-6 * qp.results.info.solve_time,
        )
        if warm:  # re-solve the same problem from the previous result (sweeps, refinement)
            guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.settings.initial_guess = guess
            t0 = time.perf_counter()
            qp.solve()
            out["warm_time"] = time.perf_counter() - t0
    elif name == "banded":
        from hybridplan.smoothing.banded import solve_banded

        t0 = time.perf_counter()
        ok, x, it, st = solve_banded(prob.P, prob.q, prob.C, prob.l, prob.u, tol=min(eps, 1e-9))
        out["time"] = time.perf_counter() - t0
        out.update(status=st, ok=ok, iterations=it, x=x)
    elif name == "osqp":
        import osqp

        M, lo, hi = _stack_constraints(prob)
        Pu = sp.triu(_csc(prob.P)).tocsc()
        t0 = time.perf_counter()
        s = osqp.OSQP()
        kw = dict(eps_abs=eps, eps_rel=0.0, max_iter=200_000, verbose=False, time_limit=60.0)
        try:
            s.setup(P=Pu, q=prob.q, A=M, l=lo, u=hi, polishing=True, **kw)
        except (TypeError, ValueError):
            s = osqp.OSQP()
            s.setup(P=Pu, q=prob.q, A=M, l=lo, u=hi, polish=True, **kw)
        r = s.solve()
        out["time"] = time.perf_counter() - t0
        st = str(r.info.status)
        out.update(
            status=st,
            ok=st.lower() == "solved",
            iterations=int(r.info.iter),
            x=None if r.x is None else np.array(r.x),
        )
    elif name in ("clarabel", "clarabel-rel"):
        import clarabel

        fin_u, fin_l = np.isfinite(prob.u), np.isfinite(prob.l)
        C = _csc(prob.C)
        M = sp.vstack([_csc(prob.A), C[fin_u], -C[fin_l]]).tocsc()
        rhs = np.concatenate([prob.b, prob.u[fin_u], -prob.l[fin_l]])
        Pu = sp.triu(_csc(prob.P)).tocsc()
        n_nn = int(fin_u.sum() + fin_l.sum())
        cones = ([clarabel.ZeroConeT(n_eq)] if n_eq else []) + (
            [clarabel.NonnegativeConeT(n_nn)] if n_nn else []
        )
        t0 = time.perf_counter()
        st_ = clarabel.DefaultSettings()
        st_.verbose = False
        st_.tol_feas = st_.tol_gap_abs = eps
        # "clarabel": absolute gap only, as for the other solvers; "clarabel-rel": also stop at a
        # relative gap of eps (an absolute gap of 1e-8 is out of reach in double precision when
        # the objective grows with the length of the corridor)
        st_.tol_gap_rel = eps if name == "clarabel-rel" else 0.0
        sol = clarabel.DefaultSolver(Pu, prob.q, M, rhs, cones, st_).solve()
        out["time"] = time.perf_counter() - t0
        st = str(sol.status).split(".")[-1]
        out.update(status=st, ok=st == "Solved", iterations=int(sol.iterations), x=np.array(sol.x))
    else:
        raise ValueError(f"unknown solver {name!r}")
    return out


def _quality(prob, x, f_ref):
    if x is None or not np.all(np.isfinite(x)):
        return float("nan"), float("nan")
    res = max(prob.residuals(x))
    f = prob.objective(x)
    return float(res), float(abs(f - f_ref) / max(1.0, abs(f_ref)))


# ----------------------------------------------------------------------------- problems
def world_problem(path: Path, eps_lp: float = 1e-9):
    """The paper's PWB QP on the cells of the graph route of a bundled world.

    Returns ``(world, corridor, per_cell, prob, attempts)``; ``attempts`` lists the smoother's
    tries (1, 2, 3 segments per cell) with their status and ``solve_qp`` time.
    """
    from hybridplan import load_world
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.pwb import build_pwb
    from hybridplan.smoothing.qp import solve_qp

    w = load_world(path)
    dec = decompose(w, "merged", w.clearance)
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    cor = make_corridor(dec, cells)
    attempts, chosen = [], None
    for per_cell in (1, 2, 3):
        prob = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw)
        t = time.perf_counter()
        sol = solve_qp(prob.qp)
        tried = sol.info.get("tried", {})
        attempts.append(
            {
                "world": path.stem,
                "per_cell": per_cell,
                "n": prob.qp.n,
                "status": sol.status,
                "solver": sol.solver,
                "tried": ",".join(f"{k}:{v}" for k, v in tried.items()),
                "solve_qp_ms": 1e3 * (time.perf_counter() - t),
            }
        )
        if sol.found:
            chosen = (per_cell, prob, sol)
            break
    if chosen is None:
        raise RuntimeError("no feasible PWB QP with 1..3 segments per cell")
    return w, cor, chosen[0], chosen[1], attempts


# ----------------------------------------------------------------------------- sections
def bench_stages(args) -> list[dict]:
    from hybridplan import load_world, solve

    cases = []
    for path in bundled_worlds():
        for route in ("graph", "ompl"):
            try:
                w = load_world(path)
                solve(w, route=route, track=True)  # warm-up: lazy imports, caches
                cases.append({"path": path, "route": route, "world": w, "runs": [], "wall": []})
            except Exception as e:  # noqa: BLE001
                _fail(f"stages {path.stem} route={route}", e)
    # repeats round-robin over the worlds and routes: a slow spell of the machine spreads
    # over all of them instead of one world's figures
    for _ in range(args.repeats):
        for c in cases:
            try:
                t = time.perf_counter()
                res = solve(c["world"], route=c["route"], track=True, seed=0)
                c["wall"].append(time.perf_counter() - t)
                c["runs"].append(res)
            except Exception as e:  # noqa: BLE001
                _fail(f"stages {c['path'].stem} route={c['route']}", e)
    rows = []
    for c in cases:
        runs = c["runs"]
        if not runs:
            continue
        res = runs[-1]
        row = {
            "world": c["path"].stem,
            "via": c["route"],
            "status": res.status,
            "cells": len(res.cells),
            "n_var": res.metrics.get("n_variables"),
            "solver": res.metrics.get("qp_solver"),
        }
        keys = list(STAGES) + sorted(
            {k for r in runs for k in r.metrics.get("timings", {})} - set(STAGES)
        )
        for k in keys:
            row[k] = 1e3 * _median([r.metrics.get("timings", {}).get(k) for r in runs])
        for k in ("qp_build_time", "qp_solve_time", "curvature_time"):
            if any(k in r.metrics for r in runs):
                vals = [r.metrics.get(k) for r in runs]
                row[k.replace("_time", "")] = 1e3 * _median(vals)
        row["wall"] = 1e3 * _median(c["wall"])
        rows.append(row)
    cols = (
        ["world", "via", "status", "cells", "n_var"]
        + [
            c
            for c in (*STAGES, "qp_build", "qp_solve", "curvature", "wall")
            if any(c in r for r in rows)
        ]
        + ["solver"]
    )
    table(
        f"(a) hybridplan.solve stage timings [ms], median of {args.repeats}, track on",
        rows,
        cols,
        ".1f",
    )
    return rows


def bench_qp(args) -> tuple[list[dict], list[dict]]:
    from hybridplan.smoothing.qp import solve_qp

    rows, attempts = [], []
    for path in bundled_worlds():
        try:
            w, cor, per_cell, prob, att = world_problem(path)
        except Exception as e:  # noqa: BLE001
            _fail(f"qp problem of {path.stem}", e)
            continue
        attempts += att
        qp = prob.qp
        try:
            ref = solve_qp(qp)
            f_ref = qp.objective(ref.x)
        except Exception as e:  # noqa: BLE001
            _fail(f"reference solve {path.stem}", e)
            continue
        row = {
            "world": path.stem,
            "cells": len(cor),
            "per_cell": per_cell,
            "n": qp.n,
            "n_eq": qp.n_eq,
            "n_in": qp.n_in,
            "f_ref": f_ref,
        }
        for name in SOLVERS:
            try:
                runs = [
                    solve_with(name, qp, args.eps, warm=name.startswith("proxsuite"))
                    for _ in range(args.qp_repeats)
                ]
                r0 = runs[-1]
                row[f"{name}_ms"] = 1e3 * _median([r["time"] for r in runs])
                row[f"{name}_status"] = r0["status"]
                row[f"{name}_iter"] = r0["iterations"]
                row[f"{name}_res"], row[f"{name}_df"] = _quality(qp, r0["x"], f_ref)
                if "warm_time" in r0:
                    row[f"{name}_warm_ms"] = 1e3 * _median([r["warm_time"] for r in runs])
                    row[f"{name}_setup_ms"] = 1e3 * _median([r["setup_time"] for r in runs])
                    row[f"{name}_solve_ms"] = 1e3 * _median([r["solve_time"] for r in runs])
            except Exception as e:  # noqa: BLE001
                _fail(f"{name} on {path.stem}", e)
        for be in ("auto", "clarabel"):  # the library's own path (with its residual check)
            try:
                ts = []
                for _ in range(args.qp_repeats):
                    t = time.perf_counter()
                    solve_qp(qp, backend=be)
                    ts.append(time.perf_counter() - t)
                row[f"lib_{be}_ms"] = 1e3 * _median(ts)
            except Exception as e:  # noqa: BLE001
                _fail(f"solve_qp(backend={be}) on {path.stem}", e)
        base = row.get("proxsuite-dense_ms")
        for name in SOLVERS:
            if base and f"{name}_ms" in row:
                row[f"{name}/pxd"] = row[f"{name}_ms"] / base
        rows.append(row)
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
    return rows, attempts


def _pipeline_problem(path: Path):
    """The PWB QP of :func:`hybridplan.solve` on a bundled world (graph route, its safe regions,
    the first segment counts, heading legs of one turning radius): ``(world, args, kwargs)``
    for :func:`hybridplan.smoothing.pwb.build_pwb`, and the corridor kind."""
    from hybridplan import load_world
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.smoother import pwb_corridor

    w = load_world(path)
    dec = decompose(w, "merged", w.clearance)
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    used, tries, kind = pwb_corridor(w, make_corridor(dec, cells))
    a = (used, w.start.xy, w.goal.xy, w.lam, tries[0], w.start.yaw, w.goal.yaw)
    return w, a, {"heading_min": 1.0 / w.robot.kappa_max}, kind


def bench_nl(args) -> list[dict]:
    """PWB-QP against PWB-NL on the same problem (the pipeline's), in the same run."""
    from hybridplan import load_world, solve
    from hybridplan.curves import BezierCurve
    from hybridplan.smoothing.nonlinear import solve_pwb_nl
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb

    rows = []
    for path in bundled_worlds():
        try:
            w, a, kw, _ = _pipeline_problem(path)
            tq, curve = [], None
            for _ in range(args.qp_repeats):
                t = time.perf_counter()
                prob = build_pwb(*a, **kw)
                _, curve = solve_pwb(prob)
                tq.append(time.perf_counter() - t)
            guess = BezierCurve(prob.control_points(prob.guess))
            row = {"world": path.stem, "n": prob.qp.n, "qp_ms": 1e3 * _median(tq)}
            for tag, warm in (("opt", curve), ("guess", guess)):
                tn, info = [], {}
                for _ in range(args.nl_repeats):
                    t = time.perf_counter()
                    _, info = solve_pwb_nl(prob, warm)
                    tn.append(time.perf_counter() - t)
                row[f"nl_{tag}_ms"] = 1e3 * _median(tn)
                row[f"nl_{tag}_iter"] = info.get("nl_iterations")
                row[f"nl_{tag}_accepted"] = info.get("nl_accepted")
                row[f"nl_{tag}/qp"] = row[f"nl_{tag}_ms"] / row["qp_ms"]
            # the same through the pipeline: smooth stage of method pwb-nl vs pwb
            wl = load_world(path)
            sm = {}
            for m in ("pwb", "pwb-nl"):
                solve(wl, method=m, route="graph", track=False)
                runs = [
                    solve(wl, method=m, route="graph", track=False) for _ in range(args.nl_repeats)
                ]
                sm[m] = 1e3 * _median([r.metrics["timings"]["smooth"] for r in runs])
            row.update(
                smooth_pwb_ms=sm["pwb"],
                smooth_pwbnl_ms=sm["pwb-nl"],
                **{"pipeline nl/qp": sm["pwb-nl"] / sm["pwb"]},
            )
            rows.append(row)
        except Exception as e:  # noqa: BLE001
            _fail(f"nl on {path.stem}", e)
    table(
        "(c) PWB-QP (build + solve) vs PWB-NL (SLSQP) on the pipeline's problem [ms]; NL started "
        "at the QP optimum (its least possible cost) and at the QP's own guess (the same start)",
        rows,
        [
            "world",
            "n",
            "qp_ms",
            "nl_opt_ms",
            "nl_opt/qp",
            "nl_opt_iter",
            "nl_guess_ms",
            "nl_guess/qp",
            "nl_guess_iter",
            "nl_guess_accepted",
            "smooth_pwb_ms",
            "smooth_pwbnl_ms",
            "pipeline nl/qp",
        ],
        ".3g",
    )
    return rows


# ----------------------------------------------------------------------------- scaling
def _save_qp(qp, path: Path) -> None:
    d = {}
    for k in ("P", "A", "C"):
        M = _csc(getattr(qp, k))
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


def _load_qp(path: Path):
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


def worker(npz: str, solver: str, eps: float) -> None:
    """Subprocess entry: solve one saved QP, print one JSON line."""
    qp = _load_qp(Path(npz))
    import scipy.optimize  # noqa: F401  - imports outside the timed region

    import hybridplan.smoothing.banded  # noqa: F401
    import hybridplan.smoothing.qp  # noqa: F401

    for mod in ("proxsuite", "clarabel", "osqp"):
        try:
            __import__(mod)
        except ImportError:
            pass
    t = time.perf_counter()
    if solver == "lp":
        from hybridplan.smoothing.qp import lp_feasible

        feas = lp_feasible(qp)
        print(
            json.dumps(
                {
                    "time": time.perf_counter() - t,
                    "status": "feasible" if feas else "infeasible",
                    "ok": bool(feas),
                }
            )
        )
        return
    if solver == "lib-auto":
        from hybridplan.smoothing.qp import solve_qp

        times = []
        for _ in range(_worker_repeats(qp)):
            t = time.perf_counter()
            sol = solve_qp(qp)
            times.append(time.perf_counter() - t)
        print(
            json.dumps(
                {
                    "time": _median(times[1:] or times),
                    "status": f"{sol.status}/{sol.solver}",
                    "ok": bool(sol.found),
                    "iterations": sol.iterations,
                    "objective": qp.objective(sol.x) if sol.found else None,
                }
            )
        )
        return
    runs = [solve_with(solver, qp, eps) for _ in range(_worker_repeats(qp))]
    r = runs[-1]
    r["time"] = _median([x["time"] for x in runs[1:] or runs])
    res, _ = _quality(qp, r["x"], 0.0)
    print(
        json.dumps(
            {
                "time": r["time"],
                "status": r["status"],
                "ok": bool(r["ok"]),
                "iterations": r["iterations"],
                "residual": res,
                "objective": qp.objective(r["x"]) if r["x"] is not None else None,
            }
        )
    )


def _run_worker(npz: Path, solver: str, eps: float, timeout: float) -> dict:
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--worker",
        str(npz),
        solver,
        "--eps",
        str(eps),
    ]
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


def _scale_world(gen: str, target: int) -> dict:
    from hybridplan.world.generators import corridor_world, field_world

    if gen == "corridor":  # merged eroded cells ~ 1.45 x the generator's n_cells
        return corridor_world(max(3, round(target / 1.45)))
    # field: ~3 merged eroded cells per obstacle, the graph route crosses a fraction of them
    return field_world(max(1, round(target / 3)))


def bench_scaling(args) -> list[dict]:
    from hybridplan import world_from_dict
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.pwb import build_pwb

    rows = []
    tmp = tempfile.TemporaryDirectory(prefix="hp-bench-")
    for gen in args.scale_worlds:
        for target in args.sizes:
            row: dict = {"world": gen, "target": target}
            try:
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
            except Exception as e:  # noqa: BLE001
                _fail(f"scaling world {gen} {target}", e)
                rows.append(row)
                continue
            for per_cell in (1, 2, 3):
                try:
                    tb = []
                    for _ in range(3 if target <= 1000 else 1):
                        t = time.perf_counter()
                        prob = build_pwb(
                            cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw
                        )
                        tb.append(time.perf_counter() - t)
                    npz = Path(tmp.name) / f"{gen}-{target}-{per_cell}.npz"
                    _save_qp(prob.qp, npz)
                    lp = _run_worker(npz, "lp", args.eps, args.solve_timeout)
                except Exception as e:  # noqa: BLE001
                    _fail(f"scaling build {gen} {target} per_cell={per_cell}", e)
                    break
                row.update(
                    per_cell=per_cell,
                    n=prob.qp.n,
                    n_eq=prob.qp.n_eq,
                    n_in=prob.qp.n_in,
                    build_ms=1e3 * _median(tb),
                    lp_s=lp.get("time"),
                    lp=lp["status"],
                )
                row.setdefault("lp_infeasible_s", 0.0)
                if lp["status"] == "feasible":
                    break
                row["lp_infeasible_s"] += lp.get("time") or 0.0
            if row.get("lp") != "feasible":
                rows.append(row)
                continue
            best = math.inf
            for name in args.scale_solvers:
                if name == "proxsuite-dense" and row["n"] > args.dense_max:
                    row[f"{name}_s"] = float("nan")
                    row[f"{name}_st"] = f"skipped n>{args.dense_max}"
                    continue
                r = _run_worker(npz, name, args.eps, args.solve_timeout)
                row[f"{name}_s"], row[f"{name}_st"] = r["time"], r["status"]
                row[f"{name}_it"] = r.get("iterations")
                if r.get("ok") and np.isfinite(r["time"]):
                    best = min(best, r["time"])
                print(f"    n={row['n']}: {name} {r['status']} {r['time']:.4g} s", flush=True)
            row["best_solve_s"] = best if np.isfinite(best) else float("nan")
            row["build+best_s"] = row["build_ms"] / 1e3 + row["best_solve_s"]
            row["us_per_cell_build"] = 1e6 * row["build_ms"] / 1e3 / row["route_cells"]
            rows.append(row)
    tmp.cleanup()
    cols = (
        [
            "world",
            "target",
            "dec_cells",
            "route_cells",
            "decompose_s",
            "route_s",
            "per_cell",
            "n",
            "n_in",
            "build_ms",
            "us_per_cell_build",
            "lp_s",
            "lp_infeasible_s",
        ]
        + [f"{s}_s" for s in args.scale_solvers]
        + ["best_solve_s", "build+best_s"]
    )
    table(
        f"(d) scaling: QP build and solve [s] (eps_abs {args.eps:g}, time-out "
        f"{args.solve_timeout:g} s per solve)",
        rows,
        cols,
        ".3g",
    )
    table(
        "(d) scaling: solver status / iterations",
        rows,
        ["world", "target", "n"] + [f"{s}_{k}" for s in args.scale_solvers for k in ("st", "it")],
    )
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
        for k in [
            "decompose_s",
            "build_ms",
            "lp_s",
            *(f"{s}_s" for s in args.scale_solvers),
            "best_solve_s",
            "build+best_s",
        ]:
            a, b = lo.get(k), hi.get(k)
            rr[k] = b / a if a and b and np.isfinite(a) and np.isfinite(b) else float("nan")
        ratios.append(rr)
    table(
        "(d) scaling ratios (nan: a side failed or timed out)",
        ratios,
        [
            "world",
            "ratio",
            "cells_ratio",
            "decompose_s",
            "build_ms",
            "lp_s",
            *(f"{s}_s" for s in args.scale_solvers),
            "best_solve_s",
            "build+best_s",
        ],
        ".3g",
    )
    return rows + ratios


# ----------------------------------------------------------------------------- start-up
def bench_startup(args) -> list[dict]:
    exe = Path(sys.executable).with_name("hybridplan")
    cli = [str(exe)] if exe.exists() else [sys.executable, "-m", "hybridplan.cli"]
    cases = {
        "python -c pass": [sys.executable, "-c", "pass"],
        "python -c 'import hybridplan'": [sys.executable, "-c", "import hybridplan"],
        "hybridplan --help": [*cli, "--help"],
        "hybridplan validate worlds/sparse.yaml": [
            *cli,
            "validate",
            str(ROOT / "worlds/sparse.yaml"),
        ],
    }
    rows = []
    for label, cmd in cases.items():
        try:
            ts, rc = [], None
            for _ in range(args.startup_repeats):
                t = time.perf_counter()
                p = subprocess.run(cmd, capture_output=True, timeout=120)
                ts.append(time.perf_counter() - t)
                rc = p.returncode
            rows.append(
                {
                    "command": label,
                    "median_ms": 1e3 * _median(ts),
                    "min_ms": 1e3 * min(ts),
                    "max_ms": 1e3 * max(ts),
                    "rc": rc,
                }
            )
        except Exception as e:  # noqa: BLE001
            _fail(f"start-up {label}", e)
    try:  # what the validate command imports, by cumulative time
        p = subprocess.run(
            [
                sys.executable,
                "-X",
                "importtime",
                "-m",
                "hybridplan.cli",
                "validate",
                str(ROOT / "worlds/sparse.yaml"),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        top = []
        for ln in p.stderr.splitlines():
            parts = ln.split("|")
            if len(parts) == 3 and parts[1].strip().isdigit():
                name = parts[2].rstrip()
                if len(name) - len(name.lstrip()) <= 5:  # three levels deep at most
                    top.append((int(parts[1]) / 1e3, name.strip()))
        for ms, name in sorted(top, reverse=True)[:10]:
            rows.append(
                {
                    "command": f"  import {name} (validate, -X importtime, cumulative)",
                    "median_ms": ms,
                }
            )
    except Exception as e:  # noqa: BLE001
        _fail("importtime", e)
    table(
        f"(e) start-up, wall time of a subprocess [ms], median of {args.startup_repeats}",
        rows,
        ["command", "median_ms", "min_ms", "max_ms", "rc"],
        ".1f",
    )
    return rows


# ----------------------------------------------------------------------------- main
def bench_pwbqp(args) -> list[dict]:
    """The PWB QP as :func:`hybridplan.solve` builds it (graph route, its safe regions, the
    first segment counts): build and screened solve, against full solves of the same QP."""
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb
    from hybridplan.smoothing.qp import solve_qp

    cases = []
    for path in bundled_worlds():
        try:
            w, a, kw, kind = _pipeline_problem(path)
            prob = build_pwb(*a, **kw)
            sol, _ = solve_pwb(prob)
            cases.append({"path": path, "a": a, "kw": kw, "kind": kind, "qp": prob.qp, "sol": sol})
        except Exception as e:  # noqa: BLE001
            _fail(f"pwbqp on {path.stem}", e)
    # repeats round-robin over the worlds and solvers, so that a slow spell of the machine
    # spreads over all of them instead of one world's figures
    keys = ["build", "solve", "total", "lib_full", *SOLVERS]
    times = [{k: [] for k in keys} for _ in cases]
    for _ in range(args.qp_repeats):
        for c, tm in zip(cases, times, strict=True):
            try:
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
                    r = solve_with(name, c["qp"], args.eps)
                    tm[name].append(r["time"])
                    c[f"{name}_x"] = r["x"]
            except Exception as e:  # noqa: BLE001
                _fail(f"pwbqp on {c['path'].stem}", e)
    rows = []
    for c, tm in zip(cases, times, strict=True):
        qp, sol = c["qp"], c["sol"]
        row = {
            "world": c["path"].stem,
            "corridor": c["kind"],
            "n": qp.n,
            "n_in": qp.n_in,
            "working": sol.info.get("working_rows"),
            "rounds": sol.info.get("rounds"),
            "solver": sol.solver,
            "build_ms": 1e3 * _median(tm["build"]),
            "solve_ms": 1e3 * _median(tm["solve"]),
            "build+solve_ms": 1e3 * _median(tm["total"]),
            "lib_full_ms": 1e3 * _median(tm["lib_full"]),
            "lib_full_solver": c["full"].solver if "full" in c else None,
        }
        f_ref = qp.objective(sol.x)
        for name in SOLVERS:
            row[f"{name}_ms"] = 1e3 * _median(tm[name])
            row[f"{name}_df"] = _quality(qp, c.get(f"{name}_x"), f_ref)[1]
            row[f"{name}/screened"] = row[f"{name}_ms"] / row["solve_ms"]
        row["lib_full/screened"] = row["lib_full_ms"] / row["solve_ms"]
        rows.append(row)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default=str(ROOT / "results" / "bench"), help="CSV folder")
    ap.add_argument("--only", default="stages,pwbqp,qp,nl,scaling,startup")
    ap.add_argument("--repeats", type=int, default=7, help="solve() repeats per world/route")
    ap.add_argument("--qp-repeats", type=int, default=20)
    ap.add_argument("--nl-repeats", type=int, default=3)
    ap.add_argument("--startup-repeats", type=int, default=10)
    ap.add_argument("--eps", type=float, default=1e-8, help="absolute tolerance of all QP solvers")
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000, 10000])
    ap.add_argument(
        "--scale-worlds", nargs="+", default=["corridor", "field"], choices=["corridor", "field"]
    )
    ap.add_argument(
        "--scale-solvers",
        nargs="+",
        default=[
            "banded",
            "clarabel",
            "clarabel-rel",
            "osqp",
            "proxsuite-sparse",
            "proxsuite-dense",
        ],
        choices=[
            "banded",
            "clarabel",
            "clarabel-rel",
            "osqp",
            "proxsuite-sparse",
            "proxsuite-dense",
            "lib-auto",
        ],
    )
    ap.add_argument("--solve-timeout", type=float, default=300.0, help="per scaling solve [s]")
    ap.add_argument(
        "--dense-max",
        type=int,
        default=3000,
        help="largest n given to ProxSuite dense in the scaling runs",
    )
    ap.add_argument("--worker", nargs=2, metavar=("NPZ", "SOLVER"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker[0], args.worker[1], args.eps)
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    info = machine_info()
    print("machine:", json.dumps(info))
    (out / "machine.json").write_text(json.dumps(info, indent=1))
    sections = {
        "stages": (bench_stages, "stages.csv"),
        "pwbqp": (bench_pwbqp, "pwb_qp.csv"),
        "nl": (bench_nl, "pwb_nl.csv"),
        "scaling": (bench_scaling, "scaling.csv"),
        "startup": (bench_startup, "startup.csv"),
    }
    for name in [s.strip() for s in args.only.split(",") if s.strip()]:
        t = time.perf_counter()
        try:
            if name == "qp":
                rows, attempts = bench_qp(args)
                write_csv(out, "qp_solvers.csv", rows)
                write_csv(out, "qp_attempts.csv", attempts)
            elif name in sections:
                fn, fname = sections[name]
                write_csv(out, fname, fn(args))
            else:
                print(f"unknown section {name!r}; valid: stages, pwbqp, qp, nl, scaling, startup")
                continue
        except Exception as e:  # noqa: BLE001
            _fail(f"section {name}", e)
        print(f"  [{name}: {time.perf_counter() - t:.1f} s]", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
