"""PWB-QP (build + solve) against PWB-NL (IPOPT and SLSQP) on the pipeline's problem, NL
started at the QP optimum: each solver's own status, iterations, objective, its time and
the ratio to the QP's, and the largest violation of the QP's rows recomputed here from the
returned control points; plus the smooth stage of methods pwb and pwb-nl through
:func:`hybridplan.solve` (``--qp-repeats`` QP runs, ``--nl-repeats`` NL runs)."""

from __future__ import annotations

import time

from common import bundled_worlds, fail, median, table
from problems import pipeline_problem

CSV = "pwb_nl.csv"
COLUMNS = [
    "world",
    "n",
    "qp_ms",
    "solver",
    "status",
    "iter",
    "objective",
    "nl_ms",
    "build_ms",
    "nl/qp",
    "violation",
    "smooth_pwb_ms",
    "smooth_pwbnl_ms",
    "pipeline nl/qp",
]


def add_arguments(parser) -> None:
    """``--nl-repeats``: PWB-NL solves per world and solver; ``--nl-solvers``."""
    parser.add_argument("--nl-repeats", type=int, default=3)
    parser.add_argument("--nl-solvers", default="ipopt,slsqp", help="comma separated")


def _qp_and_nl(path, args) -> list[dict]:
    """QP build + solve, then each NL solver from the QP optimum [ms]."""
    from hybridplan.smoothing.nonlinear import solve_pwb_nl
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb

    w, a, kw, _ = pipeline_problem(path)
    tq, curve = [], None
    for _ in range(args.qp_repeats):
        t = time.perf_counter()
        prob = build_pwb(*a, **kw)
        _, curve = solve_pwb(prob)
        tq.append(time.perf_counter() - t)
    base = {"world": path.stem, "n": prob.qp.n, "qp_ms": 1e3 * median(tq)}
    rows = []
    for solver in args.nl_solvers.split(","):
        tn, out, info = [], curve, {}
        for _ in range(args.nl_repeats):
            t = time.perf_counter()
            out, info = solve_pwb_nl(prob, curve, kappa_ref=w.robot.kappa_max, solver=solver)
            tn.append(time.perf_counter() - t)
        # the rows of the QP, from the returned curve's control points (not the solver's word)
        violation = max(prob.qp.residuals(prob.vector(out.control_points)))
        row = {
            **base,
            "solver": info.get("nl_solver"),
            "status": info.get("nl_status"),
            "iter": info.get("nl_iterations"),
            "objective": info.get("nl_objective"),
            "nl_ms": 1e3 * median(tn),
            "build_ms": 1e3 * info.get("nl_build_time", float("nan")),
            "violation": violation,
        }
        row["nl/qp"] = row["nl_ms"] / row["qp_ms"]
        rows.append(row)
    return rows


def _pipeline_smooth(path, repeats: int) -> dict:
    """Median smooth stage [ms] of methods pwb and pwb-nl (graph route, no tracking)."""
    from hybridplan import load_world, solve

    wl = load_world(path)
    sm = {}
    for m in ("pwb", "pwb-nl"):
        solve(wl, method=m, route="graph", track=False)
        runs = [solve(wl, method=m, route="graph", track=False) for _ in range(repeats)]
        sm[m] = 1e3 * median([r.metrics["timings"]["smooth"] for r in runs])
    return {
        "smooth_pwb_ms": sm["pwb"],
        "smooth_pwbnl_ms": sm["pwb-nl"],
        "pipeline nl/qp": sm["pwb-nl"] / sm["pwb"],
    }


def run(args) -> list[dict]:
    """PWB-QP against PWB-NL on every bundled world; prints table (c)."""
    rows = []
    for path in bundled_worlds():
        try:
            nl_rows = _qp_and_nl(path, args)
            smooth = _pipeline_smooth(path, args.nl_repeats)
            rows.extend({**r, **smooth} for r in nl_rows)
        except Exception as e:  # noqa: BLE001
            fail(f"nl on {path.stem}", e)
    table(
        "(c) PWB-QP (build + solve) vs PWB-NL (IPOPT, SLSQP) on the pipeline's problem [ms], NL "
        "started at the QP optimum; violation: the QP's rows at the returned curve [m]",
        rows,
        COLUMNS,
        ".3g",
    )
    return rows
