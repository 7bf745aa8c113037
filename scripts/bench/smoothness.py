"""Smoothness of the PWB paths: the paper's objective against the smooth one, in one run.

For the bundled worlds and random worlds (:func:`hybridplan.world.generators.random_world`),
each solved with ``objective: paper`` and with ``objective: smooth`` at each weight given:
curvature sign changes per 10 m, largest and mean curvature jump at a joint, integral of
kappa^2 ds, length, clearance, peak curvature against the bound, the smooth stage's time and
the tracking deviation of the default tracker (all from ``hybridplan.solve``'s metrics plus
:func:`hybridplan.evaluation.metrics.smoothness_metrics`). Run by hand::

    OMP_NUM_THREADS=1 python scripts/bench/smoothness.py [--weights 0.3 1 3] [--random 200]

Prints the README's tables (markdown). Timings are medians of ``--repeats`` solves of each
bundled world, taken round-robin over the objectives (a slow spell hits all of them alike).

``--heading N`` adds random-heading worlds 0..N-1
(:func:`hybridplan.world.generators.random_heading_world`) solved with the defaults: sign
changes per 10 m, the largest joint jump where the gear stays, segments per metre and the
smoothing time, over all results and split into gear-route and plain results.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import numpy as np

import hybridplan as hp
from hybridplan.evaluation.metrics import smoothness_metrics
from hybridplan.world.generators import random_world
from hybridplan.world.model import world_from_dict

ROOT = Path(__file__).resolve().parents[2]
COLS = (
    "kappa_sign_changes_per_10m",
    "max_kappa_jump",
    "mean_kappa_jump",
    "integral_kappa2",
    "path_length",
    "min_clearance",
    "max_curvature",
    "smooth_ms",
    "max_deviation",
    "mean_deviation",
)


def measure(world, label: str, weight: float | None) -> dict | None:
    """One solve of ``world`` with the paper's objective (``weight`` None) or the smooth one."""
    if weight is None:
        w = dataclasses.replace(world, objective="paper")
    else:
        w = dataclasses.replace(world, objective="smooth", smoothness=weight)
    res = hp.solve(w)
    if not res.ok:
        return {"label": label, "status": res.status}
    m = res.metrics
    row = {"label": label, "status": "ok", **smoothness_metrics(res.curve)}
    for k in ("path_length", "min_clearance", "max_curvature", "kappa_limit"):
        row[k] = m.get(k)
    row["bounded"] = m["max_curvature"] <= m["kappa_limit"] * (1 + 1e-9)
    row["smooth_ms"] = 1e3 * m["timings"]["smooth"]
    row["max_deviation"] = m.get("max_deviation")
    row["mean_deviation"] = m.get("mean_deviation")
    return row


def configs(weights: list[float]) -> list[tuple[str, float | None]]:
    """``(label, weight)``: the paper's objective first, then each smooth weight."""
    return [("paper", None)] + [(f"smooth {w:g}", w) for w in weights]


