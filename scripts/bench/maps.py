"""Benchmark of map worlds: from a map_server YAML to a decomposition and a whole solve.

    OMP_NUM_THREADS=1 python scripts/bench/maps.py [--rows 1000 --cols 1700 --res 0.03]
                                                   [--repeats 3] [--route graph]
                                                   [--kind warehouse|street] [--no-solve]

    # the scaling figures: a 1024 x 1024 street map at 1 m, a 100 x 100 m warehouse at 5 cm
    python scripts/bench/maps.py --kind street --rows 1024 --cols 1024 --res 1 --no-solve
    python scripts/bench/maps.py --rows 2048 --cols 2048 --res 0.05 --no-solve

Generates a warehouse map (shelves, grey unknown shelves and rooms, a slanted wall, specks)
in a temporary folder (specks cleared within 1.5 m of the start and the goal, so that the
robot can leave and reach them along their headings), then times, per repeat (after a
warm-up solve that imports everything): reading and classifying the map, the conservative
polygons, the whole ``load_world`` (both plus the world's checks), the eroded merged
decomposition, and ``hybridplan.solve(world, route=...)`` with its own stage timings.
Prints medians [ms] (wall clock, and the process's CPU time, steadier on a shared machine)
and the process's peak memory (maximum resident set size) [MB].
``--kind street`` draws street blocks (``street_image``, meant for about 1 m per pixel) with a
robot of radius 0.3 m instead; ``--no-solve`` stops at the decomposition.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import hybridplan as hp
from hybridplan.world.gridpoly import grid_obstacles
from hybridplan.world.mapgen import street_image, warehouse_image
from hybridplan.world.maps import load_map, write_map


def _street(folder: Path, rows: int, cols: int, res: float) -> Path:
    """A street map with poses at the free pixels farthest from the walls near two corners."""
    from scipy.ndimage import distance_transform_edt

    img = street_image(rows, cols, seed=0)
    dt = distance_transform_edt(img == 254)
    poses = []
    for r0, c0 in ((0, 0), (rows // 2, cols // 2)):
        sub = dt[r0 : r0 + rows // 2, c0 : c0 + cols // 2]
        r, c = np.unravel_index(int(np.argmax(sub)), sub.shape)
        poses.append(((c0 + c + 0.5) * res, (rows - 1 - r0 - r + 0.5) * res))
    return _write(folder, img, res, poses[0], poses[1], "", 0.3)


def _world(folder: Path, rows: int, cols: int, res: float) -> Path:
    img = warehouse_image(rows, cols, res, seed=0)
    h, w = rows * res, cols * res
    start, goal = (0.03 * w, 0.683 * h), (0.93 * w, 0.417 * h)  # on cross aisles, facing along
    for x, y in (start, goal):  # no speck within 1.5 m of the start or the goal
        r, c, k = int(rows - y / res), int(x / res), int(1.5 / res)
        sub = img[r - k : r + k, c - k : c + k]
        sub[sub == 0] = 254
    start, goal = (_clear_spot(img, res, p, 0.4) for p in (start, goal))
    return _write(folder, img, res, start, goal, ", 0.0", 0.2)


def _clear_spot(img, res: float, xy, need: float):
    """``xy`` [m], or when it is within ``need`` [m] of a non-free pixel (the layout scaled
    to another size put a shelf there) the centre of the most open pixel within 1.5 m."""
    from scipy.ndimage import distance_transform_edt

    rows = img.shape[0]
    r, c, k = int(rows - xy[1] / res), int(xy[0] / res), int(1.5 / res)
    sub = distance_transform_edt(img[r - k : r + k, c - k : c + k] == 254)
    if sub[k, k] * res >= need + res:
        return xy
    i, j = np.unravel_index(int(np.argmax(sub)), sub.shape)
    return ((c - k + j + 0.5) * res, (rows - 1 - (r - k + i) + 0.5) * res)


def _write(folder: Path, img, res: float, start, goal, yaw: str, radius: float) -> Path:
    """The map and a world file on it (margin 0.1 m); ``yaw`` is appended to both poses."""
    write_map(folder / "map.yaml", img, res)
    (folder / "world.yaml").write_text(
        "map: map.yaml\n"
        f"start: [{start[0]:.3f}, {start[1]:.3f}{yaw}]\n"
        f"goal: [{goal[0]:.3f}, {goal[1]:.3f}{yaw}]\n"
        f"robot: {{radius: {radius}}}\nsafety_margin: 0.1\n"
    )
    return folder / "world.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1000)
    ap.add_argument("--cols", type=int, default=1700)
    ap.add_argument("--res", type=float, default=0.03)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--route", default="graph", choices=["graph", "ompl"])
    ap.add_argument("--kind", default="warehouse", choices=["warehouse", "street"])
    ap.add_argument("--no-solve", action="store_true", help="stop at the decomposition")
    args = ap.parse_args()
    make = _street if args.kind == "street" else _world
    with tempfile.TemporaryDirectory() as tmp:
        path = make(Path(tmp), args.rows, args.cols, args.res)
        world = hp.load_world(path)
        if args.no_solve:  # warm-up: imports and first-use costs
            hp.decompose(world, "merged", world.clearance)
        else:
            hp.solve(world, route=args.route)
        rows: dict[str, list[float]] = {}
        cpus: dict[str, list[float]] = {}
        info = {}
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            c0 = time.process_time()
            grid = load_map(Path(tmp) / "map.yaml")
            t1 = time.perf_counter()
            c1 = time.process_time()
            pieces, _ = grid_obstacles(grid)
            t2 = time.perf_counter()
            c2 = time.process_time()
            world = hp.load_world(path)
            t3 = time.perf_counter()
            c3 = time.process_time()
            dec = hp.decompose(world, "merged", world.clearance)
            t4 = time.perf_counter()
            c4 = time.process_time()
            res = None if args.no_solve else hp.solve(world, route=args.route)
            t5 = time.perf_counter()
            stage = {
                "read map": t1 - t0,
                "polygons": t2 - t1,
                "load_world (all)": t3 - t2,
                "decompose": t4 - t3,
                "YAML to decomposition": (t3 - t2) + (t4 - t3),
            }
            if res is not None:
                stage["solve"] = t5 - t4
                for k, v in res.metrics.get("timings", {}).items():
                    stage[f"  solve: {k}"] = v
            for k, v in stage.items():
                rows.setdefault(k, []).append(v)
            cpu = {
                "read map": c1 - c0,
                "polygons": c2 - c1,
                "load_world (all)": c3 - c2,
                "decompose": c4 - c3,
                "YAML to decomposition": c4 - c2,
            }
            for k, v in cpu.items():
                cpus.setdefault(k, []).append(v)
            info = {
                "pixels": grid.blocked.size,
                "blocked pixels": int(grid.blocked.sum()),
                "pieces": len(pieces),
                "cells": len(dec.cells),
            }
            if res is not None:
                info["status"] = res.status
                info["path length [m]"] = round(res.metrics.get("path_length", float("nan")), 2)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux
    info["peak memory (max RSS) [MB]"] = round(peak, 1)
    print(f"{args.kind} map {args.cols} x {args.rows} pixels, {args.res} m, route {args.route}")
    for k, v in info.items():
        print(f"  {k}: {v}")
    print(f"{'stage':<28} | median [ms] | min [ms] | CPU median [ms]")
    for k, v in rows.items():
        c = f"{1e3 * statistics.median(cpus[k]):15.1f}" if k in cpus else ""
        print(f"{k:<28} | {1e3 * statistics.median(v):11.1f} | {1e3 * min(v):8.1f} | {c}")


if __name__ == "__main__":
    main()
