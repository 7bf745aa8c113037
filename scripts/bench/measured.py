"""The README's "Measured" tables: PWL and PWB on every bundled world with the OMPL route.

For every bundled world x {pwl, pwb}, ``hp.solve(world, method=..., route="ompl", seed=0)``
with default options otherwise, driven three times: the default (adaptive) look-ahead, the
paper's 15-sample look-ahead (``lookahead="paper"``) and a fixed 0.5 m look-ahead
(``lookahead_distance=0.5``). The path is the same in all three (same route and seed); the
status may differ, since a run whose footprint enters an obstacle is not ``ok``. Prints the
two markdown tables of the README. Run by hand::

    OMP_NUM_THREADS=1 python scripts/bench/measured.py
    OMP_NUM_THREADS=1 python scripts/bench --only measured
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import bundled_worlds  # noqa: E402

CSV = "measured.csv"
#: Label -> the tracker options of one run.
TRACKERS = {
    "adaptive": {},
    "paper": {"lookahead": "paper"},
    "0.5 m": {"lookahead_distance": 0.5},
}


def rows() -> list[dict]:
    """One row per world x method x tracker."""
    import hybridplan as hp

    out = []
    for path in bundled_worlds():
        world = hp.load_world(path)
        for method in ("pwl", "pwb"):
            for label, extra in TRACKERS.items():
                res = hp.solve(world, method=method, route="ompl", seed=0, **extra)
                m = res.metrics
                out.append(
                    {
                        "world": path.stem,
                        "method": method,
                        "tracker": label,
                        "status": res.status,
                        "reason": m.get("infeasible_reason", ""),
                        "margin": world.safety_margin,
                        **{
                            k: m.get(k)
                            for k in (
                                "path_length",
                                "execution_time",
                                "max_deviation",
                                "mean_deviation",
                                "max_curvature",
                                "min_clearance",
                                "min_footprint_clearance",
                                "n_cusps",
                            )
                        },
                    }
                )
    return out


def _f(v, spec: str) -> str:
    if v is None:
        return "-"
    if v == float("inf"):
        return "corners"
    return format(v, spec)


def tables(rs: list[dict]) -> list[str]:
    """The two markdown tables (default / paper side by side; 0.5 m look-ahead)."""
    by = {(r["world"], r["method"], r["tracker"]): r for r in rs}
    worlds = sorted({r["world"] for r in rs})
    L = [
        "| world | method | length [m] | driven [s] adaptive / paper | max dev. [m] adaptive /"
        " paper | mean dev. [m] adaptive / paper | peak curvature [1/m] | min clearance [m] |"
        " driven footprint clearance [m] adaptive / paper |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for w in worlds:
        for method in ("pwl", "pwb"):
            a, p = by.get((w, method, "adaptive")), by.get((w, method, "paper"))
            if a is None or p is None:
                continue

            def pair(k, spec, a=a, p=p):
                return f"{_f(a[k], spec)} / {_f(p[k], spec)}"

            flag = "" if a["status"] == "ok" else f" ({a['status']})"
            L.append(
                f"| {w} | {method.upper()}{flag} | {_f(a['path_length'], '.2f')} | "
                f"{pair('execution_time', '.1f')} | {pair('max_deviation', '.3f')} | "
                f"{pair('mean_deviation', '.3f')} | {_f(a['max_curvature'], '.2f')} | "
                f"{_f(a['min_clearance'], '.3f')} | {pair('min_footprint_clearance', '.3f')} |"
            )
    L += [
        "",
        "| world | PWL max dev. [m] | PWB max dev. [m] | PWL driven footprint clearance [m] |"
        " PWB driven footprint clearance [m] |",
        "|---|---|---|---|---|",
    ]
    for w in worlds:
        a, b = by.get((w, "pwl", "0.5 m")), by.get((w, "pwb", "0.5 m"))
        if a is None or b is None:
            continue
        L.append(
            f"| {w} | {_f(a['max_deviation'], '.3f')} | {_f(b['max_deviation'], '.3f')} | "
            f"{_f(a['min_footprint_clearance'], '.3f')} | "
            f"{_f(b['min_footprint_clearance'], '.3f')} |"
        )
    L.append("")
    L += [
        f"status not ok: {r['world']} {r['method']} {r['tracker']}: {r['status']} ({r['reason']})"
        for r in rs
        if r["status"] != "ok"
    ]
    return L


def run(args) -> list[dict]:
    """The bench section: measure, print both tables, return the rows (CSV)."""
    rs = rows()
    print("\n".join(["", *tables(rs)]))
    return rs


if __name__ == "__main__":
    run(None)
