"""Per bundled world: size, build and solve time (median of repeats) of the PWB and PWL QPs in
the paper's corridor (one cell after the other; the pipeline uses safe regions instead).

Run by hand: ``OMP_NUM_THREADS=1 python scripts/bench_qp.py [--repeats 20]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial
from pathlib import Path

from hybridplan import load_world
from hybridplan.cells.decomposition import decompose
from hybridplan.routing.graph import graph_route
from hybridplan.smoothing.corridor import make_corridor
from hybridplan.smoothing.pwb import build_pwb
from hybridplan.smoothing.pwl import build_pwl
from hybridplan.smoothing.qp import solve_qp


def _median_ms(fn, repeats: int) -> tuple[float, object]:
    out, ts = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return 1e3 * statistics.median(ts), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--kind", default="merged", choices=["merged", "triangular"])
    args = ap.parse_args()
    root = Path(__file__).resolve().parents[1] / "worlds"
    print(
        f"{'world':16} {'method':6} {'seg/cell':>8} {'vars':>6} {'eq':>6} {'ineq':>6} "
        f"{'build ms':>9} {'solve ms':>9} {'solver':>18}"
    )
    for path in sorted(root.glob("*.yaml")):
        w = load_world(path)
        dec = decompose(w, args.kind, w.clearance)
        s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
        cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
        cor = make_corridor(dec, cells)
        for per_cell in (1, 2, 3):  # noqa: B007 - the first count that is feasible is kept
            prob = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw)
            if solve_qp(prob.qp).found:
                break
        build = partial(
            build_pwb, cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw
        )
        tb, prob = _median_ms(build, args.repeats)
        ts, sol = _median_ms(partial(solve_qp, prob.qp), args.repeats)
        q = prob.qp
        print(
            f"{path.stem:16} {'pwb':6} {per_cell:>8} {q.n:>6} {q.n_eq:>6} {q.n_in:>6} "
            f"{tb:>9.2f} {ts:>9.2f} {sol.solver:>18}"
        )
        tb, (qp, _, _) = _median_ms(partial(build_pwl, cor, w.start.xy, w.goal.xy), args.repeats)
        ts, sol = _median_ms(partial(solve_qp, qp), args.repeats)
        print(
            f"{path.stem:16} {'pwl':6} {'-':>8} {qp.n:>6} {qp.n_eq:>6} {qp.n_in:>6} "
            f"{tb:>9.2f} {ts:>9.2f} {sol.solver:>18}"
        )


if __name__ == "__main__":
    main()
