"""Scaling of the whole pipeline (issue 16): every stage of :func:`hybridplan.solve` on slaloms
of 10 ... 1000 gates and grid worlds of 100 ... 3000 obstacles, one run each, with the ratios.

Each case is solved ``--repeats`` times (default once) after a warm-up solve of a small slalom
(imports, caches), with the graph route (the stage figures) and then with the default OMPL
route (status, fallback, total). The stage times come from ``res.metrics["timings"]`` [ms],
the median over the repeats. Ratios are taken
between consecutive sizes of one family within this run (100 -> 300 gates: the issue's target
is at most 3.5 per stage). Runnable standalone::

    OMP_NUM_THREADS=1 python scripts/bench/scaling_pipeline.py --gates 100 300 --repeats 3
"""

from __future__ import annotations

import sys
import time

from common import fail, table

CSV = "scaling_pipeline.csv"
STAGES = ("decompose", "route", "smooth", "verify", "timing", "tracking", "metrics", "total")


def add_arguments(parser) -> None:
    """``--gates``, ``--grid``: the sizes; ``--no-ompl``: skip the default-route runs;
    ``--repeats``: solves per case (medians)."""
    parser.add_argument(
        "--gates", type=int, nargs="+", default=[10, 30, 100, 300, 1000], help="slalom gates"
    )
    parser.add_argument(
        "--grid", type=int, nargs="+", default=[100, 1000, 3000], help="grid obstacles"
    )
    parser.add_argument("--no-ompl", action="store_true", help="graph route only")
    parser.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="solves per case; each stage time is the median of them (single runs on a shared "
        "machine drift by up to 1.5 times)",
    )
    parser.add_argument(
        "--planners",
        type=float,
        nargs=2,
        metavar=("PLAIN", "GUIDED"),
        default=None,
        help="also time plain RRTConnect and the corridor-guided PRM alone on every slalom, "
        "with these time limits [s]",
    )


def grid_world(n_obstacles: int, side: float = 0.2, pitch: float = 1.0) -> dict:
    """About ``n_obstacles`` squares of ``side`` [m] on a ``pitch`` [m] grid of aspect 8:5
    (1000: 40 x 25), start and goal in opposite corners between four squares
    (:func:`hybridplan.world.generators.grid_world`)."""
    from hybridplan.world.generators import grid_world as squares

    ny = max(1, round((n_obstacles * 5 / 8) ** 0.5))
    nx = max(1, round(n_obstacles / ny))
    return squares(nx, ny, side, pitch)


def _cases(args) -> list[tuple[str, str, int, dict]]:
    from hybridplan.world.generators import slalom_world

    out = [("slalom", "gates", n, slalom_world(n)) for n in args.gates]
    out += [("grid", "obstacles", n, grid_world(n)) for n in args.grid]
    return out


def _solve_row(family: str, n: int, data: dict, route: str, repeats: int = 1) -> dict:
    """``repeats`` solves of the world ``data`` with ``route``: the median of each stage's
    time [ms] and of the wall time, and the outcome (the same in every solve: the pipeline is
    deterministic)."""
    import statistics

    from hybridplan import solve, world_from_dict

    world = world_from_dict(data)
    walls, times = [], []
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        res = solve(world, route=route)
        walls.append(time.perf_counter() - t)
        times.append(res.metrics.get("timings", {}))
    row = {"family": family, "size": n, "via": route, "status": res.status}
    for s in STAGES:
        got = [tm[s] for tm in times if s in tm]
        row[s] = 1e3 * statistics.median(got) if got else None
    row["wall"] = 1e3 * statistics.median(walls)
    why = res.metrics.get("route_fallback") or ""
    # OMPL found no route (the graph route used), or the cells needed a curvature alternative
    row["fallback"] = (
        ("graph route" if "OMPL found no route" in why else "curvature") if why else ""
    )
    row["length"] = res.metrics.get("path_length")
    if res.metrics.get("route_guided"):
        row["fallback"] = "guided OMPL"
    row["routes"] = "; ".join(
        f"{a['what']} {a['outcome']} {a['seconds']:.2f} s"
        for a in res.attempts
        if a["stage"] == "route"
    )
    row["cells"] = res.metrics.get("n_cells", res.metrics.get("cells"))
    return row


