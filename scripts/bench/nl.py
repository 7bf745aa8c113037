"""PWB-QP (build + solve) against PWB-NL (SLSQP) on the pipeline's problem, NL started at the
QP optimum and at the QP's own guess; and the smooth stage of both methods through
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
]


def add_arguments(parser) -> None:
    """``--nl-repeats``: PWB-NL solves per world and start."""
    parser.add_argument("--nl-repeats", type=int, default=3)


def _qp_and_nl(path, args) -> dict:
    """QP build + solve, then SLSQP from the QP optimum and from the QP's guess [ms]."""
    from hybridplan.curves import BezierCurve
    from hybridplan.smoothing.nonlinear import solve_pwb_nl
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb

    w, a, kw, _ = pipeline_problem(path)
    tq, curve = [], None
    for _ in range(args.qp_repeats):
        t = time.perf_counter()
        prob = build_pwb(*a, **kw)
        _, curve = solve_pwb(prob)
        tq.append(time.perf_counter() - t)
    guess = BezierCurve(prob.control_points(prob.guess))
    row = {"world": path.stem, "n": prob.qp.n, "qp_ms": 1e3 * median(tq)}
    for tag, warm in (("opt", curve), ("guess", guess)):
        tn, info = [], {}
        for _ in range(args.nl_repeats):
            t = time.perf_counter()
            _, info = solve_pwb_nl(prob, warm)
            tn.append(time.perf_counter() - t)
        row[f"nl_{tag}_ms"] = 1e3 * median(tn)
        row[f"nl_{tag}_iter"] = info.get("nl_iterations")
        row[f"nl_{tag}_accepted"] = info.get("nl_accepted")
        row[f"nl_{tag}/qp"] = row[f"nl_{tag}_ms"] / row["qp_ms"]
    return row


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
            row = _qp_and_nl(path, args)
            row.update(_pipeline_smooth(path, args.nl_repeats))
            rows.append(row)
        except Exception as e:  # noqa: BLE001
            fail(f"nl on {path.stem}", e)
    table(
        "(c) PWB-QP (build + solve) vs PWB-NL (SLSQP) on the pipeline's problem [ms]; NL started "
        "at the QP optimum (its least possible cost) and at the QP's own guess (the same start)",
        rows,
        COLUMNS,
        ".3g",
    )
    return rows
