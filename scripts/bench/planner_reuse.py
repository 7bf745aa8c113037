"""Many queries on one map: one kept :class:`hybridplan.Planner` against a fresh solve per query.

For each world, ``--queries`` start/goal pairs are drawn (uniform positions whose disc keeps the
clearance, random yaws, at least a quarter of the map's diagonal apart; seeded). Each pair is
planned twice in the same process, side by side: by one planner kept for the whole world
(``planner.plan(start, goal)``: cells, eroded free space and FCL objects made once), and by
``hybridplan.solve`` of a world loaded afresh with those poses (load included, as a caller
without the planner object would do it). Both results are compared (status, length, peak
curvature): the kept values are exact, so they must agree. Tracking is off (planning only).

    OMP_NUM_THREADS=1 python scripts/bench/planner_reuse.py [--queries 10] [worlds ...]
    OMP_NUM_THREADS=1 python scripts/bench/planner_reuse.py --street 512 --queries 10

``--street N`` adds a generated street map of N x N cells at 1 m
(:func:`hybridplan.world.mapgen.street_image`, robot radius 0.3 m, margin 0.1 m: the maps of
the map-world benchmarks) to the worlds.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ["worlds/warehouse_map.yaml", "worlds/office.yaml", "worlds/field.yaml"]


def _poses(planner, n: int, seed: int) -> list[tuple[list[float], list[float]]]:
    """``n`` valid start/goal pairs of the planner's world."""
    from hybridplan.errors import WorldError

    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = planner.world.bounds
    far = 0.25 * math.hypot(xmax - xmin, ymax - ymin)
    out: list[tuple[list[float], list[float]]] = []
    while len(out) < n:
        a = [*rng.uniform([xmin, ymin], [xmax, ymax]), rng.uniform(-math.pi, math.pi)]
        b = [*rng.uniform([xmin, ymin], [xmax, ymax]), rng.uniform(-math.pi, math.pi)]
        if math.hypot(a[0] - b[0], a[1] - b[1]) < far:
            continue
        try:
            planner.query_world(a, b)
        except WorldError:
            continue
        out.append(([float(v) for v in a], [float(v) for v in b]))
    return out


def _summary(res) -> tuple:
    m = res.metrics
    return (res.status, round(m.get("path_length", float("nan")), 9), m.get("max_curvature"))


def measure(path: Path, queries: int, seed: int) -> dict:
    """The row of one world: times [ms] and whether the two ways agree."""
    import hybridplan as hp
    from hybridplan.world.model import world_from_dict

    text = yaml.safe_load(path.read_text())
    if isinstance(text, dict) and "map" in text:
        text["map"] = str((path.parent / text["map"]).resolve())
    t = time.perf_counter()
    planner = hp.Planner(hp.load_world(path), track=False)
    build = time.perf_counter() - t
    pairs = _poses(planner, queries, seed)
    kept, fresh, same = [], [], 0
    for a, b in pairs:
        t = time.perf_counter()
        r1 = planner.plan(a, b)
        kept.append(time.perf_counter() - t)
        t = time.perf_counter()
        r2 = hp.solve(world_from_dict(dict(text, start=a, goal=b), str(path)), track=False)
        fresh.append(time.perf_counter() - t)
        same += _summary(r1) == _summary(r2)
    ok = sum(1 for a, b in pairs if planner.plan(a, b).ok)
    return {
        "world": path.stem,
        "load": 1e3 * build,
        "first": 1e3 * kept[0],
        "kept": 1e3 * float(np.median(kept[1:])) if len(kept) > 1 else float("nan"),
        "fresh": 1e3 * float(np.median(fresh)),
        "ok": ok,
        "n": len(pairs),
        "same": same,
    }


def street_world(folder: Path, n: int) -> Path:
    """A world file on a generated ``n`` x ``n`` street map at 1 m per cell (poses: the most
    open free cells of the lower-left and upper-right quarters; each query draws its own)."""
    from scipy.ndimage import distance_transform_edt

    from hybridplan.world.mapgen import street_image
    from hybridplan.world.maps import write_map

    img = street_image(n, n, seed=0)
    dt = distance_transform_edt(img == 254)
    poses = []
    for r0, c0 in ((n // 2, 0), (0, n // 2)):
        sub = dt[r0 : r0 + n // 2, c0 : c0 + n // 2]
        r, c = np.unravel_index(int(np.argmax(sub)), sub.shape)
        poses.append((c0 + c + 0.5, n - 1 - (r0 + r) + 0.5))
    write_map(folder / f"street{n}.yaml", img, 1.0)
    path = folder / f"street{n}_world.yaml"
    (a, b), (c, d) = poses
    path.write_text(
        f"name: street{n}\nmap: street{n}.yaml\nstart: [{a}, {b}]\ngoal: [{c}, {d}]\n"
        "robot: {radius: 0.3}\nsafety_margin: 0.1\n"
    )
    return path


def main(argv: list[str] | None = None) -> int:
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="*", default=None)
    ap.add_argument("--queries", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--street", type=int, action="append", default=[], metavar="N")
    args = ap.parse_args(argv)
    import hybridplan as hp

    tmp = tempfile.TemporaryDirectory()
    worlds = list(args.worlds or ([] if args.street else DEFAULT))
    worlds += [str(street_world(Path(tmp.name), n)) for n in args.street]

    hp.solve(hp.load_world(ROOT / "worlds/sparse.yaml"), track=False)  # imports, not timed
    print(
        "| world | load [ms] | first query [ms] | later queries, median [ms] | fresh solve "
        "per query, median [ms] | ratio | ok | same results |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for w in worlds:
        r = measure((ROOT / w) if not Path(w).is_absolute() else Path(w), args.queries, args.seed)
        print(
            f"| {r['world']} | {r['load']:.0f} | {r['first']:.0f} | {r['kept']:.0f} | "
            f"{r['fresh']:.0f} | {r['fresh'] / r['kept']:.2f} | {r['ok']}/{r['n']} | "
            f"{r['same']}/{r['n']} |",
            flush=True,
        )
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
