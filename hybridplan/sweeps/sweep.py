"""Evaluation sweeps: run a suite's cases, one durable row per case, then a table and a figure.

The suite (a YAML file of worlds x methods x parameters) is read and expanded into cases by
:mod:`hybridplan.sweeps.suite`; see its docstring for the format. :func:`load_suite`, :class:`Case`
and :class:`SuiteError` are re-exported here.

Each case becomes one row of ``DIR/rows.jsonl``, appended and fsync'ed as the case finishes;
its ``case_id`` is a hash of the case's content (world content or generator arguments, method,
parameters), so that a rerun of the same suite skips the cases already done. At the end the
rows of the suite are exported to ``DIR/results.csv`` and drawn in ``DIR/sweep.png``. Each
row also records ``code_hash``, a hash of hybridplan's sources: a rerun after the code changed
does not recompute the old rows, but warns that the table mixes versions.

Cases run on local worker processes (``concurrent.futures``, fork server or spawn: a script
that calls :func:`run_sweep` needs the usual ``if __name__ == "__main__":`` guard) or on a Dask
``distributed`` cluster (:mod:`hybridplan.sweeps.executors`; Dask is imported only then). A case
that raises becomes a row with status ``"error"``; a case that kills its worker (a crash in a
native library) is found by rerunning the cases then in flight one at a time, and becomes such
a row too; the sweep goes on.
"""

from __future__ import annotations

import collections
import csv
import functools
import hashlib
import io
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from .executors import WARM_MODULES as WARM_MODULES
from .executors import Progress, run_dask, run_local
from .suite import MAX_CASES as MAX_CASES
from .suite import MAX_SUITE_BYTES as MAX_SUITE_BYTES
from .suite import PARAMS, Case, SuiteError, build_world, load_suite, suite_title

__all__ = ["Case", "SuiteError", "load_suite", "run_case", "run_sweep", "export_csv"]

#: The leading columns of a row, in order; metrics follow.
LEAD = [
    "case_id",
    "world",
    "world_source",
    "world_seed",
    "method",
    *PARAMS,
    "status",
    "message",
    "route_cells",
]


# ----------------------------------------------------------------------------- one case


