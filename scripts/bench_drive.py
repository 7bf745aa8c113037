"""The pure-pursuit drive and its distance metric, the current code against the former one
(kept in ``tests/drive_reference.py``), side by side on the slalom of issue 16.

For each number of gates: the path of ``hp.solve(slalom_world(n), route="graph",
track=False)`` is driven by :func:`hybridplan.tracking.pure_pursuit.track` (default adaptive
look-ahead) with the current loop and with the former one, alternately, ``--repeats`` times;
the table gives the medians [ms], the control steps, the cost per step [us] and whether the
two drives are identical float for float; the same for the deviation metric
(:func:`hybridplan.evaluation.metrics.distance_to_curve` of the driven positions). Run by
hand::

    OMP_NUM_THREADS=1 python scripts/bench_drive.py [--gates 100 300 1000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from drive_reference import bezier_distance, track_reference  # noqa: E402

import hybridplan as hp  # noqa: E402
from hybridplan.evaluation.metrics import distance_to_curve  # noqa: E402
from hybridplan.tracking.pure_pursuit import track  # noqa: E402
from hybridplan.world.generators import slalom_world  # noqa: E402
from hybridplan.world.model import world_from_dict  # noqa: E402

KEYS = ("t", "x", "y", "yaw", "v", "steer")


def timed(fn, *args, **kwargs):
    """``(seconds, result)`` of one call."""
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t, out


def row(n_gates: int, repeats: int) -> dict:
    """Medians of the current and former drive and distance metric on one slalom."""
    world = world_from_dict(slalom_world(n_gates))
    res = hp.solve(world, route="graph", track=False)
    if not res.ok:
        return {"gates": n_gates, "status": res.status}
    curve, robot = res.curve, world.robot
    warm = track(curve, robot)  # first calls: lazy imports, caches
    track_reference(curve, robot)
    distance_to_curve(curve, np.column_stack([warm.x, warm.y]))
    t_new, t_old, d_new, d_old, same = [], [], [], [], True
    for _ in range(repeats):
        s, a = timed(track, curve, robot)
        t_new.append(s)
        s, b = timed(track_reference, curve, robot)
        t_old.append(s)
        same &= all(np.array_equal(getattr(a, k), getattr(b, k)) for k in KEYS)
        X = np.column_stack([a.x, a.y])
        s, da = timed(distance_to_curve, curve, X)
        d_new.append(s)
        s, db = timed(bezier_distance, curve.control_points, X)
        d_old.append(s)
        same &= bool(np.array_equal(da, db))
    steps = len(a.t) - 1
    med = {k: statistics.median(v) for k, v in dict(tn=t_new, to=t_old, dn=d_new, do=d_old).items()}
    return {"gates": n_gates, "status": "ok", "steps": steps, "identical": same, **med}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gates", type=int, nargs="+", default=[100, 300, 1000])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(
        "| gates | steps | drive former [ms] | drive now [ms] | per step former / now [us] "
        "| speed-up | distance former / now [ms] | identical |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|:---:|")
    for n in args.gates:
        r = row(n, args.repeats)
        if r["status"] != "ok":
            print(f"| {n} | {r['status']} | | | | | | |")
            continue
        per_old, per_new = 1e6 * r["to"] / r["steps"], 1e6 * r["tn"] / r["steps"]
        print(
            f"| {n} | {r['steps']} | {1e3 * r['to']:.0f} | {1e3 * r['tn']:.0f} "
            f"| {per_old:.1f} / {per_new:.1f} | {r['to'] / r['tn']:.1f} "
            f"| {1e3 * r['do']:.0f} / {1e3 * r['dn']:.0f} | {'yes' if r['identical'] else 'NO'} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
