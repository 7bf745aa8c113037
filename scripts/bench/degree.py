"""Curvature-continuous paths against the paper's quadratic ones, world by world.

For the bundled worlds (maps included when they load) and a few random worlds, solve with
``degree=2`` and ``degree=3`` (graph route, no tracking) and print one Markdown row per world:
the largest curvature jump at a joint [1/m], the length ratio, the smoothing stage's time
ratio (best of ``--repeat``), the degree returned, and whether both are verified (status ok,
the independent oracle's clearance/C0/C1/C2/end checks, the peak curvature within the limit).

Usage::

    python scripts/bench/degree.py [--seeds 0 1 2 3 4] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))  # the independent oracle


def worlds(seeds):
    """``(name, world, description)`` of each case."""
    from hybridplan.world.generators import random_world
    from hybridplan.world.model import load_world, world_from_dict

    for f in sorted((ROOT / "worlds").glob("*.yaml")):
        try:
            yield f.stem, load_world(f), f
        except Exception:  # noqa: BLE001 - a world kind this benchmark does not cover
            continue
    for s in seeds:
        d = random_world(s)
        yield f"random{s}", world_from_dict(d), d


def run(world, degree: int, repeat: int):
    """The result of the fastest of ``repeat`` solves and that solve's smoothing time [s]."""
    import hybridplan as hp

    best = None
    for _ in range(repeat):
        r = hp.solve(world, degree=degree, route="graph", track=False)
        t = r.metrics["timings"]["smooth"]
        if best is None or t < best[1]:
            best = (r, t)
    return best


def verified(world, desc, r) -> bool:
    """Status ok, the oracle's checks and the curvature limit (the rigorous bound for cubics)."""
    from oracle import check

    if r.status != "ok" or r.curve is None:
        return False
    k = r.metrics.get("curvature_bound", r.metrics["max_curvature"])
    return check(desc, r.curve).ok and k <= world.robot.kappa_max * (1 + 1e-6)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    import hybridplan as hp
    from hybridplan.world.model import load_world

    hp.solve(load_world(ROOT / "worlds" / "sparse.yaml"), degree=3, track=False)  # warm up
    print(
        "| world | max jump d2 [1/m] | max jump d3 [1/m] | length d3/d2 | smooth time d2 [ms] "
        "| smooth time d3 [ms] | ratio | degree returned | verified d2/d3 |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    for name, w, desc in worlds(a.seeds):
        r2, t2 = run(w, 2, a.repeat)
        r3, t3 = run(w, 3, a.repeat)
        if r2.curve is None or r3.curve is None:
            print(f"| {name} | {r2.status} | {r3.status} | | | | | | |")
            continue
        j2, j3 = r2.metrics["max_kappa_jump"], r3.metrics["max_kappa_jump"]
        ratio = r3.curve.length / r2.curve.length
        fb = r3.metrics.get("degree_fallback")
        deg = f"{r3.curve.degree}" + (" (fallback)" if fb else "")
        v = f"{'yes' if verified(w, desc, r2) else 'NO'}/{'yes' if verified(w, desc, r3) else 'NO'}"
        print(
            f"| {name} | {j2:.3f} | {j3:.2g} | {ratio:.4f} | {1e3 * t2:.1f} | {1e3 * t3:.1f} "
            f"| {t3 / t2:.2f} | {deg} | {v} |"
        )
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
