"""Curvature-continuous paths against the paper's quadratic ones, world by world.

For the bundled worlds (maps included when they load) and a few random worlds, solve with
``degree=2`` and ``degree=3`` (graph route, no tracking), and for random-heading worlds
(:func:`hybridplan.world.generators.random_heading_world`) and aisle worlds
(:func:`~hybridplan.world.generators.aisle_world`, footprint robots) with the default route,
where boxed-in poses take the gear route. One Markdown row per world: the route's corridor,
the largest curvature jump at a joint where the gear stays [1/m] (measured on the returned
curve), the length ratio, the smoothing stage's time ratio (best of ``--repeat``), the degree
returned, and whether both are verified (:func:`verified`: status ok, and the library's
independent check and the test oracle, both run here: clearance, or the footprint's for a
footprint robot, C2 joints, the curvature limit, the poses). Then one line per world kind:
degree-3 fallbacks, and how many worlds meet the targets (jump <= 0.05 1/m, length ratio
<= 1.02, time ratio <= 2).

Usage::

    OMP_NUM_THREADS=1 python scripts/bench/degree.py [--seeds 0 1 2 3 4] [--heading 0 1 2]
        [--aisles 0 1 2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))  # the independent oracle


def worlds(seeds, heading, aisles):
    """``(name, world, description, route)`` of each case (``route`` None: the default)."""
    from hybridplan.world.generators import aisle_world, random_heading_world, random_world
    from hybridplan.world.model import load_world, world_from_dict

    for f in sorted((ROOT / "worlds").glob("*.yaml")):
        try:
            yield f.stem, load_world(f), f, "graph"
        except Exception:  # noqa: BLE001 - a world kind this benchmark does not cover
            continue
    for s in seeds:
        d = random_world(s)
        yield f"random{s}", world_from_dict(d), d, "graph"
    for s in heading:
        d = random_heading_world(s)
        yield f"heading{s}", world_from_dict(d), d, None
    for s in aisles:
        d = aisle_world(s)
        yield f"aisle{s}", world_from_dict(d), d, None


def run(world, degree: int, repeat: int, route):
    """The result of the fastest of ``repeat`` solves and that solve's smoothing time [s]
    (each solve does its own work: the curvature outcomes it keeps live for that solve)."""
    import hybridplan as hp

    kw = {} if route is None else {"route": route}
    best = None
    for _ in range(repeat):
        r = hp.solve(world, degree=degree, track=False, **kw)
        t = r.metrics["timings"]["smooth"]
        if best is None or t < best[1]:
            best = (r, t)
    return best


def gear_jump(curve) -> float:
    """Largest curvature jump [1/m] at a joint where the gear stays (0 without one)."""
    j = curve.curvature_jumps()
    same = curve.directions[:-1] == curve.directions[1:]
    return float(j[same].max(initial=0.0))


def verified(world, desc, r) -> bool:
    """Status ok and, measured here on the returned curve, both independent checks: the
    library's (:func:`hybridplan.check_path`: the disc's clearance, or with a footprint the
    body's at poses along the curve; a cubic's C2 joints and rigorous curvature bound, a
    quadratic's exact peak curvature) and the test oracle's (C0, C1, C2, the poses; its own
    clearance for a disc, its own footprint distances for a footprint)."""
    from oracle import check, footprint_clearance

    import hybridplan as hp

    if r.status != "ok" or r.curve is None:
        return False
    c = r.curve
    chk = hp.check_path(world, c)
    if chk.get("curvature_bound", c.max_curvature) > world.robot.kappa_max * (1 + 1e-6):
        return False
    if chk.get("c2", 0.0) > 1e-6 * (1.0 + c.length):
        return False
    rep = check(desc, c)
    if world.robot.footprint is None:
        return bool(chk["clearance_ok"]) and rep.ok
    others = [p for p in rep.problems if not p.startswith("clearance")]  # the disc's
    body = footprint_clearance(desc, c) >= world.safety_margin - 1e-6
    return bool(chk["footprint_ok"]) and body and not others


def kind_of(name: str) -> str:
    """The world kind of a row: random, heading, aisle or bundled."""
    for k in ("random", "heading", "aisle"):
        if name.startswith(k) and name[len(k) :].isdigit():
            return k
    return "bundled"


def summary(rows: list) -> None:
    """One line per world kind (and all): fallbacks, jumps, lengths, times, verification."""
    print(
        "\n| kind | worlds | degree-3 fallbacks | jump d3 <= 0.05 | length d3/d2 <= 1.02 "
        "| time d3/d2 <= 2 | time ratio median | verified d2 | verified d3 |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    kinds = sorted({r["kind"] for r in rows}) + ["all"]
    for k in kinds:
        rs = [r for r in rows if k in ("all", r["kind"])]
        n = len(rs)
        print(
            f"| {k} | {n} | {sum(r['fallback'] for r in rs)} | {sum(r['j3'] <= 0.05 for r in rs)} "
            f"| {sum(r['length'] <= 1.02 for r in rs)} | {sum(r['time'] <= 2 for r in rs)} "
            f"| {statistics.median(r['time'] for r in rs):.2f} | {sum(r['v2'] for r in rs)} "
            f"| {sum(r['v3'] for r in rs)} |"
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    ap.add_argument("--heading", type=int, nargs="*", default=[])
    ap.add_argument("--aisles", type=int, nargs="*", default=[])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    import hybridplan as hp
    from hybridplan.world.model import load_world

    hp.solve(load_world(ROOT / "worlds" / "sparse.yaml"), degree=3, track=False)  # warm up
    print(
        "| world | corridor | max jump d2 [1/m] | max jump d3 [1/m] | length d3/d2 "
        "| smooth time d2 [ms] | smooth time d3 [ms] | ratio | degree returned | verified d2/d3 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    rows = []
    for name, w, desc, route in worlds(a.seeds, a.heading, a.aisles):
        r2, t2 = run(w, 2, a.repeat, route)
        r3, t3 = run(w, 3, a.repeat, route)
        if r2.curve is None or r3.curve is None:
            print(f"| {name} | | {r2.status} | {r3.status} | | | | | | |")
            continue
        j2, j3 = gear_jump(r2.curve), gear_jump(r3.curve)
        ratio = r3.curve.length / r2.curve.length
        fb = r3.metrics.get("degree_fallback")
        deg = f"{r3.curve.degree}" + (" (fallback)" if fb else "")
        v2, v3 = verified(w, desc, r2), verified(w, desc, r3)
        v = f"{'yes' if v2 else 'NO'}/{'yes' if v3 else 'NO'}"
        corr = r3.metrics.get("corridor", "")
        print(
            f"| {name} | {corr} | {j2:.3f} | {j3:.2g} | {ratio:.4f} | {1e3 * t2:.1f} "
            f"| {1e3 * t3:.1f} | {t3 / t2:.2f} | {deg} | {v} |",
            flush=True,
        )
        rows.append(
            {"kind": kind_of(name), "fallback": bool(fb), "j3": j3, "length": ratio,
             "time": t3 / t2, "v2": v2, "v3": v3}
        )  # fmt: skip
    if rows:
        summary(rows)
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
