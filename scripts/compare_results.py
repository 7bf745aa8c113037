"""Save result.json for a fixed set of cases, or compare two saved sets byte for byte.

A refactoring must not change behaviour. This script pins it down:

* the six bundled worlds x {pwb, pwl} x {graph, ompl} route, tracking on;
* 50 random worlds of :func:`hybridplan.world.generators.random_world` (seeds 0..49) x {pwb with the
  OMPL route, pwl with the graph route}.

Usage::

    python scripts/compare_results.py snapshot DIR      # one JSON file per case
    python scripts/compare_results.py compare DIR_A DIR_B

Each case is written as ``NAME.json`` (its result.json) and, with a trajectory, ``NAME.npz``
(the samples of the trajectory and of the drive, :func:`hybridplan.write_result`).
``compare`` puts the geometry of format 3 (the cells, the route and the safe regions, kept
in the companion file) back where format 2 wrote it, removes the format keys, the wall-clock
fields (``metrics.timings``, ``qp_build_time``, ``qp_solve_time``, ``curvature_time``,
``nl_time``, ``nl_build_time``, the ``seconds`` of the attempts and of the summaries) and the
``attempts`` key itself, then compares the rest of
each file byte for byte, and the arrays of the ``.npz`` files value for value. Exit status 0 when
every case is identical, 1 otherwise (the differing cases and their first differing key are
printed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: keys added to result.json after the snapshot format was fixed (not compared)
NEW_KEYS = ("attempts",)


def cases():
    """(name, function, world, keyword arguments) of every case, in a fixed order."""
    from dataclasses import replace

    import hybridplan as hp
    from hybridplan.world.generators import random_world
    from hybridplan.world.model import load_world, world_from_dict

    bundled = []
    for f in sorted((ROOT / "worlds").glob("*.yaml")):
        try:
            bundled.append((f.stem, load_world(f)))
        except Exception:  # a map world or another kind that this snapshot does not cover
            continue
    for stem, w in bundled:
        for method in ("pwb", "pwl"):
            for route in ("graph", "ompl"):
                yield f"{stem}-{method}-{route}", hp.solve, w, dict(method=method, route=route)
    for seed in range(50):
        w = world_from_dict(random_world(seed))
        yield f"random{seed:02d}-pwb-ompl", hp.solve, w, dict(method="pwb", route="ompl")
        yield f"random{seed:02d}-pwl-graph", hp.solve, w, dict(method="pwl", route="graph")
    for seed in range(30):
        w = world_from_dict(random_world(seed, n_obstacles=25))
        yield f"crowded{seed:02d}-pwb-ompl", hp.solve, w, {}
    for stem, w in bundled:
        yield f"{stem}-paper-pwb", hp.solve, w, dict(route="graph", polytopes="paper")
        yield f"{stem}-paper-pwl", hp.solve, w, dict(method="pwl", route="graph", polytopes="paper")
        yield f"{stem}-nobound", hp.solve, w, dict(route="graph", curvature_limit=False)
        wide = replace(w, safety_margin=2.0)
        yield f"{stem}-wide-margin", hp.solve, wide, dict(route="graph", track=False)
        g = hp.solve(w, route="graph", method="pwl", track=False)
        if g.ok:
            user = g.curve.points
            yield f"{stem}-smooth-user", _smooth_user, w, dict(path=user)
    for stem, w in bundled[:2]:
        yield f"{stem}-pwb-nl", hp.solve, w, dict(method="pwb-nl", route="graph", track=False)


def _smooth_user(world, path):
    import hybridplan as hp

    return hp.smooth(path, world)


def snapshot(out: Path) -> int:
    """Solve every case and write its result.json as ``out/NAME.json`` (and its samples as
    ``out/NAME.npz``)."""
    from hybridplan import write_result

    out.mkdir(parents=True, exist_ok=True)
    n = 0
    for name, fn, w, kw in cases():
        write_result(fn(w, **kw), out / f"{name}.json")
        n += 1
    print(f"wrote {n} results to {out}")
    return 0


#: Arrays of the companion file that hold the geometry (compared as the JSON of format 2).
GEOMETRY_ARRAYS = ("route", "cells_xy", "cells_offsets", "regions_xy", "regions_offsets")


def _canonical(path: Path) -> dict:
    """A case's result.json with its geometry back in it, as format 2 held it (the cells, the
    route and ``metrics.regions`` from the companion file, rounded as JSON rounds them), and
    without the format keys: snapshots of both formats compare."""
    import numpy as np

    from hybridplan.result import _jsonable

    d = json.loads(path.read_text())
    d.pop("format_version", None)
    counts = d.pop("geometry", None)
    if counts is None:
        return d
    cells, route, regions = [], [], []
    if path.with_suffix(".npz").exists():
        with np.load(path.with_suffix(".npz")) as z:
            if "route" in z.files:
                off = z["cells_offsets"].tolist()
                cells = [z["cells_xy"][a:b] for a, b in zip(off[:-1], off[1:], strict=True)]
                off = z["regions_offsets"].tolist()
                regions = [z["regions_xy"][a:b] for a, b in zip(off[:-1], off[1:], strict=True)]
                route = z["route"]
    out = {}
    for k, v in d.items():  # format 2's key order: cells before cell_indices, route after
        if k == "cell_indices":
            out["cells"] = _jsonable(list(cells))
            out[k] = v
            out["route"] = _jsonable(route)
        elif k == "metrics" and regions:
            order = list(v)  # regions came just before n_regions
            at = order.index("n_regions") if "n_regions" in order else len(order)
            out[k] = dict(
                list(v.items())[:at] + [("regions", _jsonable(regions))] + list(v.items())[at:]
            )
        else:
            out[k] = v
    return out


def _strip(d):
    if isinstance(d, dict):
        from hybridplan.result import WALL_CLOCK_KEYS

        return {k: _strip(v) for k, v in d.items() if k not in WALL_CLOCK_KEYS + NEW_KEYS}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def _first_difference(a, b, path="") -> str:
    if type(a) is not type(b):
        return f"{path or '/'}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}/{k}: only in {'B' if k not in a else 'A'}"
            if a[k] != b[k]:
                return _first_difference(a[k], b[k], f"{path}/{k}")
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if x != y:
                return _first_difference(x, y, f"{path}[{i}]")
    return f"{path}: {a!r:.200} vs {b!r:.200}"


def _arrays_difference(a: Path, b: Path) -> str:
    """The first difference between the companion files of two results ('' if none)."""
    import numpy as np

    a, b = a.with_suffix(".npz"), b.with_suffix(".npz")
    if not (a.exists() and b.exists()):  # the samples: a companion with geometry only has none
        with_samples = [p for p in (a, b) if p.exists() and _has_samples(p)]
        if with_samples:
            return (
                f"{with_samples[0].name} has samples only in {'A' if with_samples[0] == a else 'B'}"
            )
        return ""
    with np.load(a) as za, np.load(b) as zb:
        fa = set(za.files) - {"format_version", "summaries", *GEOMETRY_ARRAYS}
        fb = set(zb.files) - {"format_version", "summaries", *GEOMETRY_ARRAYS}
        if fa != fb:
            return f"npz arrays {sorted(fa ^ fb)} only on one side"
        for k in sorted(fa):
            if za[k].shape != zb[k].shape or not np.array_equal(za[k], zb[k]):
                return f"npz array {k} differs"
    return ""


def _has_samples(p: Path) -> bool:
    import numpy as np

    with np.load(p) as z:
        return any(k.startswith(("trajectory_", "tracking_")) for k in z.files)


def compare(a_dir: Path, b_dir: Path) -> int:
    """Compare two snapshots; returns the exit status."""
    names = sorted(p.name for p in a_dir.glob("*.json"))
    missing = sorted(set(names) ^ {p.name for p in b_dir.glob("*.json")})
    bad = []
    for name in names:
        if name in missing:
            continue
        a = _strip(_canonical(a_dir / name))
        b = _strip(_canonical(b_dir / name))
        if json.dumps(a, indent=1) != json.dumps(b, indent=1):
            bad.append(f"{name}: {_first_difference(a, b)}")
        elif why := _arrays_difference(a_dir / name, b_dir / name):
            bad.append(f"{name}: {why}")
    for line in bad:
        print("DIFFERENT", line)
    for name in missing:
        print("MISSING", name)
    same = len(names) - len(bad) - len([n for n in missing if n in names])
    print(f"{same} of {len(names)} cases byte-identical (timing fields and attempts removed)")
    return 0 if not bad and not missing else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("snapshot", help="solve every case, write DIR/NAME.json")
    s.add_argument("dir", type=Path)
    c = sub.add_parser("compare", help="compare two snapshots")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "snapshot":
        return snapshot(args.dir)
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