def _planner_rows(sizes: list[int], plain: float, guided: float) -> list[dict]:
    """Plain RRTConnect (between the poses, ``plain`` [s]) and the corridor-guided PRM (the
    graph route's cells, ``guided`` [s]) alone on each slalom: found or not, and the time."""
    from hybridplan import world_from_dict
    from hybridplan.errors import RoutingError
    from hybridplan.options import Options
    from hybridplan.pipeline.stages import graph_cells, prepare
    from hybridplan.routing.guided import plan_guided_route
    from hybridplan.routing.ompl_route import plan_route
    from hybridplan.world.generators import slalom_world

    out = []
    for n in sizes:
        world = world_from_dict(slalom_world(n))
        prep = prepare(world, Options(route="graph"))
        cells = [prep.dec.cells[c].vertices for c in graph_cells(world, prep).cells]
        row = {"gates": n, "corridor cells": len(cells)}
        for name, plan, limit in (
            ("plain", lambda w=world: plan_route(w, time_limit=plain), plain),
            ("guided", lambda w=world, c=cells: plan_guided_route(w, c, time_limit=guided), guided),
        ):
            t = time.perf_counter()
            try:
                r = plan()
                row[f"{name} found"] = "yes"
                row[f"{name} plan [s]"] = r.plan_time
                row[f"{name} simplify [s]"] = r.simplify_time
            except RoutingError:
                row[f"{name} found"] = f"no ({limit:g} s)"
            row[f"{name} total [s]"] = time.perf_counter() - t
        print(f"  planners {n} gates: plain {row['plain found']}, guided {row['guided found']}")
        out.append(row)
    return out


def _ratios(rows: list[dict]) -> list[dict]:
    """Ratio of every stage between consecutive sizes of a family (graph route)."""
    out = []
    graph = [r for r in rows if r["via"] == "graph" and r["status"] == "ok"]
    for fam in dict.fromkeys(r["family"] for r in graph):
        fr = sorted((r for r in graph if r["family"] == fam), key=lambda r: r["size"])
        for a, b in zip(fr[:-1], fr[1:], strict=True):
            row = {
                "family": fam,
                "from": a["size"],
                "to": b["size"],
                "size x": b["size"] / a["size"],
            }
            for s in STAGES:
                if a.get(s) and b.get(s) is not None:
                    row[s] = b[s] / a[s]
            out.append(row)
    return out


def run(args) -> dict[str, list[dict]]:
    """The table of stage times per case and route, and the table of ratios."""
    from hybridplan import solve, world_from_dict
    from hybridplan.world.generators import slalom_world

    solve(world_from_dict(slalom_world(3)), route="graph")  # warm-up: imports and caches
    rows = []
    routes = ("graph",) if getattr(args, "no_ompl", False) else ("graph", "ompl")
    for family, unit, n, data in _cases(args):
        for route in routes:
            try:
                rows.append(_solve_row(family, n, data, route, getattr(args, "repeats", 1)))
                r = rows[-1]
                print(
                    f"  {family} {n} {unit} {route}: {r['status']} {r['wall']:.0f} ms", flush=True
                )
            except Exception as e:  # noqa: BLE001
                fail(f"scaling-pipeline {family} {n} route={route}", e)
    cols = ["family", "size", "via", "status", "fallback", *STAGES, "cells", "length"]
    table("scaling of the whole pipeline: stage times of one solve [ms]", rows, cols, ".4g")
    ompl = [r for r in rows if r["via"] == "ompl"]
    if ompl:
        table("route attempts of the default (OMPL) route", ompl, ["family", "size", "routes"])
    ratios = _ratios(rows)
    table(
        "ratios between consecutive sizes (graph route)", ratios, list(ratios[0]) if ratios else []
    )
    out = {CSV: rows, "scaling_pipeline_ratios.csv": ratios}
    limits = getattr(args, "planners", None)
    if limits:
        prow = _planner_rows(list(args.gates), *limits)
        cols = ["gates", "corridor cells"]
        for name in ("plain", "guided"):
            cols += [f"{name} {k}" for k in ("found", "plan [s]", "simplify [s]", "total [s]")]
        table("OMPL alone on the slaloms: plain RRTConnect and the guided PRM", prow, cols)
        out["scaling_pipeline_planners.csv"] = prow
    return out


def main(argv: list[str] | None = None) -> int:
    """Standalone: parse ``--gates``, ``--grid``, ``--no-ompl``, ``--out``; print the tables."""
    import argparse
    from pathlib import Path

    from common import ROOT, write_csv

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "bench"), help="CSV folder")
    add_arguments(ap)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, rows in run(args).items():
        write_csv(out, name, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