def _value(v: Any) -> Any:
    """Plain JSON data: numpy values as Python ones, non-finite floats as "inf"/"-inf"/None
    (as in result.json), tuples and arrays as lists."""
    if hasattr(v, "tolist"):
        v = v.tolist()
    if isinstance(v, dict):
        return {str(k): _value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_value(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def _flatten(metrics: dict[str, Any]) -> dict[str, Any]:
    """Metrics as row columns: ``timings`` as ``time_<stage>``, other mappings as
    ``<key>_<subkey>``; a name taken by a lead column gets the prefix ``metric_``."""
    out = {}
    for k, v in metrics.items():
        items = (
            [(f"{'time' if k == 'timings' else k}_{s}", x) for s, x in v.items()]
            if isinstance(v, dict)
            else [(k, v)]
        )
        for name, x in items:
            out[name if name not in LEAD else f"metric_{name}"] = _value(x)
    return out


def _row(case: Case) -> dict[str, Any]:
    return {
        "case_id": case.case_id,
        "world": case.world,
        "world_source": case.world_source,
        "world_seed": case.world_seed,
        "method": case.method,
        **case.params,
        "status": "error",
        "message": "",
        "code_hash": code_hash(),
    }


def run_case(case: Case) -> dict[str, Any]:
    """Run one case; returns its row. Never raises: a failure is a row with status "error".

    Parameters
    ----------
    case : Case
        A case from :func:`load_suite`.

    Returns
    -------
    dict
        The row: the lead columns (``case_id``, world, method, every parameter, ``status``,
        ``message``, ``route_cells``), the result's metrics (timings as ``time_<stage>`` [s]),
        ``wall_time`` [s] and ``code_hash``; plain JSON values.
    """
    from ..options import Options

    t0 = time.perf_counter()
    row = _row(case)
    try:
        planner = planner_for(case)
        row["margin"] = planner.world.safety_margin
        q = {k: v for k, v in case.params.items() if k != "margin"}
        res = planner.plan(options=Options.from_mapping(q, method=case.method))
        row.update(
            status=res.status,
            message=res.message,
            route_cells=len(res.cells),
            **{"lambda": res.options.get("lambda", case.params["lambda"])},
        )
        row.update(_flatten(res.metrics))
    except Exception as e:  # a bug or a generator failure: a row, not a crashed sweep
        row.update(status="error", message=f"{type(e).__name__}: {e}"[:2000])
    row["wall_time"] = time.perf_counter() - t0
    return row


#: Planners kept per worker process, by world (:func:`planner_for`).
_PLANNERS: collections.OrderedDict = collections.OrderedDict()
#: How many worlds' planners a worker keeps.
KEPT_PLANNERS = 4


def planner_for(case: Case):
    """The :class:`~hybridplan.planner.Planner` of ``case``'s world, built once per worker
    process for every case of that world (its methods and parameters share the cells; the
    results are those of a fresh solve).

    Parameters
    ----------
    case : Case

    Returns
    -------
    Planner
    """
    from ..planner import Planner

    key = _digest_world(case)
    planner = _PLANNERS.get(key)
    if planner is None:
        planner = _PLANNERS[key] = Planner(build_world(case))
        while len(_PLANNERS) > KEPT_PLANNERS:
            _PLANNERS.popitem(last=False)
    else:
        _PLANNERS.move_to_end(key)
    return planner


def _digest_world(case: Case) -> str:
    """What :func:`build_world` builds ``case``'s world from, as a digest."""
    what = (
        case.world_source,
        case.world_data,
        case.generator,
        case.generator_args,
        case.world_seed,
        case.params.get("margin"),
    )
    text = json.dumps(what, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """A short hash of hybridplan's Python sources, as this process sees them.

    Rows computed by different code are told apart (a rerun does not recompute them, but
    says so). Computed once per process.

    Returns
    -------
    str
        The first 12 hex digits of a SHA-256 over the package's ``*.py`` files.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode() + b"\0")
        try:
            h.update(f.read_bytes())
        except OSError:
            pass
    return h.hexdigest()[:12]


# ----------------------------------------------------------------------------- rows on disk


def read_rows(path: Path, repair: bool = False) -> list[dict[str, Any]]:
    """The rows of a ``rows.jsonl``, in file order.

    Parameters
    ----------
    path : Path
        The file; a missing one has no rows.
    repair : bool
        Cut a truncated last line (a killed sweep) off the file, so that the next append
        starts a clean line; it is skipped either way, as are lines that are not rows.

    Returns
    -------
    list of dict
        The rows (JSON objects with a string ``case_id``).
    """
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return []
    end = raw.rfind(b"\n") + 1
    if repair and end < len(raw):
        with open(path, "r+b") as f:
            f.truncate(end)
            os.fsync(f.fileno())
    rows = []
    for line in raw[:end].splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        if isinstance(r, dict) and isinstance(r.get("case_id"), str):
            rows.append(r)
    return rows


class _RowWriter:
    """Appends one JSON line per row, flushed and fsync'ed before the next case is counted."""

    def __init__(self, path: Path) -> None:
        new = not path.exists()
        self.f = open(path, "ab")  # noqa: SIM115 - closed in close()
        if new:
            _fsync_dir(path.parent)

    def write(self, row: dict[str, Any]) -> None:
        self.f.write((json.dumps(row, default=str) + "\n").encode())
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def export_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """Write ``rows`` to ``path`` as CSV, atomically (a temporary file, then a rename).

    Parameters
    ----------
    rows : list of dict
        Rows as from :func:`run_case`.
    path : Path
        The CSV file. Columns: the lead columns, then the metrics (sorted), then the timings
        ``time_<stage>``, then ``wall_time`` and ``code_hash``. ``None`` is written as an empty
        cell, lists and mappings as JSON.
    """
    keys = [k for k in dict.fromkeys(k for r in rows for k in r) if k not in LEAD]
    times = sorted(k for k in keys if k.startswith("time_"))
    tail = ["wall_time", "code_hash"]
    cols = LEAD + sorted(set(keys) - set(times) - set(tail)) + times + tail
    buf = io.StringIO()
    w = csv.DictWriter(buf, cols, restval="", extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(
            {
                k: "" if v is None else json.dumps(v) if isinstance(v, (list, dict)) else v
                for k, v in r.items()
            }
        )
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


# ----------------------------------------------------------------------------- summary


def _num(v: Any) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(x) else x


def _median(rows: list[dict], key: str, scale: float = 1.0) -> str:
    vals = [x for r in rows if (x := _num(r.get(key))) is not None]
    return f"{scale * statistics.median(vals):.3f}" if vals else "-"


def summary_table(rows: list[dict[str, Any]]) -> str:
    """A plain-text table of ``rows`` per method, in order of first appearance.

    Parameters
    ----------
    rows : list of dict
        Rows as from :func:`run_case`.

    Returns
    -------
    str
        Per method: cases, counts per status, median path length [m], median max deviation
        [m] and median smooth-stage time [ms], over the rows with status ok.
    """
    head = [
        "method",
        "cases",
        "ok",
        "infeasible",
        "no_route",
        "error",
        "length [m]",
        "max dev. [m]",
        "smooth [ms]",
    ]
    lines = [head]
    for m in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == m]
        ok = [r for r in rs if r["status"] == "ok"]
        lines.append(
            [m, str(len(rs))]
            + [str(sum(r["status"] == s for r in rs)) for s in head[2:6]]
            + [
                _median(ok, "path_length"),
                _median(ok, "max_deviation"),
                _median(ok, "time_smooth", 1e3),
            ]
        )
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    fmt = [
        " ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        for r in lines
    ]
    return "\n".join([fmt[0], "-" * len(fmt[0]), *fmt[1:]]) + "\n(medians over the ok rows)"


# ----------------------------------------------------------------------------- the sweep


def _lock(out: Path) -> int | None:
    """An exclusive lock on the folder ``out`` itself (two sweeps appending to one rows.jsonl
    would duplicate rows); no lock file is created, so nothing is left behind. Returns the
    folder's descriptor, to pass to :func:`_unlock` (None where locking is not available)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return None
    try:
        fd = os.open(out, os.O_RDONLY)
    except OSError as e:
        raise SuiteError(f"--out {out}: cannot open the folder ({e.strerror})") from e
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        raise SuiteError(f"--out {out}: another sweep is writing to this folder") from e
    return fd


def _unlock(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)  # closing the last descriptor releases the lock


def run_sweep(
    suite_path: str | Path,
    out_dir: str | Path,
    workers: int | None = None,
    dask_address: str | None = None,
    progress: bool = True,
) -> int:
    """Run a suite; rows go to ``DIR/rows.jsonl`` as cases finish, then ``DIR/results.csv``,
    ``DIR/sweep.png`` and a per-method summary on stdout.

    Parameters
    ----------
    suite_path : path
        Suite file (YAML, see the module docstring).
    out_dir : path
        Output folder. Cases whose ``case_id`` already has a row there are skipped.
    workers : int, optional
        Local worker processes (default: ``os.cpu_count()``); ignored with ``dask_address``.
    dask_address : str, optional
        Address of an existing Dask distributed scheduler to run the cases on.
    progress : bool
        Report progress on stderr: a bar redrawn in place when stderr is a terminal, plain
        lines (about every 5 % of the cases) otherwise.

    Returns
    -------
    int
        0 when every case has a row and none has status "error", 1 otherwise.

    Raises
    ------
    SuiteError
        Invalid suite or options (the CLI exits 2).
    """
    t0 = time.perf_counter()
    cases = load_suite(suite_path)
    if workers is not None and (type(workers) is not int or workers < 1):
        raise SuiteError(f"--workers must be an integer >= 1 (got {workers!r})")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise SuiteError(f"--out {out}: cannot create the folder ({e.strerror})") from e
    os.environ["OMP_NUM_THREADS"] = "1"  # inherited by the workers
    lock = _lock(out)
    try:
        rows_path = out / "rows.jsonl"
        old = {r["case_id"]: r for r in reversed(read_rows(rows_path, repair=True))}
        todo = [c for c in cases if c.case_id not in old]
        n_done = len(cases) - len(todo)
        if n_done and progress:
            print(
                f"sweep: {n_done} of {len(cases)} cases already in {rows_path}, skipped",
                file=sys.stderr,
            )
        writer = _RowWriter(rows_path)
        bar = Progress(len(cases), n_done, progress)
        new: dict[str, dict] = {}

        def emit(row: dict) -> None:
            writer.write(row)
            new[row["case_id"]] = row
            bar.update(row["status"])

        try:
            # run_case is looked up here, at call time: a script may replace sweep.run_case
            if todo and dask_address:
                run_dask(todo, dask_address, run_case, _row, emit)
            elif todo:
                n = min(workers or os.cpu_count() or 1, len(todo))
                run_local(todo, n, run_case, _row, emit)
        finally:
            bar.close()
            writer.close()
        rows = [new.get(c.case_id) or old[c.case_id] for c in cases]
        export_csv(rows, out / "results.csv")
        figure = None
        if any(r["status"] == "ok" for r in rows):
            from ..plotting.sweeps import plot_sweep

            figure = out / "sweep.png"
            plot_sweep(out / "results.csv", figure, title=suite_title(suite_path))
    finally:
        _unlock(lock)
    print(summary_table(rows))
    hashes = {h for r in rows if (h := r.get("code_hash"))}
    if len(hashes) > 1:
        print(
            f"hybridplan: warning: the rows were computed by {len(hashes)} different versions "
            f"of hybridplan's sources (column code_hash); delete {out / 'rows.jsonl'} to "
            "recompute them all with this one",
            file=sys.stderr,
        )
    n_err = sum(r["status"] == "error" for r in rows)
    print(
        f"{len(cases)} cases ({len(todo)} run now, {n_done} from an earlier run) in "
        f"{time.perf_counter() - t0:.1f} s; wrote {out / 'results.csv'}"
        + (f" and {figure}" if figure else "")
    )
    if n_err:
        print(
            f"hybridplan: {n_err} case(s) with status error: see 'message' in "
            f"{out / 'results.csv'}",
            file=sys.stderr,
        )
    return 1 if n_err else 0
