"""Both trackers on the bundled worlds: the paper's 15-sample look-ahead and the adaptive one.

For every bundled world x {pwb, pwl}: the path of ``hp.solve(world, route="graph",
track=False)`` driven by :func:`hybridplan.tracking.pure_pursuit.track` with
``lookahead="paper"`` and ``lookahead="adaptive"`` (the default); prints the maximum and mean
deviation from the path [m] against the safety margin, the execution time [s] and the
smallest clearance of the driven footprint [m] (negative: it enters an obstacle), plus the
tracker's wall time. Run by hand::

    OMP_NUM_THREADS=1 python scripts/bench/tracking.py [--worlds DIR] [--method pwb pwl]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import hybridplan as hp
from hybridplan.evaluation.metrics import tracking_metrics
from hybridplan.routing.collision import FootprintChecker
from hybridplan.tracking.pure_pursuit import track

RULES = ("paper", "adaptive")


def rows(world_dir: Path, methods: list[str]) -> list[dict]:
    """One row per world x method x look-ahead rule."""
    out = []
    for path in sorted(world_dir.glob("*.yaml")):
        w = hp.load_world(path)
        checker = FootprintChecker(w)
        for method in methods:
            res = hp.solve(w, method=method, route="graph", track=False)
            if not res.ok:
                out.append({"world": w.name, "method": method, "status": res.status})
                continue
            for rule in RULES:
                tr = track(res.curve, w.robot, lookahead=rule)
                m = tracking_metrics(res.curve, tr, w.robot, checker.clearances)
                out.append(
                    {
                        "world": w.name,
                        "method": method,
                        "status": "ok",
                        "rule": rule,
                        "margin": w.safety_margin,
                        "wall": tr.wall_time,
                        **m,
                    }
                )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=Path, default=Path(__file__).resolve().parents[2] / "worlds")
    ap.add_argument("--method", nargs="+", default=["pwb", "pwl"], choices=["pwb", "pwl"])
    args = ap.parse_args()
    print(
        "| world | path | look-ahead | margin [m] | max dev. [m] | mean dev. [m] | within margin |"
        " execution [s] | min footprint clearance [m] | reached | tracker wall [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    n_bad = {r: 0 for r in RULES}
    for r in rows(args.worlds, args.method):
        if r["status"] != "ok":
            print(f"| {r['world']} | {r['method']} | {r['status']} | | | | | | | | |")
            continue
        inside = r["max_deviation"] < r["margin"]
        clear = r["min_footprint_clearance"]
        if r["method"] == "pwb" and not (inside and clear > 0):
            n_bad[r["rule"]] += 1
        print(
            f"| {r['world']} | {r['method']} | {r['rule']} | {r['margin']:.2f} | "
            f"{r['max_deviation']:.3f} | {r['mean_deviation']:.3f} | {'yes' if inside else 'NO'} |"
            f" {r['execution_time']:.1f} | {clear:.3f} | {r['reached_goal']} |"
            f" {1e3 * r['wall']:.1f} |"
        )
    for rule, n in n_bad.items():
        print(f"{rule}: {n} PWB paths leave the margin or touch an obstacle")


if __name__ == "__main__":
    main()
