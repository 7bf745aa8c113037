"""Drivable from any pose: ``hybridplan.solve`` with default options against OMPL Reeds-Shepp.

On worlds of :func:`hybridplan.world.generators.random_heading_world` (random start and goal
headings next to walls and corners), in the same run and process:

* hybridplan: ``hp.solve(world)`` with default options (PWB, OMPL route, curvature limit,
  gear fallback, adaptive tracker), timed end to end;
* OMPL: RRTConnect in OMPL's Reeds-Shepp space (turning radius ``1 / kappa_max``), states
  checked by FCL with the robot's footprint inflated by the margin (``hp.FootprintChecker``,
  as an OMPL user would write it), OMPL's default motion resolution, then
  ``simplifySolution``; its path interpolated by OMPL about every centimetre.

Every world is timed after one uncounted solve of another (:data:`WARM_UP_SEED`), so that no
timed solve pays for lazy imports. Every path is checked here, sharing no code with the
library: Bezier points, tangents and the exact peak curvature of each quadratic segment
(closed form) are evaluated below; clearances are shapely distances of dense samples to the
obstacles and the bounds; the driven footprint is the robot's disc (or polygon) placed at the
tracker's poses, interpolated to 1 cm. Run standalone or as a section of the bench::

    OMP_NUM_THREADS=1 python scripts/bench/drivable.py --worlds 200 [--out DIR]
    OMP_NUM_THREADS=1 python scripts/bench --only drivable --drivable-worlds 200
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import shapely  # noqa: E402
from shapely.geometry import LineString, Polygon, box  # noqa: E402

CSV = "drivable.csv"
#: Sample spacing [m] of the dense checks.
STEP = 0.01
#: Relative tolerance of the curvature limit, absolute one [m] of the clearance (as the
#: library's own check: 1e-6).
KAPPA_TOL, CLEAR_TOL = 1e-6, 1e-6
nan = float("nan")


# ---------------------------------------------------------------- independent geometry
def bezier_points(P: np.ndarray, step: float = STEP) -> np.ndarray:
    """Points of quadratic Bezier segments ``P`` (M, 3, 2), at most ``step`` [m] apart."""
    out = []
    for p0, p1, p2 in P:
        n = max(2, int(math.ceil((np.linalg.norm(p1 - p0) + np.linalg.norm(p2 - p1)) / step)))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        out.append((1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2)
    return np.vstack(out)


def peak_curvature(P: np.ndarray) -> float:
    """Exact peak curvature [1/m] of quadratic Bezier segments ``P`` (M, 3, 2).

    With legs ``a = P1 - P0``, ``b = P2 - P1``: ``B' = 2((1-t) a + t b)``, ``B'' = 2(b - a)``,
    so ``B' x B'' = 4 (a x b)`` is constant and the curvature peaks where ``|B'|`` is
    smallest, at the projection of the origin on the segment from ``a`` to ``b``."""
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.where(dd > 0, -np.einsum("ij,ij->i", a, d) / np.where(dd > 0, dd, 1), 0), 0, 1)
    v = a + t[:, None] * d
    cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    nv = np.linalg.norm(v, axis=1)
    k = np.where(cross > 0, cross / np.maximum(2.0 * nv**3, 1e-300), 0.0)
    return float(k.max())


def obstacles_region(world):
    """The union of the world's obstacle polygons (shapely), or None."""
    return shapely.union_all([Polygon(o) for o in world.obstacles]) if world.obstacles else None


def clearances(world, region, pts: np.ndarray) -> np.ndarray:
    """Distance [m] of each point to the obstacles and the bounds; negative inside an
    obstacle or outside the bounds."""
    p = shapely.points(pts)
    bx = box(*world.bounds)
    d = np.where(shapely.contains(bx, p), shapely.distance(p, bx.exterior), -1.0)
    if region is not None:
        d = np.minimum(
            d, np.where(shapely.intersects(p, region), -1.0, shapely.distance(p, region))
        )
    return d


