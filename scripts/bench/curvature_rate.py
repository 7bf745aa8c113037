"""Who holds a steering-rate limit: the path or the time law, with degree 2 and degree 3.

Random-heading worlds (:func:`hybridplan.world.generators.random_heading_world`) with
``max_steering_rate_deg`` set, each solved with ``degree=2`` and ``degree=3`` and driven
(tracking on). Per solve: the curvature rate the limit allows at full speed
(``sigma = max_steering_rate / (wheelbase v_max)``), the path's largest ``|d kappa / ds|``
within its segments (exact for quadratic segments, a rigorous bound for cubic ones), its
curvature jumps where the gear stays, who holds the limit (``path`` or ``time law``), the
timed trajectory's steering-rate and steering-jump ratios (value / limit, checked on its
grid), the drive's peak steering rate against the limit, the timed trajectory's duration,
the drive's execution time and largest deviation from the path, and the path's peak
curvature. With ``--bundled`` the bundled worlds (``worlds/*.yaml``) are
solved too, on their default route, and a table compares their execution times (degree 3
against degree 2). Run by hand::

    OMP_NUM_THREADS=1 python scripts/bench/curvature_rate.py [--worlds 40] [--rate-deg 60]
        [--bundled]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=40)
    ap.add_argument("--rate-deg", type=float, default=60.0, help="max_steering_rate_deg")
    ap.add_argument("--bundled", action="store_true", help="also the bundled worlds")
    a = ap.parse_args(argv)
    import hybridplan as hp
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import load_world, world_from_dict

    t0 = time.perf_counter()
    rows = []
    cases = [(seed, world_from_dict(random_heading_world(seed))) for seed in range(a.worlds)]
    if a.bundled:
        from common import bundled_worlds

        cases += [(p.stem, load_world(p)) for p in bundled_worlds()]
    for seed, w in cases:
        robot = dataclasses.replace(w.robot, max_steering_rate=math.radians(a.rate_deg))
        w = dataclasses.replace(w, robot=robot)
        for degree in (2, 3):
            r = hp.solve(w, degree=degree)
            m = r.metrics
            row = {"seed": seed, "degree": degree, "status": r.status}
            if r.status == "ok" and r.trajectory is not None:
                lim = r.trajectory.limit_ratios
                row.update(
                    gear="gear" in str(m.get("corridor", "")),
                    returned=r.curve.degree,
                    sigma=m["curvature_rate_limit"],
                    rate=m["max_curvature_rate"],
                    jumps=m["curvature_rate_jumps"],
                    held=m["curvature_rate_held_by"],
                    traj_rate=lim.get("steering_rate", 0.0),
                    traj_jump=lim.get("steering_jump", 0.0),
                    drive=r.tracking.to_dict()["peak_steering_rate"] / robot.max_steering_rate,
                    duration=r.trajectory.duration,
                    execution=m.get("execution_time"),
                    deviation=m.get("max_deviation"),
                    peak=m.get("max_curvature"),
                )
            rows.append(row)
            print(row, flush=True)
    print(
        "\n| degree | ok | held by the path | by the time law | path rate / sigma median "
        "| trajectory steering rate / limit max | steering jump / limit max "
        "| drive peak steering rate / limit max |"
    )
    print("|---|---|---|---|---|---|---|---|")
    n_cases = len(cases)
    for degree in (2, 3):
        ok = [r for r in rows if r["degree"] == degree and r["status"] == "ok" and "held" in r]
        ratio = [r["rate"] / r["sigma"] for r in ok if r["rate"] is not None]
        print(
            f"| {degree} | {len(ok)}/{n_cases} | {sum(r['held'] == 'path' for r in ok)} "
            f"| {sum(r['held'] == 'time law' for r in ok)} | {np.median(ratio):.2f} "
            f"| {max(r['traj_rate'] for r in ok):.3f} | {max(r['traj_jump'] for r in ok):.3f} "
            f"| {max(r['drive'] for r in ok):.3f} |"
        )
    if a.bundled:
        _execution_table(rows)
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    return 0


def _execution_table(rows: list[dict]) -> None:
    """The bundled worlds' execution times, degree 3 against degree 2."""
    print(
        "\n| world | trajectory d2 [s] | trajectory d3 [s] | drive d2 [s] | drive d3 [s] "
        "| drive d3 / d2 | max deviation d2 / d3 [m] | peak curvature d2 / d3 [1/m] "
        "| degree returned |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    named = {}
    for r in rows:
        if isinstance(r["seed"], str) and "duration" in r:
            named.setdefault(r["seed"], {})[r["degree"]] = r
    shorter = 0
    for name, by in named.items():
        if 2 not in by or 3 not in by:
            print(f"| {name} | not ok with both degrees | | | | | | | |")
            continue
        d2, d3 = by[2], by[3]
        shorter += d3["execution"] <= d2["execution"]
        print(
            f"| {name} | {d2['duration']:.2f} | {d3['duration']:.2f} | {d2['execution']:.2f} "
            f"| {d3['execution']:.2f} | {d3['execution'] / d2['execution']:.3f} "
            f"| {d2['deviation']:.3f} / {d3['deviation']:.3f} "
            f"| {d2['peak']:.2f} / {d3['peak']:.2f} "
            f"| {d3['returned']} |"
        )
    print(f"\ndegree 3 driven no longer than degree 2 on {shorter} of {len(named)} bundled worlds")


if __name__ == "__main__":
    raise SystemExit(main())