def bundled(weights: list[float], repeats: int) -> None:
    """The per-world table of the bundled worlds."""
    worlds = [hp.load_world(p) for p in sorted((ROOT / "worlds").glob("*.yaml"))]
    cfg = configs(weights)
    rows: dict[tuple[str, str], list[dict]] = {}
    for _ in range(repeats):  # round-robin: world x objective, repeated
        for w in worlds:
            for label, wt in cfg:
                rows.setdefault((w.name, label), []).append(measure(w, label, wt))
    print(
        "| world | objective | sign changes / 10 m | max jump [1/m] | mean jump [1/m] | "
        "int kappa^2 ds [1/m] | length [m] | clearance [m] | peak kappa / bound [1/m] | "
        "smooth [ms] | max dev. [m] | mean dev. [m] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for w in worlds:
        for label, _ in cfg:
            rs = rows[(w.name, label)]
            r = rs[0]
            if r["status"] != "ok":
                print(f"| {w.name} | {label} | {r['status']} |" + " |" * 10)
                continue
            t = statistics.median(x["smooth_ms"] for x in rs)
            print(
                f"| {w.name} | {label} | {r['kappa_sign_changes_per_10m']:.1f} | "
                f"{r['max_kappa_jump']:.2f} | {r['mean_kappa_jump']:.2f} | "
                f"{r['integral_kappa2']:.2f} | {r['path_length']:.2f} | "
                f"{r['min_clearance']:.3f} | {r['max_curvature']:.2f} / {r['kappa_limit']:.2f} | "
                f"{t:.1f} | {r['max_deviation']:.3f} | {r['mean_deviation']:.3f} |"
            )


def random_worlds(weights: list[float], n: int) -> None:
    """Medians over ``n`` random worlds, each objective against the paper's on the same world."""
    cfg = configs(weights)
    res: dict[str, list[dict]] = {label: [] for label, _ in cfg}
    for seed in range(n):
        w = world_from_dict(random_world(seed))
        for label, wt in cfg:
            res[label].append(measure(w, label, wt))
    base = res["paper"]
    print(f"\nRandom worlds (seeds 0..{n - 1}), medians over the worlds solved by both:")
    print(
        "| objective | ok | sign changes / 10 m | max jump [1/m] | mean jump [1/m] | "
        "int kappa^2 ds | int kappa^2 ratio | length ratio | clearance [m] | within bound | "
        "smooth [ms] | smooth time ratio | max dev. [m] | mean dev. [m] | worse max dev. |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for label, _ in cfg:
        pairs = [
            (a, b)
            for a, b in zip(base, res[label], strict=True)
            if a["status"] == "ok" and b["status"] == "ok"
        ]
        ok = sum(r["status"] == "ok" for r in res[label])

        def med(k, pairs=pairs):
            return float(np.median([b[k] for _, b in pairs]))

        ratio = float(np.median([b["path_length"] / a["path_length"] for a, b in pairs]))
        k2 = float(
            np.median([b["integral_kappa2"] / max(a["integral_kappa2"], 1e-12) for a, b in pairs])
        )
        tr = float(np.median([b["smooth_ms"] / a["smooth_ms"] for a, b in pairs]))
        bounded = sum(b["bounded"] for _, b in pairs)
        worse = sum(b["max_deviation"] > a["max_deviation"] + 1e-9 for a, b in pairs)
        print(
            f"| {label} | {ok}/{n} | {med('kappa_sign_changes_per_10m'):.1f} | "
            f"{med('max_kappa_jump'):.2f} | {med('mean_kappa_jump'):.2f} | "
            f"{med('integral_kappa2'):.2f} | {k2:.2f} | {ratio:.4f} | "
            f"{med('min_clearance'):.3f} | {bounded}/{len(pairs)} | {med('smooth_ms'):.1f} | "
            f"{tr:.2f} | {med('max_deviation'):.3f} | {med('mean_deviation'):.3f} | "
            f"{worse}/{len(pairs)} |"
        )


def heading_worlds(n: int, degree: int = 2) -> None:
    """Medians over random-heading worlds ``0..n-1``, all results and gear / plain apart."""
    from hybridplan.world.generators import random_heading_world

    rows = []
    for seed in range(n):
        res = hp.solve(world_from_dict(random_heading_world(seed)), degree=degree, track=False)
        if res.curve is None:
            rows.append({"seed": seed, "status": res.status})
            continue
        c = res.curve
        same = c.directions[:-1] == c.directions[1:]
        rows.append(
            {
                "seed": seed,
                "status": res.status,
                "gear": "gear" in str(res.metrics.get("corridor", "")),
                "sc": smoothness_metrics(c)["kappa_sign_changes_per_10m"],
                "jump": float(c.curvature_jumps()[same].max(initial=0.0)),
                "per_m": c.n_segments / c.length,
                "length": c.length,
                "smooth_ms": 1e3 * res.metrics["timings"]["smooth"],
            }
        )
    ok = [r for r in rows if r["status"] == "ok"]
    print(f"\nRandom-heading worlds 0..{n - 1}, degree {degree}: {len(ok)}/{n} ok")
    print(
        "| results | n | sign changes / 10 m median | max | above 5 | max jump [1/m] median "
        "| segments / m median | smooth [ms] median |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, sel in (
        ("all", ok),
        ("gear route", [r for r in ok if r["gear"]]),
        ("plain", [r for r in ok if not r["gear"]]),
    ):
        if not sel:
            continue
        med = lambda k, sel=sel: float(np.median([r[k] for r in sel]))  # noqa: E731
        print(
            f"| {label} | {len(sel)} | {med('sc'):.2f} | {max(r['sc'] for r in sel):.2f} | "
            f"{sum(r['sc'] > 5 for r in sel)} | {med('jump'):.3f} | {med('per_m'):.2f} | "
            f"{med('smooth_ms'):.1f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--weights", type=float, nargs="+", default=None)
    ap.add_argument("--random", type=int, default=200, help="random worlds (0: none)")
    ap.add_argument("--repeats", type=int, default=5, help="solves per bundled world")
    ap.add_argument("--no-bundled", action="store_true")
    ap.add_argument("--heading", type=int, default=0, help="random-heading worlds (0: none)")
    ap.add_argument("--degree", type=int, default=2, help="degree of the random-heading solves")
    a = ap.parse_args()
    weights = a.weights if a.weights else [hp.World.__dataclass_fields__["smoothness"].default]
    t = time.perf_counter()
    if not a.no_bundled:
        bundled(weights, a.repeats)
    if a.random:
        random_worlds(weights, a.random)
    if a.heading:
        heading_worlds(a.heading, a.degree)
    print(f"\n({time.perf_counter() - t:.0f} s)")


if __name__ == "__main__":
    main()