def footprint_clearance(world, region, poses: np.ndarray) -> float:
    """Smallest distance [m] of the robot's footprint at ``poses`` (N, 3) to the obstacles
    and the bounds (negative: it touches or leaves them)."""
    robot = world.robot
    if robot.footprint is None:
        return float(clearances(world, region, poses[:, :2]).min() - robot.radius)
    fp = np.asarray(robot.footprint, dtype=float)
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    xs = poses[:, :1] + c * fp[None, :, 0] - s * fp[None, :, 1]
    ys = poses[:, 1:2] + s * fp[None, :, 0] + c * fp[None, :, 1]
    polys = shapely.polygons(np.stack([xs, ys], axis=2))
    bx = box(*world.bounds)
    d = np.where(shapely.within(polys, bx), shapely.distance(polys, bx.exterior), -1.0)
    if region is not None:
        d = np.minimum(
            d, np.where(shapely.intersects(polys, region), -1.0, shapely.distance(polys, region))
        )
    return float(d.min())


def densify(poses: np.ndarray, step: float = STEP) -> np.ndarray:
    """Poses (N, 3) linearly interpolated so that consecutive ones are at most ``step`` apart
    (yaw interpolated along the shorter way)."""
    out = [poses[:1]]
    for p, q in zip(poses[:-1], poses[1:], strict=True):
        n = max(1, int(math.ceil(np.hypot(*(q[:2] - p[:2])) / step)))
        t = np.linspace(0, 1, n + 1)[1:, None]
        dyaw = math.remainder(q[2] - p[2], 2 * math.pi)
        xy = p[:2] + t * (q[:2] - p[:2])
        out.append(np.column_stack([xy, p[2] + t[:, 0] * dyaw]))
    return np.vstack(out)


def _angle(v: np.ndarray) -> float:
    return math.atan2(v[1], v[0])


def check_pwb(world, region, P: np.ndarray, d: np.ndarray) -> dict:
    """Independent checks of a PWB path: peak curvature, clearance, C0/C1 inside a gear,
    anti-parallel legs at cusps, headings at the ends."""
    kmax = world.robot.kappa_max
    out = {"kappa": peak_curvature(P)}
    out["kappa_ok"] = out["kappa"] <= kmax * (1 + KAPPA_TOL)
    out["clear"] = float(clearances(world, region, bezier_points(P)).min())
    out["clear_ok"] = out["clear"] >= world.clearance - CLEAR_TOL
    lo, li = P[:-1, 2] - P[:-1, 1], P[1:, 1] - P[1:, 0]
    scale = 1.0 + float(np.abs(P).max())
    same = d[:-1] == d[1:]
    out["c0"] = float(np.linalg.norm(P[:-1, 2] - P[1:, 0], axis=1).max(initial=0.0))
    out["c1"] = float(np.linalg.norm(lo - li, axis=1)[same].max(initial=0.0))
    cos = np.einsum("ij,ij->i", lo, li) / np.maximum(
        np.linalg.norm(lo, axis=1) * np.linalg.norm(li, axis=1), 1e-300
    )
    out["cusp_cos"] = float(cos[~same].max(initial=-1.0))
    hs, hg = d[0] * (P[0, 1] - P[0, 0]), d[-1] * (P[-1, 2] - P[-1, 1])
    out["heading_err"] = max(
        abs(math.remainder(_angle(hs) - world.start.yaw, 2 * math.pi)),
        abs(math.remainder(_angle(hg) - world.goal.yaw, 2 * math.pi)),
    )
    out["smooth_ok"] = bool(
        out["c0"] <= 1e-7 * scale
        and out["c1"] <= 1e-7 * scale
        and out["cusp_cos"] <= -1 + 1e-9
        and out["heading_err"] <= 1e-6
    )
    return out


def check_driven(world, region, P: np.ndarray, tracking) -> dict:
    """Independent checks of the driven run: footprint clearance, deviation from the path,
    distance of the last pose to the goal."""
    poses = densify(np.column_stack([tracking.x, tracking.y, tracking.yaw]))
    path = LineString(bezier_points(P))
    dev = shapely.distance(shapely.points(poses[:, :2]), path)
    fc = footprint_clearance(world, region, poses)
    goal = (world.goal.x, world.goal.y)
    return {
        "drive_clear": fc,
        "drive_touch": fc <= 0.0,
        "drive_dev": float(dev.max()),
        "drive_dev_ok": float(dev.max()) <= world.safety_margin,
        "drive_goal_dist": float(np.hypot(tracking.x[-1] - goal[0], tracking.y[-1] - goal[1])),
    }


