"""Curvature-continuous paths against the paper's quadratic ones, world by world.

For the bundled worlds (maps included when they load) and a few random worlds, solve with
``degree=2`` and ``degree=3`` (graph route, no tracking), and for random-heading worlds
(:func:`hybridplan.world.generators.random_heading_world`) and aisle worlds
(:func:`~hybridplan.world.generators.aisle_world`, footprint robots) with the default route,
where boxed-in poses take the gear route. One Markdown row per world: the route's corridor,
the largest curvature jump at a joint where the gear stays [1/m] (measured on the returned
curve), the length ratio, the smoothing stage's time ratio (best of ``--repeat``), the degree
returned, and whether both are verified (status ok, the peak curvature within the limit and,
for disc robots, the independent oracle's clearance/C0/C1/C2/end checks; a footprint robot's
path is checked by the pipeline's own footprint check, which the status includes).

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
    """The result of the fastest of ``repeat`` solves and that solve's smoothing time [s]."""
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
    """Status ok, the curvature limit (the rigorous bound for cubics) and, for a disc robot,
    the oracle's checks."""
    from oracle import check

    if r.status != "ok" or r.curve is None:
        return False
    k = r.metrics.get("curvature_bound", r.metrics["max_curvature"])
    if k > world.robot.kappa_max * (1 + 1e-6):
        return False
    return world.robot.footprint is not None or check(desc, r.curve).ok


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
    ratios, lengths, jumps = [], [], []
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
        v = f"{'yes' if verified(w, desc, r2) else 'NO'}/{'yes' if verified(w, desc, r3) else 'NO'}"
        corr = r3.metrics.get("corridor", "")
        print(
            f"| {name} | {corr} | {j2:.3f} | {j3:.2g} | {ratio:.4f} | {1e3 * t2:.1f} "
            f"| {1e3 * t3:.1f} | {t3 / t2:.2f} | {deg} | {v} |",
            flush=True,
        )
        ratios.append(t3 / t2)
        lengths.append(ratio)
        jumps.append(j3)
    if ratios:
        print(
            f"\n{len(ratios)} worlds: time ratio median {statistics.median(ratios):.2f}, "
            f"<= 2 on {sum(x <= 2 for x in ratios)}; length ratio <= 1.02 on "
            f"{sum(x <= 1.02 for x in lengths)}; jump <= 0.05 on {sum(x <= 0.05 for x in jumps)}"
        )
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
