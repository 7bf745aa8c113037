"""Footprint-true clearance: elongated robots in random aisle, shelf-row and bay worlds
(:func:`hybridplan.world.generators.aisle_world`), hybridplan against OMPL Reeds-Shepp with
the exact footprint (FCL, the margin) and OMPL's simplification.

For every world: success, path length, cusps, body clearance (poses sampled along each
path, heading from the path and its gear, the footprint polygon measured with shapely: a
violation is a body closer than the margin), and wall time (hybridplan's whole solve with the
drive, and its decomposition + route + smoothing as ``plan``; OMPL's plan + simplification);
a summary per planner, the cusps and lengths of both per world, and the cause of each
hybridplan miss (its status and the first words of its message), counted.

Run by hand (not in CI)::

    OMP_NUM_THREADS=1 python scripts/bench --only footprint --footprint-worlds 120
    OMP_NUM_THREADS=1 python scripts/bench/footprint.py --footprint-worlds 20
"""

from __future__ import annotations

import collections
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import fail, median, table  # noqa: E402

CSV = "footprint.csv"


def add_arguments(parser) -> None:
    """``--footprint-worlds N`` (seeds 0..N-1), ``--footprint-time-limit S`` (OMPL)."""
    parser.add_argument("--footprint-worlds", type=int, default=120)
    parser.add_argument("--footprint-time-limit", type=float, default=2.0)


def _cusps(states: np.ndarray) -> int:
    """Changes of gear along OMPL states: the motion against the yaw flips sign."""
    d = np.diff(states[:, :2], axis=0)
    along = d[:, 0] * np.cos(states[:-1, 2]) + d[:, 1] * np.sin(states[:-1, 2])
    g = np.sign(along[np.abs(along) > 1e-9])
    return int(np.count_nonzero(np.diff(g))) if len(g) else 0


def _dense_states(states: np.ndarray, step: float = 0.01) -> np.ndarray:
    """OMPL's states with positions and yaws interpolated about ``step`` [m] apart."""
    out = [states[:1]]
    for a, b in zip(states[:-1], states[1:], strict=True):
        n = max(1, int(math.ceil(np.linalg.norm(b[:2] - a[:2]) / step)))
        t = np.linspace(0, 1, n + 1)[1:, None]
        dyaw = math.remainder(b[2] - a[2], 2 * math.pi)
        xy = a[:2] + t * (b[:2] - a[:2])
        out.append(np.column_stack([xy, a[2] + t[:, 0] * dyaw]))
    return np.vstack(out)


def _ompl_row(world, time_limit: float) -> dict:
    from hybridplan.errors import HybridPlanError
    from hybridplan.evaluation.footprint import footprint_clearances
    from hybridplan.routing.ompl_route import plan_route

    t = time.perf_counter()
    try:
        r = plan_route(world, space="reedsshepp", time_limit=time_limit, simplify=True)
    except HybridPlanError as e:
        return dict(ok=False, seconds=time.perf_counter() - t, why=str(e)[:60])
    sec = time.perf_counter() - t
    body = float(footprint_clearances(world, _dense_states(r.states)).min())
    row = dict(ok=True, seconds=sec, length=r.length, cusps=_cusps(r.states), body=body)
    return dict(row, plan_seconds=sec)


def _hp_row(world) -> dict:
    import hybridplan as hp
    from hybridplan.evaluation.footprint import body_clearance

    t = time.perf_counter()
    res = hp.solve(world)  # default options: ok includes the drive
    sec = time.perf_counter() - t
    # the footprint pass's reason when the disc's pass failed first
    why = res.message.split("; with the footprint's own regions: ")[-1]
    tm = res.metrics.get("timings", {})
    row = dict(ok=res.status == "ok", seconds=sec, status=res.status, why=why[:90])
    row["plan_seconds"] = sum(tm.get(k, 0.0) for k in ("decompose", "route", "smooth"))
    row["tracker"] = res.metrics.get("tracker", "adaptive")
    if res.curve is not None:
        row.update(length=res.curve.length, cusps=res.curve.n_cusps)
        row["body"] = body_clearance(world, res.curve)[0]
    return row