def count_cusps(poses: np.ndarray) -> int:
    """Changes of the direction of travel along dense poses (N, 3): the sign of each step
    against the heading of its first pose (steps below 1e-9 m skipped)."""
    step = np.diff(poses[:, :2], axis=0)
    along = step[:, 0] * np.cos(poses[:-1, 2]) + step[:, 1] * np.sin(poses[:-1, 2])
    s = np.sign(along[np.linalg.norm(step, axis=1) > 1e-9])
    s = s[s != 0]
    return int(np.count_nonzero(np.diff(s)))


# ---------------------------------------------------------------- the OMPL baseline
def ompl_reeds_shepp(world, seed: int, time_limit: float) -> dict:
    """RRTConnect in the Reeds-Shepp space + ``simplifySolution``, as an OMPL user with a car
    would run it; the path interpolated by OMPL about every ``STEP`` metres."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    import hybridplan as hp

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    checker = hp.FootprintChecker(world, inflate=world.safety_margin)

    class Valid(ob.StateValidityChecker):
        def isValid(self, s):  # noqa: N802 (OMPL's name)
            return bool(checker.is_valid(s.getX(), s.getY(), s.getYaw()))

    space = ob.ReedsSheppStateSpace(1.0 / world.robot.kappa_max)
    bounds = ob.RealVectorBounds(2)
    xmin, ymin, xmax, ymax = world.bounds
    bounds.setLow(0, xmin)
    bounds.setLow(1, ymin)
    bounds.setHigh(0, xmax)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(Valid(si))
    start, goal = space.allocState(), space.allocState()
    for st, pose in ((start, world.start), (goal, world.goal)):
        st.setX(pose.x)
        st.setY(pose.y)
        st.setYaw(math.remainder(pose.yaw, 2 * math.pi))
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(si))
    t0 = time.perf_counter()
    found = ss.solve(time_limit) and ss.haveExactSolutionPath()
    t_plan = time.perf_counter() - t0
    if not found:
        return {"ompl_ok": False, "ompl_plan": t_plan}
    t0 = time.perf_counter()
    ss.simplifySolution(1.0)
    t_simp = time.perf_counter() - t0
    path = ss.getSolutionPath()
    length = float(path.length())
    path.interpolate(max(2, int(math.ceil(length / STEP)) + 1))
    poses = np.array([(s.getX(), s.getY(), s.getYaw()) for s in path.getStates()])
    region = obstacles_region(world)
    # the disc (or the footprint's circumscribed disc, as FCL inflates it) at every state
    clear = float(clearances(world, region, poses[:, :2]).min()) - world.robot.circumradius
    return {
        "ompl_ok": True,
        "ompl_length": length,
        "ompl_cusps": count_cusps(poses),
        "ompl_clear": clear,
        "ompl_violation": clear < world.safety_margin - CLEAR_TOL,
        "ompl_plan": t_plan,
        "ompl_simplify": t_simp,
        "ompl_time": t_plan + t_simp,
    }


# ---------------------------------------------------------------- one world
def _causes(res) -> str:
    """The attempts of a result, one ``stage what: outcome (reason)`` each."""
    parts = []
    for a in res.attempts or []:
        a = a if isinstance(a, dict) else a.to_dict()
        why = f" ({a['reason'][:90]})" if a.get("reason") else ""
        parts.append(f"{a['stage']} {a['what']}: {a['outcome']}{why}")
    return " | ".join(parts)


def measure_world(seed: int, time_limit: float = 1.0) -> dict:
    """hybridplan and the OMPL baseline on ``random_heading_world(seed)``, both checked."""
    import hybridplan as hp
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    world = world_from_dict(random_heading_world(seed))
    region = obstacles_region(world)
    row = {"seed": seed, "margin": world.safety_margin, "radius": world.robot.circumradius}
    row.update(ompl_reeds_shepp(world, 0, time_limit))
    t0 = time.perf_counter()
    try:
        res = hp.solve(world)
    except hp.HybridPlanError as e:  # solve should return a status; recorded as found
        row["time"] = time.perf_counter() - t0
        row.update(status="raised", reason=type(e).__name__, message=str(e), attempts="")
        return row
    row["time"] = time.perf_counter() - t0
    m = res.metrics
    row.update(status=res.status, reason=m.get("infeasible_reason", ""), message=res.message)
    row["n_cusps"] = m.get("n_cusps")
    for k, v in (m.get("timings") or {}).items():
        row[f"t_{k}"] = v
    if res.status != "ok":
        row["attempts"] = _causes(res)
    curve = res.curve
    if curve is not None and hasattr(curve, "control_points"):
        P = np.asarray(curve.control_points, dtype=float)
        d = np.asarray(curve.directions, dtype=int)
        row["length"] = float(np.linalg.norm(np.diff(bezier_points(P), axis=0), axis=1).sum())
        row["cusps"] = int(np.count_nonzero(np.diff(d)))
        row.update(check_pwb(world, region, P, d))
        if res.status == "ok" and res.tracking is not None:
            row.update(check_driven(world, region, P, res.tracking))
    return row


# ---------------------------------------------------------------- summary
def _med(xs) -> float:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.median(xs)) if xs else nan


def _pct(xs, q: float) -> float:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.percentile(xs, q)) if xs else nan


def planning_time(row: dict) -> float:
    """A solve's time [s] without the evaluation drive (its tracking and drive metrics)."""
    return row["time"] - row.get("t_tracking", 0.0) - row.get("t_metrics", 0.0)


