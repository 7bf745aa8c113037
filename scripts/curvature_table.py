"""Plain PWB (the paper's QP) against curvature-bounded PWB, driven by pure pursuit.

For every bundled world: peak curvature, and the tracking of both paths with the paper's
look-ahead (15 samples of 0.1 s at 1 m/s) and with a short 0.5 m look-ahead (where steering
saturation shows), both with the paper's objective (``objective: paper``). Run by hand:
``OMP_NUM_THREADS=1 python scripts/curvature_table.py``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import hybridplan as hp
from hybridplan.evaluation.metrics import tracking_metrics
from hybridplan.routing.collision import FootprintChecker
from hybridplan.tracking.pure_pursuit import track


def main() -> None:
    root = Path(__file__).resolve().parents[1] / "worlds"
    print(
        "| world | path | peak curvature [1/m] | limit | max dev. 15 samples [m] | "
        "max dev. 0.5 m [m] | saturation 0.5 m [%] | smooth time [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for path in sorted(root.glob("*.yaml")):
        w = dataclasses.replace(hp.load_world(path), objective="paper")  # the paper's QP
        checker = FootprintChecker(w)
        for label, limit in (("plain", False), ("bounded", True)):
            r = hp.solve(w, route="graph", track=False, curvature_limit=limit)
            if not r.ok:
                print(f"| {w.name} | {label} | {r.status} | | | | | |")
                continue
            m1 = tracking_metrics(
                r.curve, track(r.curve, w.robot, lookahead="paper"), w.robot, checker.clearances
            )
            m2 = tracking_metrics(
                r.curve,
                track(r.curve, w.robot, lookahead="paper", lookahead_distance=0.5),
                w.robot,
                checker.clearances,
            )
            k = r.metrics["max_curvature"]
            print(
                f"| {w.name} | {label} | {k:.3g} | {w.robot.kappa_max:.2f} | "
                f"{m1['max_deviation']:.3f} | {m2['max_deviation']:.3f} | "
                f"{100 * m2['steering_saturation']:.1f} | "
                f"{1e3 * r.metrics['timings']['smooth']:.1f} |"
            )


if __name__ == "__main__":
    main()