def run(args) -> list[dict]:
    """One row per world and planner; prints the tables."""
    from hybridplan.world.generators import aisle_world
    from hybridplan.world.model import world_from_dict

    rows = []
    for seed in range(args.footprint_worlds):
        try:
            d = aisle_world(seed)
            w = world_from_dict(d)
        except Exception as e:  # noqa: BLE001
            fail(f"aisle_world({seed})", e)
            continue
        for planner, fn in (("hybridplan", _hp_row), ("ompl-rs", None)):
            try:
                r = fn(w) if fn else _ompl_row(w, args.footprint_time_limit)
            except Exception as e:  # noqa: BLE001
                fail(f"{planner} on {d['name']}", e)
                r = dict(ok=False, seconds=math.nan, why=f"raised {type(e).__name__}")
            r.update(world=d["name"], planner=planner, margin=w.safety_margin)
            r["violation"] = bool(r.get("body", math.inf) < w.safety_margin - 1e-6)
            rows.append(r)
        h, o = rows[-2], rows[-1]
        line = f"  {d['name']:>12}: hybridplan {h.get('status', '?'):>10} {h['seconds']:6.2f} s"
        line += f" | ompl-rs {'ok' if o['ok'] else 'none':>4} {o['seconds']:6.2f} s"
        print(line, flush=True)
    _report(rows)
    return rows


def _report(rows: list[dict]) -> None:
    by = collections.defaultdict(dict)
    for r in rows:
        by[r["world"]][r["planner"]] = r
    summary = []
    for planner in ("hybridplan", "ompl-rs"):
        rs = [r for r in rows if r["planner"] == planner]
        ok = [r for r in rs if r["ok"]]
        both = [w for w, p in by.items() if all(p.get(k, {}).get("ok") for k in p)]
        ratio = [by[w][planner]["length"] / by[w]["ompl-rs"]["length"] for w in both]
        summary.append(
            dict(
                planner=planner,
                ok=f"{len(ok)}/{len(rs)}",
                violations=sum(r["violation"] for r in rs if "body" in r),
                median_length=median([r["length"] for r in ok]) if ok else math.nan,
                length_ratio_both=median(ratio) if ratio else math.nan,
                median_cusps=median([r["cusps"] for r in ok]) if ok else math.nan,
                mean_cusps=float(np.mean([r["cusps"] for r in ok])) if ok else math.nan,
                median_body=median([r["body"] for r in ok]) if ok else math.nan,
                median_ms=1e3 * median([r["seconds"] for r in rs]),
                median_plan_ms=1e3 * median([r.get("plan_seconds", math.nan) for r in ok]),
            )
        )
    cols = list(summary[0])
    table("Footprint worlds: hybridplan vs OMPL Reeds-Shepp (exact footprint)", summary, cols)
    misses = collections.Counter(
        (r.get("status", "?"), re.sub(r"-?\d+(\.\d+)?", "#", r.get("why", ""))[:90])
        for r in rows
        if r["planner"] == "hybridplan" and not r["ok"]
    )
    _pairs(by)
    tight = sum(r.get("tracker") == "tight" for r in rows if r["planner"] == "hybridplan")
    print(f"hybridplan drives repeated with lookahead='tight' (the default's touched): {tight}")
    rs_ok = {w for w, p in by.items() if p.get("ompl-rs", {}).get("ok")}
    print(f"\nworlds where OMPL Reeds-Shepp found a route: {len(rs_ok)}")
    print("hybridplan misses (status, cause), count:")
    for (status, why), n in misses.most_common():
        print(f"  {n:4d}  {status}: {why}")


def _pairs(by: dict) -> None:
    """Per world where both planned: cusps fewer / equal / more, the length ratios."""
    both = [
        p for p in by.values() if all(p.get(k, {}).get("ok") for k in ("hybridplan", "ompl-rs"))
    ]
    if not both:
        return
    hc = np.array([p["hybridplan"]["cusps"] for p in both])
    oc = np.array([p["ompl-rs"]["cusps"] for p in both])
    ratio = np.array([p["hybridplan"]["length"] / p["ompl-rs"]["length"] for p in both])
    print(
        f"\nboth planned {len(both)}: hybridplan has fewer cusps on {int((hc < oc).sum())}, "
        f"as many on {int((hc == oc).sum())}, more on {int((hc > oc).sum())}; length ratio "
        f"min {ratio.min():.3f} median {np.median(ratio):.3f} max {ratio.max():.3f}, "
        f"within 5 %: {int((ratio <= 1.05).sum())}"
    )


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    run(ap.parse_args())