def summary(rows: list[dict]) -> list[str]:
    """The markdown lines of the summary: table, targets, causes of every non-ok result."""
    n = len(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    base = [r for r in rows if r["ompl_ok"]]
    both = [r for r in ok if r["ompl_ok"]]
    ok_base = sum(r["status"] == "ok" for r in base)
    ratio = [r["length"] / r["ompl_length"] for r in both]
    drove = [r for r in ok if "drive_clear" in r]
    hp_t, om_t = _med([r["time"] for r in rows]), _med([r["ompl_time"] for r in base])
    hp_c, om_c = _med([r["cusps"] for r in ok]), _med([r["ompl_cusps"] for r in base])
    plan = [planning_time(r) for r in rows]
    L = [
        "| | hybridplan `solve` (defaults) | OMPL RRTConnect Reeds-Shepp + simplify |",
        "|---|---|---|",
        f"| success | {len(ok)} / {n} ok | {len(base)} / {n} |",
        f"| ok where OMPL found a route | {ok_base} / {len(base)} | |",
        f"| median length [m] (both) | {_med([r['length'] for r in both]):.2f} | "
        f"{_med([r['ompl_length'] for r in both]):.2f} |",
        f"| length / OMPL's: median, max | {_med(ratio):.3f}, {max(ratio, default=nan):.3f} | 1 |",
        f"| cusps: median, mean, max | {hp_c:.0f}, {np.mean([r['cusps'] for r in ok]):.2f}, "
        f"{max([r['cusps'] for r in ok], default=0)} | {om_c:.0f}, "
        f"{np.mean([r['ompl_cusps'] for r in base]):.2f}, "
        f"{max([r['ompl_cusps'] for r in base], default=0)} |",
        f"| clearance violations (dense) | {sum(not r['clear_ok'] for r in ok)} | "
        f"{sum(r['ompl_violation'] for r in base)} |",
        f"| ok above the curvature limit | {sum(not r['kappa_ok'] for r in ok)} | |",
        f"| ok not C1 / cusp legs not anti-parallel / headings missed | "
        f"{sum(not r['smooth_ok'] for r in ok)} | |",
        f"| driven: footprint touching / deviation above margin / goal > 0.1 m | "
        f"{sum(r['drive_touch'] for r in drove)} / {sum(not r['drive_dev_ok'] for r in drove)}"
        f" / {sum(r['drive_goal_dist'] > 0.1 for r in drove)} (of {len(drove)}) | |",
        f"| driven max deviation / margin: median, max | "
        f"{_med([r['drive_dev'] / r['margin'] for r in drove]):.2f}, "
        f"{max([r['drive_dev'] / r['margin'] for r in drove], default=nan):.2f} | |",
        f"| median time [ms] | {1e3 * hp_t:.0f} (solve, tracking included) | "
        f"{1e3 * om_t:.0f} (plan {1e3 * _med([r['ompl_plan'] for r in base]):.0f} + simplify "
        f"{1e3 * _med([r['ompl_simplify'] for r in base]):.0f}) |",
        f"| planning [ms] (all but the evaluation drive): median, p95 | {1e3 * _med(plan):.0f}, "
        f"{1e3 * _pct(plan, 95):.0f} ({_med(plan) / om_t:.1f} x OMPL's median) | |",
        "| median stages [ms]: decompose / route / smooth / timing + tracking | "
        + " / ".join(
            f"{1e3 * _med([r.get(f't_{k}') for r in rows]):.0f}"
            for k in ("decompose", "route", "smooth")
        )
        + f" / {1e3 * _med([r.get('t_timing', 0) + r.get('t_tracking', 0) for r in rows]):.0f}"
        + " | |",
        "",
        "Targets:",
        f"* 0 ok above the limit or with a driven collision: "
        f"{sum(not r['kappa_ok'] for r in ok)} and {sum(r['drive_touch'] for r in drove)}",
        f"* >= 97 % ok where OMPL finds a route: {100 * ok_base / max(len(base), 1):.1f} %",
        f"* fewer cusps than OMPL (median): {hp_c:.0f} against {om_c:.0f}",
        f"* length within 5 % (median ratio): {_med(ratio):.3f}",
        f"* median solve time <= OMPL plan + simplify: {1e3 * hp_t:.0f} against "
        f"{1e3 * om_t:.0f} ms",
        "",
    ]
    for r in rows:
        if r["status"] != "ok":
            L.append(
                f"not ok: seed {r['seed']}: {r['status']} ({r['reason']}): {r['message'][:200]}"
                f"\n    attempts: {r.get('attempts', '')}"
            )
    for r in ok:
        bad = [k for k in ("kappa_ok", "clear_ok", "smooth_ok") if not r[k]]
        bad += [k for k in ("drive_touch",) if r.get(k)]
        bad += [k for k in ("drive_dev_ok",) if k in r and not r[k]]
        if bad:
            L.append(f"ok but failed {bad}: seed {r['seed']}")
    return L


def add_arguments(parser) -> None:
    """``--drivable-worlds``, ``--drivable-first``: which random-heading worlds."""
    parser.add_argument("--drivable-worlds", type=int, default=200, help="number of worlds")
    parser.add_argument("--drivable-first", type=int, default=0, help="first seed")


#: Seed of the world measured once before the others and not counted: the libraries'
#: lazily imported parts (OMPL's, TOPPRA's, the solvers') load there, so that the timed
#: solves are "after import", as the speed targets are stated.
WARM_UP_SEED = 1_000_003


def measure(seeds, time_limit: float = 1.0, verbose: bool = True) -> list[dict]:
    """One checked row per seed (see :func:`measure_world`), after one uncounted solve of
    :data:`WARM_UP_SEED`'s world."""
    measure_world(WARM_UP_SEED, time_limit)
    rows = []
    for seed in seeds:
        r = measure_world(seed, time_limit)
        rows.append(r)
        if verbose:
            print(
                f"{seed:4d} {r['status']:10s} {r['reason']:9s} L {r.get('length', nan):6.2f}"
                f" / {r.get('ompl_length', nan):6.2f} cusps {r.get('cusps', -1)} / "
                f"{r.get('ompl_cusps', -1)} t {1e3 * r['time']:6.0f} / "
                f"{1e3 * r.get('ompl_time', nan):5.0f} ms k {r.get('kappa', nan):8.3g} "
                f"dev {r.get('drive_dev', nan):.3f} fc {r.get('drive_clear', nan):+.3f}",
                flush=True,
            )
    return rows


def run(args) -> list[dict]:
    """The bench section: measure, print the summary, return the rows (CSV)."""
    first = getattr(args, "drivable_first", 0)
    rows = measure(range(first, first + getattr(args, "drivable_worlds", 200)))
    print("\n".join(["", *summary(rows)]))
    return rows


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=200)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--out", default=None, help="folder for drivable.csv")
    a = ap.parse_args(argv)
    rows = measure(range(a.first, a.first + a.worlds))
    print("\n".join(["", *summary(rows)]))
    if a.out:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from common import write_csv

        Path(a.out).mkdir(parents=True, exist_ok=True)
        write_csv(Path(a.out), CSV, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
