"""hybridplan's OMPL planner next to OMPL's own on the same problems, written in OMPL's
benchmark log format (one ``<problem>.log`` per problem) for ``ompl_benchmark_statistics``
and Planner Arena, with a summary table on stdout.

Run by hand (never in CI; its output is not committed)::

    OMP_NUM_THREADS=1 python scripts/bench/ompl_log.py --out results/ompl --runs 20
    ompl_benchmark_statistics results/ompl/*.log -d results/ompl/bench.db

Problems: the bundled worlds (``worlds/*.yaml`` but maps) and ``--random`` worlds of
:func:`hybridplan.world.generators.random_world`. Planners (``--planners``): ``hybrid``
(:class:`hybridplan.ompl.HybridPlanner`, RRTConnect inside, SE(2)), ``rrtconnect`` (+ OMPL's
simplifier), ``rrtstar``, ``bitstar``, ``prmstar`` (path length objective) and
``rrtconnect_rs`` (RRTConnect in the Reeds-Shepp space of the robot's turning radius, +
simplifier). Run ``i`` of every planner uses OMPL seed ``i + 1``.

Every solution is measured the same way: length of its x, y polyline densely sampled [m]
(the curves' length in Reeds-Shepp), the least footprint clearance on states 1 cm apart (FCL,
no margin) [m], peak curvature (exact for hybridplan's Bezier path; from the sampled curves in
Reeds-Shepp; infinite at the corners of an SE(2) polyline), cusps (motion against the heading
begins or ends) and ``verified`` (hybridplan: the result's own check; OMPL: the clearance keeps
the margin and the curvature the robot's limit). These go into the log as extra run properties
``peak curvature``, ``min clearance``, ``cusps`` and ``verified``.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import socket
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PLANNERS = ("hybrid", "rrtconnect", "rrtstar", "bitstar", "prmstar", "rrtconnect_rs")
#: The log name of each planner (OMPL writes ``geometric_<Name>``).
LOG_NAMES = {
    "hybrid": "geometric_HybridPlanner",
    "rrtconnect": "geometric_RRTConnect_simplified",
    "rrtstar": "geometric_RRTstar",
    "bitstar": "geometric_BITstar",
    "prmstar": "geometric_PRMstar",
    "rrtconnect_rs": "geometric_RRTConnect_ReedsShepp_simplified",
}
_CLASSES = {"rrtconnect": "RRTConnect", "rrtstar": "RRTstar", "bitstar": "BITstar"}
_CLASSES.update({"prmstar": "PRMstar", "rrtconnect_rs": "RRTConnect"})
#: Run properties, in the log's order, with their SQL types.
PROPERTIES = (
    ("time", "REAL"),
    ("solved", "BOOLEAN"),
    ("approximate solution", "BOOLEAN"),
    ("status", "ENUM"),
    ("solution length", "REAL"),
    ("simplification time", "REAL"),
    ("peak curvature", "REAL"),
    ("min clearance", "REAL"),
    ("cusps", "INTEGER"),
    ("verified", "BOOLEAN"),
)
CSV = "ompl_log.csv"


def add_arguments(parser) -> None:
    """Options of this benchmark (also a section of ``python scripts/bench``)."""
    parser.add_argument("--ompl-worlds", default="", help="bundled world names (default all)")
    parser.add_argument("--ompl-random", type=int, default=3, help="random worlds (seeds 0..)")
    parser.add_argument("--ompl-runs", type=int, default=20, help="runs per planner")
    parser.add_argument("--ompl-time", type=float, default=1.0, help="time limit per run [s]")
    parser.add_argument("--ompl-planners", default=",".join(PLANNERS))


def problems(names: str, n_random: int) -> list[tuple[str, object]]:
    """``(name, description)`` of the bundled worlds asked for (maps excluded) and the random
    worlds of seeds ``0 .. n_random - 1``."""
    import yaml

    from hybridplan.world.generators import random_world

    wanted = [n for n in names.split(",") if n]
    out = []
    for path in sorted((ROOT / "worlds").glob("*.yaml")):
        desc = yaml.safe_load(path.read_text())
        if "map" in desc or (wanted and path.stem not in wanted):
            continue
        out.append((path.stem, path))
    out += [(f"random{s}", random_world(s, n_obstacles=10)) for s in range(n_random)]
    return out


def measure(env, path, kappa: float | None = None, cusps: int | None = None) -> dict:
    """Length, least clearance, peak curvature and cusps of an OMPL solution ``path`` of the
    environment's space (see the module's docstring)."""
    from ompl import geometric as og

    from hybridplan.routing.ompl_route import path_to_array

    dense = og.PathGeometric(path)
    states = path_to_array(dense)
    xy_len = float(np.sum(np.hypot(*np.diff(states[:, :2], axis=0).T)))
    length = float(dense.length()) if env.space != "se2" else xy_len
    dense.interpolate(int(min(20000, max(dense.getStateCount(), math.ceil(length / 0.01) + 1))))
    states = path_to_array(dense)
    clearance = float(env.checker.clearances(states).min())
    step = np.diff(states[:, :2], axis=0)
    moving = np.hypot(*step.T) > 1e-9
    heading = np.column_stack([np.cos(states[:-1, 2]), np.sin(states[:-1, 2])])
    back = (np.einsum("ij,ij->i", step, heading) < 0)[moving]
    if cusps is None:
        cusps = int(np.count_nonzero(back[1:] != back[:-1]))
    if kappa is None:  # per gear (a cusp is no curvature), samples >= 1 mm apart
        pts = states[:-1, :2][moving]
        flips = np.flatnonzero(back[1:] != back[:-1]) + 1
        kappa = 0.0
        for piece in np.split(pts, flips):
            keep = np.r_[True, np.hypot(*np.diff(piece, axis=0).T) > 1e-3]
            kappa = max(kappa, _polyline_curvature(piece[keep], env.space))
    return {"length": length, "clearance": clearance, "kappa": kappa, "cusps": cusps}


def _polyline_curvature(pts: np.ndarray, space: str) -> float:
    """Peak curvature [1/m] of sampled curves (Menger, from three consecutive samples), or
    inf for an SE(2) polyline with a corner."""
    if len(pts) < 3:
        return 0.0
    a, b, c = pts[:-2], pts[1:-1], pts[2:]
    cross = np.abs((b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0])
    den = np.hypot(*(b - a).T) * np.hypot(*(c - b).T) * np.hypot(*(c - a).T)
    k = np.where(den > 1e-15, 2.0 * cross / np.maximum(den, 1e-15), 0.0)
    if space == "se2":
        return float("inf") if np.any(cross > 1e-9) else 0.0
    return float(k.max())


def run_once(env, name: str, start, goal, seconds: float, seed: int) -> dict:
    """One run of planner ``name`` on one problem; a dict of :data:`PROPERTIES` values."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from hybridplan.ompl import HybridPlanner

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    ss = og.SimpleSetup(env.si)
    ss.setStartAndGoalStates(env.state(*start), env.state(*goal))
    hybrid = None
    if name == "hybrid":
        hybrid = HybridPlanner(env.si, env)
        planner = hybrid
    else:
        planner = getattr(og, _CLASSES[name])(env.si)
        if name in ("rrtstar", "bitstar", "prmstar"):
            ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(env.si))
    ss.setPlanner(planner)
    t0 = time.perf_counter()
    status = ss.solve(seconds)
    elapsed = time.perf_counter() - t0
    out = {"time": elapsed, "status": int(status.getStatus().value), "simplification time": 0.0}
    exact = bool(ss.haveExactSolutionPath())
    out["solved"], out["approximate solution"] = exact, ss.haveSolutionPath() and not exact
    if not exact:
        return out
    if name in ("rrtconnect", "rrtconnect_rs"):
        t0 = time.perf_counter()
        ss.simplifySolution()
        out["simplification time"] = time.perf_counter() - t0
    path = ss.getSolutionPath()
    if hybrid is not None:
        m = hybrid.result.metrics
        got = measure(env, path, kappa=float(m["max_curvature"]), cusps=int(m.get("n_cusps", 0)))
        verified = bool(hybrid.result.ok)
    else:
        got = measure(env, path)
        kmax = env.world.robot.kappa_max * (1 + 1e-3)
        verified = got["clearance"] >= env.world.safety_margin - 1e-9 and got["kappa"] <= kmax
    out.update(
        {
            "solution length": got["length"],
            "peak curvature": got["kappa"],
            "min clearance": got["clearance"],
            "cusps": got["cusps"],
            "verified": verified,
        }
    )
    return out


