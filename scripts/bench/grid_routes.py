"""Route lengths on grid maps against the grid's own optimum.

    OMP_NUM_THREADS=1 python scripts/bench/grid_routes.py [--queries 20] [--seed 0]
                                                          [--routes ompl,graph] [--out FILE.csv]

Maps (250 to 1000 pixels a side): street blocks at 1 m per pixel (``street_image``), floor
plans of rooms and doors at 0.1 m per pixel (``rooms_image``), both from
:mod:`hybridplan.world.mapgen`, and the bundled ``worlds/warehouse_map.yaml`` (its own robot).
The generated maps use a disc robot of radius 0.3 m and a margin of 0.1 m.

Per map, ``--queries`` start/goal pairs (no yaw) are drawn at pixel centres whose exact
clearance to the blocked squares and the map's edge is at least the clearance r, at least a
quarter of the map's diagonal apart and connected. The optimum is computed here, from the
pixels alone: Dijkstra (``scipy.sparse.csgraph``) over the centres that keep r, 8-connected
(a diagonal step only where both side neighbours keep r too), steps of 1 and sqrt 2 pixels.
An 8-connected path can be up to 8 % longer than the shortest path in the plane, so a ratio
below 1 is possible; it is a reference, not a bound.

Each query is loaded as a world file (``hybridplan.load_world``, as a user would) and solved
with ``hybridplan.solve(world, route=...)`` for each route kind. Prints, per map and route
kind and over all: queries, ok count, path length / optimum (median, p95, max over the ok
queries) and the median solve time (load excluded) [s]. ``--out`` writes one row per query
and route.
"""

from __future__ import annotations

import argparse
import csv
import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import hybridplan as hp
from hybridplan.world.mapgen import rooms_image, street_image
from hybridplan.world.maps import load_map, write_map

ROOT = Path(__file__).resolve().parents[2]
RADIUS, MARGIN = 0.3, 0.1


@dataclass(frozen=True)
class GridMap:
    """A map file and the robot that plans on it."""

    name: str
    yaml: Path
    robot: dict
    margin: float


def _maps(folder: Path) -> list[GridMap]:
    robot = {"radius": RADIUS}
    out = []
    for name, img, res in (
        ("street-256", street_image(256, 256, seed=1), 1.0),
        ("street-512", street_image(512, 512, seed=2), 1.0),
        ("street-1000", street_image(1000, 1000, seed=3), 1.0),
        ("rooms-300x500", rooms_image(300, 500, seed=4), 0.1),
        ("rooms-600", rooms_image(600, 600, seed=5), 0.1),
    ):
        out.append(GridMap(name, write_map(folder / f"{name}.yaml", img, res), robot, MARGIN))
    bundled = yaml.safe_load((ROOT / "worlds" / "warehouse_map.yaml").read_text())
    rb = {k: v for k, v in bundled["robot"].items()}
    out.append(
        GridMap(
            "warehouse_map",
            (ROOT / "worlds" / bundled["map"]).resolve(),
            rb,
            float(bundled.get("safety_margin", 0.2)),
        )
    )
    return out


def keeps_clearance(blocked: np.ndarray, r_px: float) -> np.ndarray:
    """True at the pixels whose centre is at least ``r_px`` [pixels] from every blocked pixel
    square and from the map's edge (exact: a square at offset (i, j) is at
    ``hypot(max(|i| - 1/2, 0), max(|j| - 1/2, 0))``)."""
    k = int(math.ceil(r_px + 0.5))
    i, j = np.mgrid[-k : k + 1, -k : k + 1]
    near = np.hypot(np.maximum(np.abs(i) - 0.5, 0), np.maximum(np.abs(j) - 0.5, 0)) < r_px
    ok = ~ndimage.binary_dilation(blocked, structure=near)
    h, w = blocked.shape
    edge = int(math.ceil(r_px - 0.5))  # centre c + 1/2 from the edge: keep c + 1/2 >= r
    if edge > 0:
        ok[:edge], ok[h - edge :], ok[:, :edge], ok[:, w - edge :] = False, False, False, False
    return ok


