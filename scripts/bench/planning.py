"""Planning time on the bundled worlds, beside OMPL Reeds-Shepp + simplify in the same run.

For every bundled world (``worlds/*.yaml`` and ``worlds/footprint/*.yaml``), ``--repeats``
times, in one process after the imports:

* hybridplan: ``hp.solve(world)`` with default options; the planning time is the solve's
  time without the evaluation drive (its ``tracking`` and ``metrics`` stages), as in
  ``drivable.py``;
* the anchor: RRTConnect in OMPL's Reeds-Shepp space + ``simplifySolution`` with the same
  FCL footprint check (``drivable.ompl_reeds_shepp``).

Prints one row per world (medians [ms], the ratio, the status and the route kind kept) and
the median over the worlds::

    OMP_NUM_THREADS=1 python scripts/bench/planning.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from drivable import ompl_reeds_shepp  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _planning(res, seconds: float) -> float:
    t = res.metrics.get("timings", {})
    return seconds - t.get("tracking", 0.0) - t.get("metrics", 0.0)


def _kept(res) -> str:
    """The attempt that gave the result (or the last one)."""
    oks = [a for a in res.attempts if a["outcome"] == "ok" and a["stage"] == "smooth"]
    a = oks[-1] if oks else (res.attempts[-1] if res.attempts else None)
    return a["what"].split(" (")[0] if a else ""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    import hybridplan as hp

    files = sorted((ROOT / "worlds").glob("*.yaml")) + sorted(
        (ROOT / "worlds" / "footprint").glob("*.yaml")
    )
    hp.solve(hp.load_world(files[0]))  # imports, not timed
    print("| world | status | kept | planning [ms] | OMPL RS + simplify [ms] | ratio |")
    print("|---|---|---|---|---|---|")
    plans, anchors = [], []
    for f in files:
        world = hp.load_world(f)
        times, base = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            res = hp.solve(world)
            times.append(_planning(res, time.perf_counter() - t))
            o = ompl_reeds_shepp(world, 0, 1.0)
            base.append(o["ompl_time"] if o["ompl_ok"] else float("nan"))
        p, b = 1e3 * float(np.median(times)), 1e3 * float(np.nanmedian(base))
        plans.append(p)
        anchors.append(b)
        print(
            f"| {f.stem} | {res.status} | {_kept(res)} | {p:.0f} | {b:.0f} | {p / b:.1f} |",
            flush=True,
        )
    p, b = float(np.median(plans)), float(np.median(anchors))
    print(f"| **median** | | | **{p:.0f}** | **{b:.0f}** | **{p / b:.1f}** |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