def _value(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else "nan"
    return f"{v:.9g}" if isinstance(v, float) else str(v)


def status_enum() -> str:
    """OMPL's ``status`` enum line (``status|<name of 0>|<name of 1>|...``)."""
    from ompl import base as ob

    kinds = sorted(ob.PlannerStatus.PlannerStatusType, key=lambda k: k.value)
    kinds = [k for k in kinds if k != ob.PlannerStatus.TYPE_COUNT]
    # asString() names ABORT and INFEASIBLE "Unknown status" in these bindings: their own names
    names = [ob.PlannerStatus(k).asString() for k in kinds]
    names = [
        n if i == 0 or n != names[0] else k.name.title()
        for i, (n, k) in enumerate(zip(names, kinds, strict=True))
    ]
    return "|".join(["status", *names])


def write_log(path: Path, problem: str, setup: str, runs: dict, seconds: float, total: float):
    """Write one experiment in OMPL's benchmark log format (what ``readBenchmarkLog`` of
    ``ompl/_benchmark_statistics.py`` reads): header, the status enum, then per planner its
    settings, the run properties with their types and one ``v; v; ...;`` line per run."""
    import ompl

    n_runs = max((len(r) for r in runs.values()), default=0)
    lines = [
        f"OMPL version {getattr(ompl, '__version__', '2.0.1')}",
        f"Experiment {problem}",
        f"Running on {socket.gethostname()}",
        f"Starting at {datetime.datetime.now():%Y-%m-%d %H:%M:%S}",
        "<<<|",
        setup,
        "|>>>",
        "<<<|",
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "|>>>",
        "1 is the random seed",
        f"{seconds:g} seconds per run",
        "0 MB per run",
        f"{n_runs} runs per planner",
        f"{total:.6g} seconds spent to collect the data",
        "1 enum types",
        status_enum(),
        f"{len(runs)} planners",
    ]
    for name, rows in runs.items():
        lines += [
            LOG_NAMES[name],
            "0 common properties",
            f"{len(PROPERTIES)} properties for each run",
        ]
        lines += [f"{prop} {kind}" for prop, kind in PROPERTIES]
        lines.append(f"{len(rows)} runs")
        lines += ["".join(f"{_value(r.get(p))}; " for p, _ in PROPERTIES) for r in rows]
        lines.append(".")
    path.write_text("\n".join(lines) + "\n")


def summary(runs: dict) -> list[dict]:
    """One row per planner over every problem and run."""

    def med(rows, key):
        xs = [r[key] for r in rows if r.get(key) is not None]
        return statistics.median(xs) if xs else float("nan")

    table = []
    for name, rows in runs.items():
        ok = [r for r in rows if r["solved"]]
        table.append(
            {
                "planner": name,
                "runs": len(rows),
                "success %": 100.0 * len(ok) / max(1, len(rows)),
                "verified %": 100.0
                * sum(bool(r.get("verified")) for r in rows)
                / max(1, len(rows)),
                "time ms": 1e3 * med(rows, "time"),
                "length m": med(ok, "solution length"),
                "peak curvature 1/m": med(ok, "peak curvature"),
                "min clearance m": med(ok, "min clearance"),
                "cusps": med(ok, "cusps"),
            }
        )
    return table


def print_table(rows: list[dict]) -> None:
    keys = list(rows[0])
    cells = [[_cell(r[k]) for k in keys] for r in rows]
    width = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    print("| " + " | ".join(k.ljust(w) for k, w in zip(keys, width, strict=True)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in width) + "|")
    for c in cells:
        print("| " + " | ".join(v.ljust(w) for v, w in zip(c, width, strict=True)) + " |")


def _cell(v) -> str:
    if isinstance(v, float):
        return "inf" if v == float("inf") else f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def run(args) -> list[dict]:
    """Run every planner on every problem, write the logs to ``args.out``, print the table."""
    from hybridplan.ompl import Environment

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = [n.strip().lower() for n in args.ompl_planners.split(",") if n.strip()]
    unknown = sorted(set(names) - set(PLANNERS))
    if unknown:
        raise SystemExit(f"unknown planners {unknown}; valid: {', '.join(PLANNERS)}")
    every: dict[str, list] = {n: [] for n in names}
    for problem, desc in problems(args.ompl_worlds, args.ompl_random):
        t_all = time.perf_counter()
        envs = {
            "se2": Environment(desc, track=False),
            "reedsshepp": Environment(desc, space="reedsshepp", track=False),
        }
        w = envs["se2"].world
        start = (w.start.x, w.start.y, w.start.yaw or 0.0)
        goal = (w.goal.x, w.goal.y, w.goal.yaw or 0.0)
        runs: dict[str, list] = {}
        for name in names:
            env = envs["reedsshepp" if name.endswith("_rs") else "se2"]
            runs[name] = [
                run_once(env, name, start, goal, args.ompl_time, i + 1)
                for i in range(args.ompl_runs)
            ]
            every[name] += runs[name]
        setup = (
            f"hybridplan world {problem}: bounds {list(w.bounds)}, {len(w.obstacles)} obstacle "
            f"parts, margin {w.safety_margin} m, start {list(start)}, goal {list(goal)}"
        )
        total = time.perf_counter() - t_all
        write_log(out / f"{problem}.log", problem, setup, runs, args.ompl_time, total)
        print(f"{problem}: wrote {out / f'{problem}.log'}", flush=True)
    rows = summary(every)
    print_table(rows)
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/ompl", help="folder of the .log files")
    add_arguments(ap)
    run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main()
