"""Benchmark of map worlds: from a map_server YAML to a decomposition and a whole solve.

    OMP_NUM_THREADS=1 python scripts/bench/maps.py [--rows 1000 --cols 1700 --res 0.03]
                                                   [--repeats 3] [--route graph]

Generates a warehouse map (shelves, grey unknown shelves and rooms, a slanted wall, specks)
in a temporary folder (specks cleared within 1.5 m of the start and the goal, so that the
robot can leave and reach them along their headings), then times, per repeat (after a
warm-up solve that imports everything): reading and classifying the map, the conservative
polygons, the whole ``load_world`` (both plus the world's checks), the eroded merged
decomposition, and ``hybridplan.solve(world, route=...)`` with its own stage timings.
Prints medians [ms].
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import hybridplan as hp
from hybridplan.world.gridpoly import grid_obstacles
from hybridplan.world.mapgen import warehouse_image
from hybridplan.world.maps import load_map, write_map


def _world(folder: Path, rows: int, cols: int, res: float) -> Path:
    img = warehouse_image(rows, cols, res, seed=0)
    h, w = rows * res, cols * res
    start, goal = (0.03 * w, 0.683 * h), (0.93 * w, 0.417 * h)  # on cross aisles, facing along
    for x, y in (start, goal):  # no speck within 1.5 m of the start or the goal
        r, c, k = int(rows - y / res), int(x / res), int(1.5 / res)
        sub = img[r - k : r + k, c - k : c + k]
        sub[sub == 0] = 254
    write_map(folder / "map.yaml", img, res)
    (folder / "world.yaml").write_text(
        "map: map.yaml\n"
        f"start: [{start[0]:.3f}, {start[1]:.3f}, 0.0]\n"
        f"goal: [{goal[0]:.3f}, {goal[1]:.3f}, 0.0]\n"
        "robot: {radius: 0.2}\nsafety_margin: 0.1\n"
    )
    return folder / "world.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1000)
    ap.add_argument("--cols", type=int, default=1700)
    ap.add_argument("--res", type=float, default=0.03)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--route", default="graph", choices=["graph", "ompl"])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = _world(Path(tmp), args.rows, args.cols, args.res)
        world = hp.load_world(path)
        hp.solve(world, route=args.route)  # warm-up: imports and first-use costs
        rows: dict[str, list[float]] = {}
        info = {}
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            grid = load_map(Path(tmp) / "map.yaml")
            t1 = time.perf_counter()
            pieces, _ = grid_obstacles(grid)
            t2 = time.perf_counter()
            world = hp.load_world(path)
            t3 = time.perf_counter()
            dec = hp.decompose(world, "merged", world.clearance)
            t4 = time.perf_counter()
            res = hp.solve(world, route=args.route)
            t5 = time.perf_counter()
            stage = {
                "read map": t1 - t0,
                "polygons": t2 - t1,
                "load_world (all)": t3 - t2,
                "decompose": t4 - t3,
                "YAML to decomposition": (t3 - t2) + (t4 - t3),
                "solve": t5 - t4,
            }
            for k, v in res.metrics.get("timings", {}).items():
                stage[f"  solve: {k}"] = v
            for k, v in stage.items():
                rows.setdefault(k, []).append(v)
            info = {
                "pixels": grid.blocked.size,
                "blocked pixels": int(grid.blocked.sum()),
                "pieces": len(pieces),
                "cells": len(dec.cells),
                "status": res.status,
                "path length [m]": round(res.metrics.get("path_length", float("nan")), 2),
            }
    print(f"map {args.cols} x {args.rows} pixels, {args.res} m, route {args.route}")
    for k, v in info.items():
        print(f"  {k}: {v}")
    print(f"{'stage':<28} | median [ms] | min [ms]")
    for k, v in rows.items():
        print(f"{k:<28} | {1e3 * statistics.median(v):11.1f} | {1e3 * min(v):8.1f}")


if __name__ == "__main__":
    main()
