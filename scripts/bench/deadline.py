"""How closely a solve keeps its deadline: random-heading worlds solved with short deadlines.

For each deadline of ``--deadlines`` and each seed of ``random_heading_world``, one
``hp.solve(world, deadline=d)`` with default options otherwise, after the imports: its wall
time, how far it went past the deadline and its status (``timeout`` or a verdict). Prints one
row per deadline: the median and largest overrun [ms], how many solves stayed within
10 % + 50 ms of it, and the statuses::

    OMP_NUM_THREADS=1 python scripts/bench/deadline.py [--seeds 20] [--deadlines 0.05,0.1,0.2,0.4]
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--deadlines", default="0.05,0.1,0.2,0.4")
    args = ap.parse_args(argv)
    import hybridplan as hp
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    worlds = [world_from_dict(random_heading_world(s)) for s in range(args.seeds)]
    hp.solve(worlds[0])  # imports, not timed
    print(
        "| deadline [s] | overrun median [ms] | overrun max [ms] | within 10 % + 50 ms | statuses |"
    )
    print("|---|---|---|---|---|")
    for d in (float(v) for v in args.deadlines.split(",")):
        over, statuses = [], collections.Counter()
        for w in worlds:
            t = time.perf_counter()
            res = hp.solve(w, deadline=d)
            over.append(time.perf_counter() - t - d)
            statuses[res.status] += 1
        over = np.array(over)
        within = int(np.sum(over <= 0.1 * d + 0.05))
        st = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
        print(
            f"| {d:g} | {1e3 * np.median(over):.0f} | {1e3 * over.max():.0f} | "
            f"{within} / {len(worlds)} | {st} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
