"""Benchmark of map worlds: from a map_server YAML to a decomposition and a whole solve.

    OMP_NUM_THREADS=1 python scripts/bench/maps.py [--rows 1000 --cols 1700 --res 0.03]
                                                   [--repeats 3] [--route graph]
                                                   [--kind warehouse|street] [--no-solve]

    # the scaling figures: a 1024 x 1024 street map at 1 m, a 100 x 100 m warehouse at 5 cm
    python scripts/bench/maps.py --kind street --rows 1024 --cols 1024 --res 1 --no-solve
    python scripts/bench/maps.py --rows 2048 --cols 2048 --res 0.05 --no-solve
    # all of SCALING (1024 and 2048 a side), each map in a process of its own: one table
    OMP_NUM_THREADS=1 python scripts/bench/maps.py --scaling [--repeats 3]

Generates a warehouse map (shelves, grey unknown shelves and rooms, a slanted wall, specks)
in a temporary folder (specks cleared within 1.5 m of the start and the goal, so that the
robot can leave and reach them along their headings), then times, per repeat (after a
warm-up solve that imports everything): reading and classifying the map, the conservative
polygons, the whole ``load_world`` (both plus the world's checks), the eroded merged
decomposition, and ``hybridplan.solve(world, route=...)`` with its own stage timings.
Prints medians [ms] (wall clock, and the process's CPU time, steadier on a shared machine)
and the process's peak memory (maximum resident set size) [MB].
``--kind street`` draws street blocks (``street_image``, meant for about 1 m per pixel) with a
robot of radius 0.3 m instead; ``--no-solve`` stops at the decomposition; ``--json`` prints the
measurements as one JSON line. ``--scaling`` runs the maps of :data:`SCALING` (street and
warehouse maps of 1024 and 2048 pixels a side) without the solve, each in a process of its
own, and prints the CPU medians of reading the map, its polygons, ``load_world``, the
decomposition and both together, and per map the resident set size before the map, its peak,
and the peak of Python's own allocations over one load and decomposition (tracemalloc: numpy
arrays included, GEOS's geometries not).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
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


def generate(folder: Path, kind: str, rows: int, cols: int, res: float) -> Path:
    """Write the map of ``kind`` ("street" or "warehouse") and a world on it to ``folder``;
    returns the world file."""
    return (_street if kind == "street" else _world)(folder, rows, cols, res)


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


#: The maps of ``--scaling``: (kind, rows = cols, metres per pixel).
SCALING = (
    ("street", 1024, 1.0),
    ("warehouse", 1024, 0.05),
    ("warehouse", 2048, 0.05),
    ("street", 2048, 1.0),
)
#: The stages timed per repeat, in the order printed.
STAGES = ("read map", "polygons", "load_world (all)", "decompose", "YAML to decomposition")


def measure(args) -> dict:
    """Generate the map of ``args`` in a temporary folder (or take ``args.world``, a world file
    with its ``map.yaml`` beside it) and time its stages.

    Returns ``{"info": {...}, "wall": {stage: [s, ...]}, "cpu": {stage: [s, ...]}}``: sizes,
    the result of the solve (unless ``--no-solve``), the resident set size after the warm-up
    and at its peak [MB] and the peak of Python's own allocations (numpy arrays included, GEOS's
    not) over one load and decomposition [MB]."""
    rows: dict[str, list[float]] = {}
    cpus: dict[str, list[float]] = {}
    info: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        if args.world is not None:
            path, tmp = Path(args.world), Path(args.world).parent
        else:
            path = generate(Path(tmp), args.kind, args.rows, args.cols, args.res)
        rss_start = _max_rss_mb()
        world = hp.load_world(path)
        if args.no_solve:  # warm-up: imports and first-use costs
            hp.decompose(world, "merged", world.clearance)
        else:
            hp.solve(world, route=args.route)
        info["RSS after the warm-up [MB]"] = round(_max_rss_mb(), 1)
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
            stage = dict(zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t2), strict=True))
            if res is not None:
                stage["solve"] = t5 - t4
                for k, v in res.metrics.get("timings", {}).items():
                    stage[f"  solve: {k}"] = v
            for k, v in stage.items():
                rows.setdefault(k, []).append(v)
            cpu = dict(zip(STAGES, (c1 - c0, c2 - c1, c3 - c2, c4 - c3, c4 - c2), strict=True))
            for k, v in cpu.items():
                cpus.setdefault(k, []).append(v)
            info.update(
                {
                    "pixels": grid.blocked.size,
                    "blocked pixels": int(grid.blocked.sum()),
                    "pieces": len(pieces),
                    "cells": len(dec.cells),
                }
            )
            if res is not None:
                info["status"] = res.status
                info["path length [m]"] = round(res.metrics.get("path_length", float("nan")), 2)
        info["peak memory (max RSS) [MB]"] = round(_max_rss_mb(), 1)
        info["RSS before the map [MB]"] = round(rss_start, 1)
        tracemalloc.start()
        hp.decompose(hp.load_world(path), "merged", world.clearance)
        info["peak Python allocations [MB]"] = round(tracemalloc.get_traced_memory()[1] / 2**20, 1)
        tracemalloc.stop()
    return {"info": info, "wall": rows, "cpu": cpus}


def _max_rss_mb() -> float:
    """The process's peak resident set size so far [MB]: ``VmHWM`` of ``/proc/self/status``
    (of this program's own memory: ``ru_maxrss`` carries the parent's peak into a child on
    Linux), else ``ru_maxrss`` (kB on Linux)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def scaling(repeats: int) -> list[dict]:
    """One row per map of :data:`SCALING`, generated here and measured in a process of its own
    (so that the peak memory is that map's load and decomposition, not the generator's): CPU
    medians [ms] of the stages and the memory figures."""
    out = []
    for kind, n, res in SCALING:
        with tempfile.TemporaryDirectory() as tmp:
            path = generate(Path(tmp), kind, n, n, res)
            cmd = [sys.executable, __file__, "--world", str(path), "--repeats", str(repeats)]
            cmd += ["--no-solve", "--json"]
            done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        row = {"map": f"{kind} {n} x {n}, {res:g} m"}
        if done.returncode != 0:
            print(f"  !! {row['map']} failed: {done.stderr.strip().splitlines()[-1:]}")
            out.append(row)
            continue
        m = json.loads(done.stdout.strip().splitlines()[-1])
        row.update({"pieces": m["info"]["pieces"], "cells": m["info"]["cells"]})
        for k in STAGES:
            row[k] = 1e3 * statistics.median(m["cpu"][k])
        row["wall YAML to dec."] = 1e3 * statistics.median(m["wall"]["YAML to decomposition"])
        row["peak RSS [MB]"] = m["info"]["peak memory (max RSS) [MB]"]
        row["RSS before [MB]"] = m["info"]["RSS before the map [MB]"]
        row["peak Python [MB]"] = m["info"]["peak Python allocations [MB]"]
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1000)
    ap.add_argument("--cols", type=int, default=1700)
    ap.add_argument("--res", type=float, default=0.03)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--route", default="graph", choices=["graph", "ompl"])
    ap.add_argument("--kind", default="warehouse", choices=["warehouse", "street"])
    ap.add_argument("--no-solve", action="store_true", help="stop at the decomposition")
    ap.add_argument("--json", action="store_true", help="print the measurements as one JSON line")
    ap.add_argument("--world", help="time this map world (its map.yaml beside it) instead")
    ap.add_argument(
        "--scaling", action="store_true", help="the maps of SCALING, one process each: a table"
    )
    args = ap.parse_args(argv)
    if args.scaling:
        from common import table

        rows = scaling(args.repeats)
        cols = ["map", "pieces", "cells", *STAGES, "wall YAML to dec."]
        table(f"map scaling: CPU medians of {args.repeats} repeats [ms]", rows, cols, ".0f")
        mem = ["map", "RSS before [MB]", "peak RSS [MB]", "peak Python [MB]"]
        table("map scaling: memory (max RSS of each map's process)", rows, mem, ".1f")
        return
    m = measure(args)
    if args.json:
        print(json.dumps(m))
        return
    rows, cpus, info = m["wall"], m["cpu"], m["info"]
    what = args.world or f"{args.kind} map {args.cols} x {args.rows} pixels, {args.res} m"
    print(f"{what}, route {args.route}")
    for k, v in info.items():
        print(f"  {k}: {v}")
    print(f"{'stage':<28} | median [ms] | min [ms] | CPU median [ms]")
    for k, v in rows.items():
        c = f"{1e3 * statistics.median(cpus[k]):15.1f}" if k in cpus else ""
        print(f"{k:<28} | {1e3 * statistics.median(v):11.1f} | {1e3 * min(v):8.1f} | {c}")


if __name__ == "__main__":
    main()