def grid_graph(ok: np.ndarray):
    """The 8-connected graph of the pixels ``ok`` (CSR, weights in pixels)."""
    h, w = ok.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, wts = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = ok[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)]
        r0, c0 = max(0, -dr), max(0, -dc)
        b = ok[r0 + dr : r0 + dr + a.shape[0], c0 + dc : c0 + dc + a.shape[1]]
        m = a & b
        if dr and dc:  # no corner cutting
            m &= ok[r0 + dr : r0 + dr + a.shape[0], c0 : c0 + a.shape[1]]
            m &= ok[r0 : r0 + a.shape[0], c0 + dc : c0 + dc + a.shape[1]]
        ii = idx[r0 : r0 + a.shape[0], c0 : c0 + a.shape[1]][m]
        jj = idx[r0 + dr : r0 + dr + a.shape[0], c0 + dc : c0 + dc + a.shape[1]][m]
        rows += [ii, jj]
        cols += [jj, ii]
        wts += [np.full(2 * len(ii), math.hypot(dr, dc))]
    n = h * w
    return coo_matrix(
        (np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()


def _queries(gm: GridMap, n: int, rng):
    """``n`` connected start/goal pixel pairs of ``gm`` and their 8-connected optimum [m]."""
    grid = load_map(gm.yaml)
    r = gm.margin + gm.robot.get("radius", 0.0)
    ok = keeps_clearance(grid.blocked, r / grid.resolution)
    G = grid_graph(ok)
    h, w = ok.shape
    lab, _ = ndimage.label(ok, structure=np.ones((3, 3)))
    sizes = np.bincount(lab.ravel())
    sizes[0] = 0
    cand = np.flatnonzero(lab.ravel() == np.argmax(sizes))
    diag = math.hypot(h, w)
    out = []
    while len(out) < n:
        s, g = rng.choice(cand, 2, replace=False)
        (sr, sc), (gr, gc) = divmod(int(s), w), divmod(int(g), w)
        if math.hypot(sr - gr, sc - gc) < diag / 4:
            continue
        d = dijkstra(G, indices=int(s), min_only=True)[int(g)]
        xy = [
            (
                grid.origin[0] + (c + 0.5) * grid.resolution,
                grid.origin[1] + (h - 1 - rr + 0.5) * grid.resolution,
            )
            for rr, c in ((sr, sc), (gr, gc))
        ]
        out.append((xy[0], xy[1], float(d) * grid.resolution))
    return out


def _write_world(folder: Path, gm: GridMap, start, goal) -> Path:
    p = folder / f"{gm.name}-query.yaml"
    p.write_text(
        yaml.safe_dump(
            {
                "map": str(gm.yaml),
                "start": [float(start[0]), float(start[1])],
                "goal": [float(goal[0]), float(goal[1])],
                "robot": gm.robot,
                "safety_margin": gm.margin,
            }
        )
    )
    return p


def _summary(rows: list[dict]) -> tuple:
    ok = [r for r in rows if r["ok"]]
    ratio = np.array([r["ratio"] for r in ok])
    t = np.array([r["solve_s"] for r in rows])
    if len(ratio) == 0:
        return len(rows), 0, math.nan, math.nan, math.nan, float(np.median(t))
    return (
        len(rows),
        len(ok),
        float(np.median(ratio)),
        float(np.percentile(ratio, 95)),
        float(ratio.max()),
        float(np.median(t)),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=20, help="queries per map")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--routes", default="ompl,graph")
    ap.add_argument("--maps", default="", help="comma-separated map names (default all)")
    ap.add_argument("--out", type=Path, default=None, help="CSV file, one row per query")
    args = ap.parse_args()
    routes = args.routes.split(",")
    rng = np.random.default_rng(args.seed)
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        maps = _maps(folder)
        if args.maps:
            maps = [m for m in maps if m.name in args.maps.split(",")]
        for gm in maps:
            for k, (s, g, best) in enumerate(_queries(gm, args.queries, rng)):
                path = _write_world(folder, gm, s, g)
                t0 = time.perf_counter()
                try:
                    world = hp.load_world(path)
                    err = ""
                except hp.HybridPlanError as e:
                    world, err = None, str(e).split(": ", 1)[-1][:120]
                load_s = time.perf_counter() - t0
                for route in routes:
                    row = dict(map=gm.name, query=k, route=route, optimum_m=best, load_s=load_s)
                    t0 = time.perf_counter()
                    if world is None:
                        row.update(ok=False, length_m=math.nan, ratio=math.nan, why=err)
                    else:
                        res = hp.solve(world, route=route)
                        length = float(res.metrics.get("path_length", math.nan))
                        row.update(
                            ok=bool(res.ok),
                            length_m=length,
                            ratio=length / best if res.ok else math.nan,
                            why="" if res.ok else res.message[:120],
                        )
                    row["solve_s"] = time.perf_counter() - t0
                    rows.append(row)
                    print(
                        f"{gm.name:<14} {k:3d} {route:<5} ok={row['ok']!s:<5} "
                        f"ratio={row['ratio']:.3f} load={load_s:.2f}s solve={row['solve_s']:.2f}s "
                        f"{row['why'][:80]}",
                        flush=True,
                    )
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with args.out.open("w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
    print()
    print(f"{'map':<14} | {'route':<5} | queries | ok  | ratio median | p95   | max   | solve [s]")
    names = [*dict.fromkeys(r["map"] for r in rows), "all"]
    for name in names:
        for route in routes:
            sel = [r for r in rows if r["route"] == route and name in ("all", r["map"])]
            n, ok, med, p95, mx, t = _summary(sel)
            print(
                f"{name:<14} | {route:<5} | {n:7d} | {ok:3d} | {med:12.3f} | {p95:5.3f} | "
                f"{mx:5.3f} | {t:9.2f}"
            )


if __name__ == "__main__":
    main()
