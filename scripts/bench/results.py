"""Size and write time of ``result.json`` on long paths: the samples of the trajectory and of
the drive in ``result.json`` (the format written before ``format_version`` 2, built here from
the same result: their lists through the same rounding, ``json.dumps(indent=1)`` as the CLI
did) against ``result.json`` with their summaries plus the ``.npz`` companion file
(:func:`hybridplan.write_result`), and the time to read both back (:func:`hybridplan.read_result`).

The cases are slaloms (:func:`hybridplan.world.generators.slalom_world`, graph route, tracking
on): 300 gates give a path of about 1.3 km, 350 gates about 1.5 km. Each write is timed
``--result-repeats`` times (median): content (``to_dict``) + text + file. Runnable standalone::

    OMP_NUM_THREADS=1 python scripts/bench/results.py --result-gates 300 350
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

from common import fail, table

CSV = "results.csv"


def add_arguments(parser) -> None:
    """``--result-gates``: slalom sizes; ``--result-repeats``: timed writes per case."""
    parser.add_argument("--result-gates", type=int, nargs="+", default=[30, 300, 350])
    parser.add_argument("--result-repeats", type=int, default=5)


def _timed(fn, repeats: int) -> tuple[float, object]:
    """Median wall time [ms] of ``repeats`` calls of ``fn`` and its last value."""
    ts, out = [], None
    for _ in range(max(1, repeats)):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return 1e3 * statistics.median(ts), out


def _dense_text(res) -> str:
    """``result.json`` as written before format 2: the samples as lists, ``indent=1``."""
    from hybridplan.result import _jsonable

    d = res.to_dict()
    for key in ("trajectory", "tracking", "format_version", "version"):
        d.pop(key, None)
    for key in ("trajectory", "tracking"):
        obj = getattr(res, key)
        if obj is not None:
            last = "kappa" if key == "trajectory" else "steer"
            fields = ("t", "x", "y", "yaw", "v", last)
            d[key] = _jsonable({k: getattr(obj, k) for k in fields})
    return json.dumps(d, indent=1)


def _row(n_gates: int, repeats: int, folder: Path) -> dict:
    from hybridplan import read_result, solve, world_from_dict, write_result
    from hybridplan.world.generators import slalom_world

    res = solve(world_from_dict(slalom_world(n_gates)), route="graph")
    row = {
        "gates": n_gates,
        "status": res.status,
        "path [m]": res.metrics.get("path_length"),
        "segments": res.metrics.get("n_segments"),
        "samples": len(res.trajectory.t) if res.trajectory is not None else 0,
    }
    dense = folder / "dense.json"
    ms, _ = _timed(lambda: dense.write_text(_dense_text(res)), repeats)
    row["dense json [kB]"], row["dense write [ms]"] = dense.stat().st_size / 1e3, ms
    lean = folder / "result.json"
    ms, files = _timed(lambda: write_result(res, lean), repeats)
    row["json [kB]"] = lean.stat().st_size / 1e3
    companion = files[1]
    row["npz [kB]"] = companion.stat().st_size / 1e3 if companion else 0.0
    row["json+npz write [ms]"] = ms
    from hybridplan.resultfile import dumps

    ms, _ = _timed(lambda: lean.write_text(dumps(res.content())), repeats)
    row["json write [ms]"] = ms
    ms, back = _timed(lambda: read_result(lean), repeats)
    row["read both [ms]"] = ms
    row["same"] = "yes" if back.to_dict() == json.loads(lean.read_text()) else "NO"
    return row


def run(args) -> list[dict]:
    """One row per slalom size; prints the table."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.result_gates:
            try:
                rows.append(_row(n, args.result_repeats, Path(tmp)))
                print(f"  results: slalom {n} gates done", flush=True)
            except Exception as e:  # noqa: BLE001
                fail(f"results slalom {n}", e)
    cols = ["gates", "status", "path [m]", "segments", "samples", "dense json [kB]"]
    cols += ["dense write [ms]", "json [kB]", "json write [ms]", "npz [kB]"]
    cols += ["json+npz write [ms]", "read both [ms]", "same"]
    table("result.json: samples inside (before) against summaries + .npz (after)", rows, cols)
    return rows


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    run(ap.parse_args())
