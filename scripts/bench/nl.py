"""PWB-QP against PWB-NL (IPOPT with each formulation of the peak curvature, and SLSQP) on
the problem :func:`hybridplan.solve` hands PWB-NL (graph route), NL started at the QP optimum
as in the pipeline: each solver's own status, iterations, objective (the paper's, from the
returned control points), its time and the ratio to the PWB QP's smooth stage, and the largest
violation of the QP's rows recomputed here from the returned control points; plus the smooth
stage of methods pwb and pwb-nl through :func:`hybridplan.solve`. Timings are medians, the
variants alternating within each repeat (``--qp-repeats`` runs of method pwb, ``--nl-repeats``
of each NL variant and of method pwb-nl).

Worlds: the paper's two (its robot, its objective, the plain QP: as
``scripts/reproduce_paper.py``), named ``paper:<world>``, then the bundled ones as they are.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import time

from common import ROOT, bundled_worlds, fail, median, table

CSV = "pwb_nl.csv"
COLUMNS = [
    "world",
    "n",
    "segments",
    "pwb_ms",
    "solver",
    "peak",
    "status",
    "iter",
    "objective",
    "nl_ms",
    "build_ms",
    "nl/qp",
    "violation",
    "pwbnl_ms",
    "pipeline nl/qp",
]


def add_arguments(parser) -> None:
    """``--nl-repeats``: PWB-NL solves per world and variant; ``--nl-solvers``;
    ``--nl-peaks``: IPOPT's formulations of the peak curvature; ``--nl-worlds``."""
    parser.add_argument("--nl-repeats", type=int, default=3)
    parser.add_argument("--nl-solvers", default="ipopt,slsqp", help="comma separated")
    parser.add_argument(
        "--nl-peaks", default="closed-form,certificate", help="IPOPT's, comma separated"
    )
    parser.add_argument(
        "--nl-worlds", default="", help="only these (comma separated: paper:sparse, office, ...)"
    )


def _worlds() -> list[tuple[str, object, dict]]:
    """``(name, world, solve options)``: the paper's worlds as ``scripts/reproduce_paper.py``
    solves them (its robot and objective, no curvature restriction), then the bundled ones."""
    from hybridplan import load_world

    path = ROOT / "scripts" / "reproduce_paper.py"
    spec = importlib.util.spec_from_file_location("reproduce_paper", path)
    rp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rp)
    out = [
        (
            f"paper:{n}",
            dataclasses.replace(
                rp.paper_robot(load_world(ROOT / "worlds" / f"{n}.yaml")), objective="paper"
            ),
            {"curvature_limit": False},
        )
        for n in rp.PAPER
    ]
    return out + [(p.stem, load_world(p), {}) for p in bundled_worlds()]


def _variants(args) -> list[tuple[str, str]]:
    """``(solver, peak)`` pairs: IPOPT with each formulation, SLSQP with the closed form."""
    out = []
    for solver in args.nl_solvers.split(","):
        peaks = args.nl_peaks.split(",") if solver == "ipopt" else ["closed-form"]
        out.extend((solver, peak) for peak in peaks)
    return out


def pipeline_nl_problem(world, **kw) -> dict:
    """What :func:`hybridplan.solve` hands PWB-NL on ``world`` (graph route): ``prob``,
    ``warm`` (the QP's curve), ``lam`` and ``kappa_ref``; the NLP itself is not solved."""
    import hybridplan.smoothing.nonlinear as nonlinear
    from hybridplan import solve

    seen, orig = {}, nonlinear.solve_pwb_nl

    def capture(prob, warm, **given):
        seen.update(prob=prob, warm=warm, **given)
        return warm, {}

    nonlinear.solve_pwb_nl = capture
    try:
        solve(world, method="pwb-nl", route="graph", track=False, **kw)
    finally:
        nonlinear.solve_pwb_nl = orig
    return seen


def _smooth_ms(world, method: str, **kw) -> float:
    from hybridplan import solve

    r = solve(world, method=method, route="graph", track=False, **kw)
    return 1e3 * r.metrics["timings"]["smooth"]


def _world_rows(name: str, world, kw: dict, args) -> list[dict]:
    """The pipeline's smooth stages and each NL variant on the pipeline's problem [ms]."""
    from hybridplan.smoothing.nonlinear import solve_pwb_nl

    got = pipeline_nl_problem(world, **kw)
    prob, warm = got["prob"], got["warm"]
    for m in ("pwb", "pwb-nl"):  # warm-up: imports, caches
        _smooth_ms(world, m, **kw)
    pwb = [_smooth_ms(world, "pwb", **kw) for _ in range(args.qp_repeats)]
    variants = _variants(args)
    times, last, pwbnl = {v: [] for v in variants}, {}, []
    for _ in range(args.nl_repeats):
        for solver, peak in variants:
            t = time.perf_counter()
            last[solver, peak] = solve_pwb_nl(
                prob, warm, lam=got["lam"], kappa_ref=got["kappa_ref"], solver=solver, peak=peak
            )
            times[solver, peak].append(1e3 * (time.perf_counter() - t))
        pwbnl.append(_smooth_ms(world, "pwb-nl", **kw))
        pwb.append(_smooth_ms(world, "pwb", **kw))
    base = {
        "world": name,
        "n": prob.qp.n,
        "segments": prob.n_segments,
        "pwb_ms": median(pwb),
        "pwbnl_ms": median(pwbnl),
    }
    base["pipeline nl/qp"] = base["pwbnl_ms"] / base["pwb_ms"]
    rows = []
    for (solver, peak), (out, info) in last.items():
        # the rows of the QP, from the returned curve's control points (not the solver's word)
        violation = max(prob.qp.residuals(prob.vector(out.control_points)))
        row = {
            **base,
            "solver": info.get("nl_solver"),
            "peak": peak,
            "status": info.get("nl_status") + (" (restart)" if info.get("nl_restarts") else ""),
            "iter": info.get("nl_iterations"),
            "objective": info.get("nl_objective"),
            "nl_ms": median(times[solver, peak]),
            "build_ms": 1e3 * info.get("nl_build_time", float("nan")),
            "violation": violation,
        }
        if not info.get("nl_accepted", True):
            row["objective"] = f"rejected: violation {info.get('nl_violation'):.2g}"
        # the smooth stage had it run this variant: the QP's stage plus the NL solve
        row["nl/qp"] = (row["pwb_ms"] + row["nl_ms"]) / row["pwb_ms"]
        rows.append(row)
    return rows


def run(args) -> list[dict]:
    """PWB-QP against PWB-NL on the paper's worlds and every bundled world; prints table (c)."""
    only = [s for s in args.nl_worlds.split(",") if s]
    rows = []
    for name, world, kw in _worlds():
        if only and name not in only:
            continue
        try:
            rows.extend(_world_rows(name, world, kw, args))
        except Exception as e:  # noqa: BLE001
            fail(f"nl on {name}", e)
    table(
        "(c) PWB-QP (hybridplan.solve's smooth stage, pwb_ms) vs PWB-NL (IPOPT with the "
        "closed-form or certificate peak curvature; SLSQP) on the problem the pipeline hands "
        "PWB-NL, from the QP optimum [ms]; nl/qp = (pwb_ms + nl_ms) / pwb_ms; pipeline nl/qp: "
        "method pwb-nl's smooth stage (closed form) / pwb_ms; violation: the QP's rows at the "
        "returned curve [m]",
        rows,
        COLUMNS,
        ".6g",
    )
    return rows
