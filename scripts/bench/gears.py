"""Drivable paths from any pose: hybridplan's gear planning against OMPL Reeds-Shepp.

On worlds of :func:`hybridplan.world.generators.random_heading_world` (random start/goal
headings next to walls and corners), in the same run:

* hybridplan: ``solve_gears`` (decompose + Reeds-Shepp gear route + per-gear PWB smoothing);
* OMPL: RRTConnect in OMPL's Reeds-Shepp space (turning radius 1 / kappa_max) +
  ``simplifySolution``, its path interpolated densely.

Every path is checked here with shapely alone (dense samples against the obstacles and the
bounds; curvature of the Bezier segments from their own derivatives, written out below), and
its shape measured: curvature sign changes per 10 m (steering sign, samples above 0.05 1/m),
the largest curvature jump at a joint where the gear stays, Bezier segments per metre and the
smoothing time. Run by hand:

    OMP_NUM_THREADS=1 python scripts/bench/gears.py --worlds 200 [--degree 3] [--csv out.csv]
"""

from __future__ import annotations

import argparse
import csv
import math
import time

import numpy as np
import shapely
from shapely.geometry import Polygon, box


def _bernstein_sum(C: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``sum_k C(m, k) t^k (1 - t)^(m - k) C_k`` for points ``C`` ``(S, m + 1, 2)``:
    ``(S, len(t), 2)``."""
    m = C.shape[1] - 1
    w = np.array([math.comb(m, k) * t**k * (1 - t) ** (m - k) for k in range(m + 1)])
    return np.einsum("kt,skd->std", w, C)


def signed_curvature(P: np.ndarray, d: np.ndarray, per: int = 401) -> np.ndarray:
    """Curvature ``(S, per)`` of Bezier segments of any degree times the gear (independent)."""
    n = P.shape[1] - 1
    t = np.linspace(0.0, 1.0, per)
    d1 = n * _bernstein_sum(np.diff(P, axis=1), t)
    d2 = n * (n - 1) * _bernstein_sum(np.diff(P, n=2, axis=1), t)
    cr = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    return d[:, None] * cr / np.linalg.norm(d1, axis=2) ** 3


def peak_curvature(P: np.ndarray) -> float:
    """Peak curvature of Bezier segments, by dense sampling (independent)."""
    return float(np.abs(signed_curvature(P, np.ones(len(P)))).max())


def shape(P: np.ndarray, d: np.ndarray, length: float) -> dict:
    """Sign changes per 10 m (samples above 0.05 1/m), the largest joint jump where the gear
    stays [1/m] and segments per metre."""
    k = signed_curvature(P, d, 101)
    s = np.sign(k.ravel()[np.abs(k.ravel()) > 0.05])
    jumps = np.abs(k[1:, 0] - k[:-1, -1])[d[:-1] == d[1:]]
    return {
        "sign_changes": 10.0 * np.count_nonzero(s[1:] != s[:-1]) / length,
        "jump": float(jumps.max(initial=0.0)),
        "per_m": len(P) / length,
    }


def clearance(world, pts: np.ndarray) -> float:
    """Smallest distance of ``pts`` to the obstacles and the bounds (shapely)."""
    b = box(*world.bounds)
    p = shapely.points(pts)
    d = shapely.distance(p, b.exterior)
    if world.obstacles:
        region = shapely.union_all([Polygon(o) for o in world.obstacles])
        d = np.minimum(
            d, np.where(shapely.intersects(p, region), -1.0, shapely.distance(p, region))
        )
    return float(d.min())


def bezier_samples(P: np.ndarray, spacing: float = 0.01) -> np.ndarray:
    """Points of Bezier segments of any degree, at most about ``spacing`` apart."""
    legs = np.linalg.norm(np.diff(P, axis=1), axis=2).sum(axis=1)
    n = int(np.clip(np.ceil(legs.max() / spacing), 8, 400))
    return _bernstein_sum(P, np.linspace(0.0, 1.0, n + 1)).reshape(-1, 2)


def ompl_baseline(world, seed: int, time_limit: float):
    """OMPL Reeds-Shepp RRTConnect + simplifySolution, densely interpolated."""
    import dataclasses

    from hybridplan.routing.collision import FootprintChecker
    from hybridplan.routing.gears import _solve_once

    robot = dataclasses.replace(world.robot, footprint=None, radius=world.robot.circumradius)
    w = dataclasses.replace(world, robot=robot)
    from ompl import util as ou

    checker = FootprintChecker(w, inflate=w.safety_margin)
    start = (world.start.x, world.start.y, world.start.yaw)
    goal = (world.goal.x, world.goal.y, world.goal.yaw)
    out = _solve_once(
        w,
        checker,
        start,
        goal,
        "reedsshepp",
        1.0 / world.robot.kappa_max,
        time_limit,
        seed,
        ou.LogLevel.LOG_WARN,
    )
    if out is None:
        return None
    _, poses, signs, length, t_plan, t_simp = out
    P = np.asarray(poses)
    cusps = int(np.count_nonzero(np.diff(np.asarray(signs))))
    return {
        "length": length,
        "cusps": cusps,
        "clear": clearance(world, P[:, :2]),
        "plan": t_plan,
        "simplify": t_simp,
    }


nan = float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=200)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=1.0)
    ap.add_argument("--csv", default=None)
    ap.add_argument("--degree", type=int, default=2, help="degree of the gear segments")
    args = ap.parse_args()

    from hybridplan.errors import HybridPlanError
    from hybridplan.pipeline.gears import solve_gears
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    rows = []
    for seed in range(args.first, args.first + args.worlds):
        world = world_from_dict(random_heading_world(seed))
        r = world.clearance
        kmax = world.robot.kappa_max
        row = {"seed": seed, "r": r}
        base = ompl_baseline(world, 0, args.time_limit)
        row["ompl_ok"] = base is not None
        if base:
            row.update({f"ompl_{k}": v for k, v in base.items()})
            row["ompl_time"] = base["plan"] + base["simplify"]
            row["ompl_violation"] = base["clear"] < r - 1e-9
        t0 = time.perf_counter()
        try:
            kw = {} if args.degree == 2 else {"degree": args.degree}
            out = solve_gears(world, args.time_limit, 0, **kw)
            row["status"], row["reason"] = out.status, out.reason
            row["message"] = out.message
        except HybridPlanError as e:
            out = None
            row["status"], row["reason"], row["message"] = "no_route", "route", str(e)
        row["time"] = time.perf_counter() - t0
        if out is not None and out.curve is not None:
            P = out.curve.control_points
            d = out.curve.directions
            row["length"] = out.curve.length
            row["cusps"] = int(np.count_nonzero(np.diff(d)))
            row["kappa"] = peak_curvature(P)
            row["kappa_ok"] = row["kappa"] <= kmax * (1 + 1e-6)
            row["clear"] = clearance(world, bezier_samples(P))
            row["clear_ok"] = row["clear"] >= r - 1e-6
            row.update(shape(P, d, out.curve.length))
            row["degree"] = out.curve.degree
            # C1 inside gear segments, anti-parallel legs at cusps, headings at the ends
            lo = P[:-1, -1] - P[:-1, -2]
            li = P[1:, 1] - P[1:, 0]
            same = d[:-1] == d[1:]
            c1 = np.linalg.norm(lo - li, axis=1)
            ang = np.einsum("ij,ij->i", lo, li) / np.maximum(
                np.linalg.norm(lo, axis=1) * np.linalg.norm(li, axis=1), 1e-300
            )
            row["c1"] = float(c1[same].max(initial=0.0))
            row["cusp_cos"] = float(ang[~same].max(initial=-1.0))
            hs = d[0] * (P[0, 1] - P[0, 0])
            hg = d[-1] * (P[-1, -1] - P[-1, -2])
            row["heading_err"] = max(
                abs(math.remainder(math.atan2(hs[1], hs[0]) - world.start.yaw, 2 * math.pi)),
                abs(math.remainder(math.atan2(hg[1], hg[0]) - world.goal.yaw, 2 * math.pi)),
            )
            for k in ("decompose", "route", "smooth"):
                row[f"t_{k}"] = out.timings.get(k, float("nan"))
            row["anchor_only"] = sum(g.source == "anchor" for g in out.gears)
            row["anchor_over"] = sum(g.anchor_max_curvature > kmax for g in out.gears)
        rows.append(row)
        print(
            f"{seed:4d} {row['status']:10s} {row.get('reason', ''):9s} "
            f"L {row.get('length', nan):6.2f} / {row.get('ompl_length', nan):6.2f} "
            f"cusps {row.get('cusps', -1)} / {row.get('ompl_cusps', -1)} "
            f"t {1e3 * row['time']:6.0f} / {1e3 * row.get('ompl_time', float('nan')):5.0f} ms "
            f"k {row.get('kappa', float('nan')):.3f} clr {row.get('clear', float('nan')) - r:+.4f} "
            f"ompl clr {row.get('ompl_clear', float('nan')) - r:+.4f}",
            flush=True,
        )
    summarise(rows)
    if args.csv:
        keys = sorted({k for row in rows for k in row})
        with open(args.csv, "w", newline="") as f:
            wr = csv.DictWriter(f, keys)
            wr.writeheader()
            wr.writerows(rows)


def summarise(rows: list[dict]) -> None:
    n = len(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    base = [r for r in rows if r["ompl_ok"]]
    both = [r for r in ok if r["ompl_ok"]]
    med = lambda v: float(np.median(v)) if len(v) else float("nan")  # noqa: E731
    print()
    print("| | hybridplan (gears) | OMPL Reeds-Shepp + simplify |")
    print("|---|---|---|")
    print(f"| success | {len(ok)} / {n} | {len(base)} / {n} |")
    print(f"| ok where OMPL found a route | {sum(r['ompl_ok'] for r in ok)} / {len(base)} | |")
    print(
        f"| median length [m] (both ok) | {med([r['length'] for r in both]):.2f} | "
        f"{med([r['ompl_length'] for r in both]):.2f} |"
    )
    ratio = [r["length"] / r["ompl_length"] for r in both]
    print(f"| length ratio median / max | {med(ratio):.3f} / {max(ratio, default=nan):.3f} | 1 |")
    print(
        f"| median cusps / mean | {med([r['cusps'] for r in ok]):.0f} / "
        f"{np.mean([r['cusps'] for r in ok]):.2f} | {med([r['ompl_cusps'] for r in base]):.0f} / "
        f"{np.mean([r['ompl_cusps'] for r in base]):.2f} |"
    )
    print(
        f"| clearance violations (dense, shapely) | "
        f"{sum(not r['clear_ok'] for r in ok)} | {sum(r['ompl_violation'] for r in base)} |"
    )
    print(f"| ok above the curvature limit | {sum(not r['kappa_ok'] for r in ok)} | |")
    print(
        f"| median time [ms] | {1e3 * med([r['time'] for r in rows]):.0f} | "
        f"{1e3 * med([r['ompl_time'] for r in base]):.0f} |"
    )
    for k in ("decompose", "route", "smooth"):
        print(f"| median {k} [ms] | {1e3 * med([r[f't_{k}'] for r in ok]):.0f} | |")
    print(
        f"| largest C1 residual / cusp leg cosine / heading error | "
        f"{max([r['c1'] for r in ok], default=0):.1e} / "
        f"{max([r['cusp_cos'] for r in ok], default=-1):.6f} / "
        f"{max([r['heading_err'] for r in ok], default=0):.1e} | |"
    )
    print(
        f"| gear segments returned as the anchor / anchors above the limit | "
        f"{sum(r.get('anchor_only', 0) for r in rows)} / "
        f"{sum(r.get('anchor_over', 0) for r in rows)} | |"
    )
    print(
        f"| curvature sign changes / 10 m median / max / above 5 | "
        f"{med([r['sign_changes'] for r in ok]):.2f} / "
        f"{max([r['sign_changes'] for r in ok], default=nan):.2f} / "
        f"{sum(r['sign_changes'] > 5 for r in ok)} | |"
    )
    print(
        f"| largest joint jump in a gear segment median / max [1/m] | "
        f"{med([r['jump'] for r in ok]):.3g} / {max([r['jump'] for r in ok], default=nan):.3g} | |"
    )
    print(
        f"| Bezier segments per metre median / max | {med([r['per_m'] for r in ok]):.2f} / "
        f"{max([r['per_m'] for r in ok], default=nan):.2f} | |"
    )
    print(f"| degree 3 returned | {sum(r.get('degree') == 3 for r in ok)} / {len(ok)} | |")
    bad = [r for r in rows if r["status"] != "ok"]
    for r in bad:
        print(f"not ok: seed {r['seed']}: {r['status']} ({r['reason']}): {r['message'][:160]}")


if __name__ == "__main__":
    main()
