"""Evaluation sweeps: a YAML suite of worlds x methods x parameters, one durable row per case.

A suite file (paths relative to the suite file)::

    name: random200                       # optional
    worlds:
      - file: ../../worlds/sparse.yaml     # a world file
      - generator: random                  # or generated worlds, one per seed:
        seeds: 0..49                       #   an inclusive range "first..last" or a list [3, 7]
        n_obstacles: 12                    #   keywords of hybridplan.worldgen.random_world
    methods: [pwb, pwl]                    # pwb, pwl, pwb-nl, pwl-nl
    grid:                                  # each key a value or a list (the Cartesian product)
      route: graph                         # route, planner, space, time_limit, seed, kind,
      margin: [0.1, 0.2]                   # lambda, margin, curvature_limit, track
      track: true

``grid`` may also be a list of such mappings (their expansions are joined). ``margin``
overrides the world's ``safety_margin`` after loading or generating it (same obstacles, start
and goal); ``lambda`` overrides the world's lambda. Generators: ``random``
(:func:`~hybridplan.worldgen.random_world`) and ``field``
(:func:`~hybridplan.worldgen.field_world`).

Each case becomes one row of ``DIR/rows.jsonl``, appended and fsync'ed as the case finishes;
its ``case_id`` is a hash of the case's content (world content or generator arguments, method,
parameters), so that a rerun of the same suite skips the cases already done. At the end the
rows of the suite are exported to ``DIR/results.csv`` and drawn in ``DIR/sweep.png``. Each
row also records ``code_hash``, a hash of hybridplan's sources: a rerun after the code changed
does not recompute the old rows, but warns that the table mixes versions.

Cases run on local worker processes (``concurrent.futures``, fork server or spawn: a script
that calls :func:`run_sweep` needs the usual ``if __name__ == "__main__":`` guard) or on a Dask
``distributed`` cluster. A case that raises becomes a row with status ``"error"``; a case that
kills its worker (a crash in a native library) is found by rerunning the cases then in flight
one at a time, and becomes such a row too; the sweep goes on.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import inspect
import io
import itertools
import json
import math
import multiprocessing as mp
import os
import statistics
import sys
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import HybridPlanError

__all__ = ["Case", "SuiteError", "load_suite", "run_case", "run_sweep", "export_csv"]

#: Suite files larger than this [bytes] are refused; suites expanding to more cases too.
MAX_SUITE_BYTES = 1_000_000
MAX_CASES = 100_000
#: Parameters a grid may set: the options of :func:`hybridplan.solve` (``lambda`` is its
#: ``lam``) and ``margin``, the world's ``safety_margin``. Unset ones take solve's defaults.
PARAMS = (
    "route",
    "planner",
    "space",
    "time_limit",
    "seed",
    "kind",
    "lambda",
    "margin",
    "curvature_limit",
    "track",
)


def _defaults() -> dict[str, Any]:
    """The defaults of the grid parameters, read from :func:`hybridplan.solve`'s signature."""
    from .pipeline import solve

    sig = inspect.signature(solve).parameters
    return {
        k: None if k == "margin" else sig["lam" if k == "lambda" else k].default for k in PARAMS
    }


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


class SuiteError(HybridPlanError, ValueError):
    """The suite file or the sweep's options are invalid (the message names file, key, value)."""


@dataclass(frozen=True)
class Case:
    """One run of the pipeline: a world (content or generator call), a method, its options."""

    case_id: str
    world: str  # world name
    world_source: str  # the suite's ``file`` entry, or the generator's name
    method: str
    params: dict[str, Any]  # every key of PARAMS, resolved
    world_data: dict[str, Any] | None = field(default=None, repr=False)  # a file's content
    generator: str | None = None
    generator_args: dict[str, Any] = field(default_factory=dict)
    world_seed: int | None = None


# ----------------------------------------------------------------------------- suite loading


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses aliases (no billion-laughs blow-up) and duplicate keys
    (a silently dropped grid axis)."""

    def compose_node(self, parent, index):  # noqa: D102
        if self.check_event(yaml.AliasEvent):
            raise yaml.composer.ComposerError(
                None,
                None,
                "YAML aliases (*name) are not allowed in suite files",
                self.peek_event().start_mark,
            )
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):  # noqa: D102
        seen = set()
        for k, _ in node.value:
            key = self.construct_object(k, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", k.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep)


def _fail(src: str, key: str, problem: str, value: Any = ...) -> SuiteError:
    got = "" if value is ... else f" (got {value!r})"[:200]
    return SuiteError(f"{src}: key '{key}': {problem}{got}")


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _seeds(src: str, key: str, v: Any) -> list[int]:
    if isinstance(v, str) and ".." in v:
        a, _, b = v.partition("..")
        try:
            lo, hi = int(a), int(b)
        except ValueError:
            lo, hi = 1, 0
        if 0 <= lo <= hi < lo + MAX_CASES:
            return list(range(lo, hi + 1))
    elif isinstance(v, list) and v and all(type(s) is int and s >= 0 for s in v):
        return list(dict.fromkeys(v))
    elif type(v) is int and v >= 0:
        return [v]
    raise _fail(
        src,
        key,
        "expected an integer >= 0, a list of them or an inclusive range "
        f"'first..last' such as '0..49' (at most {MAX_CASES} seeds)",
        v,
    )


def _param(src: str, key: str, name: str, v: Any) -> Any:
    """Validate one grid value; returns it normalised (floats as float)."""
    from .decomposition import KINDS
    from .routing.ompl_route import PLANNERS, SPACES

    choices = {
        "route": ("ompl", "graph"),
        "planner": tuple(PLANNERS),
        "space": SPACES,
        "kind": KINDS,
    }
    if name in choices:
        if v not in choices[name]:
            raise _fail(src, key, f"valid: {', '.join(choices[name])}", v)
        return v
    if name in ("curvature_limit", "track"):
        if not isinstance(v, bool):
            raise _fail(src, key, "expected true or false", v)
        return v
    if name == "seed":
        if type(v) is not int or v < 0:
            raise _fail(src, key, "expected an integer >= 0", v)
        return v
    if name in ("lambda", "margin") and v is None:
        return None
    if (
        isinstance(v, bool)
        or not isinstance(v, (int, float))
        or not math.isfinite(v)
        or v < 0
        or (name == "time_limit" and v == 0)
    ):
        need = "> 0" if name == "time_limit" else ">= 0"
        raise _fail(src, key, f"expected a finite number {need}", v)
    return float(v)


def _grid(src: str, key: str, g: Any) -> list[dict[str, Any]]:
    """Expand one grid mapping into a list of resolved parameter dicts."""
    if g is None:
        g = {}
    if not isinstance(g, dict):
        raise _fail(src, key, "expected a mapping of parameter: value or [values]", g)
    axes = []
    for name, vals in g.items():
        if name not in PARAMS:
            raise _fail(src, f"{key}.{name}", f"unknown parameter; valid: {', '.join(PARAMS)}")
        if name == "seed" and isinstance(vals, str):
            vals = _seeds(src, f"{key}.{name}", vals)
        vals = vals if isinstance(vals, list) else [vals]
        if not vals:
            raise _fail(src, f"{key}.{name}", "empty list of values", vals)
        axes.append([(name, _param(src, f"{key}.{name}", name, v)) for v in vals])
    defaults = _defaults()
    return [{**defaults, **dict(combo)} for combo in itertools.product(*axes)]


def _generator(name: str) -> Callable[..., dict]:
    from . import worldgen

    return {"random": worldgen.random_world, "field": worldgen.field_world}[name]


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _arg_ok(name: str, v: Any, default: Any) -> bool:
    """Whether ``v`` has the type of a generator keyword whose default is ``default`` (the
    generator checks the value)."""
    if name == "name":
        return isinstance(v, str)
    if isinstance(default, bool):
        return isinstance(v, bool)
    if isinstance(default, int):
        return type(v) is int
    if isinstance(default, tuple):
        return isinstance(v, list) and all(_is_number(x) for x in v)
    return (v is None and default is None) or _is_number(v)


def _world_entries(src: str, base: Path, worlds: Any) -> list[dict[str, Any]]:
    """Validate ``worlds``; one entry per concrete world (a file, or a generator and a seed)."""
    from .world import load_world

    if not isinstance(worlds, list) or not worlds:
        raise _fail(
            src,
            "worlds",
            "expected a non-empty list of {file: ...} or {generator: ..., seeds: ...}",
            worlds,
        )
    out = []
    for i, w in enumerate(worlds):
        key = f"worlds[{i}]"
        if isinstance(w, str):
            w = {"file": w}
        if not isinstance(w, dict) or ("file" in w) == ("generator" in w):
            raise _fail(src, key, "expected a mapping with either 'file' or 'generator'", w)
        if "file" in w:
            extra = set(w) - {"file"}
            if extra:
                raise _fail(
                    src, f"{key}.{sorted(extra)[0]}", "unknown key; a file entry has only 'file'"
                )
            if not isinstance(w["file"], str) or not w["file"]:
                raise _fail(src, f"{key}.file", "expected a path", w["file"])
            path = (base / w["file"]).resolve()
            try:
                world = load_world(path)
            except HybridPlanError as e:
                raise SuiteError(f"{src}: key '{key}.file': {e}") from e
            data = yaml.safe_load(path.read_text())  # load_world refused aliases and dupes
            out.append(
                {
                    "world": world.name,
                    "source": w["file"],
                    "data": data,
                    "key": {"file": _digest(data)},
                }
            )
            continue
        gen = w["generator"]
        if gen not in ("random", "field"):
            raise _fail(src, f"{key}.generator", "valid: random, field", gen)
        if "seeds" not in w:
            raise _fail(
                src,
                f"{key}.seeds",
                "missing: the seeds of the generated worlds, e.g. '0..49' or [0, 1, 2]",
            )
        seeds = _seeds(src, f"{key}.seeds", w["seeds"])
        sig = inspect.signature(_generator(gen))
        valid = ["name"] + [p for p in sig.parameters if p not in ("seed", "name")]
        for p_name, p in sig.parameters.items():
            if p.default is inspect.Parameter.empty and p_name != "seed" and p_name not in w:
                raise _fail(src, f"{key}.{p_name}", f"missing: the {gen} generator needs it")
        args = {}
        for k, v in w.items():
            if k in ("generator", "seeds"):
                continue
            if k not in valid:
                raise _fail(
                    src,
                    f"{key}.{k}",
                    f"unknown key of the {gen} generator; valid: seeds, {', '.join(valid)}",
                )
            default = sig.parameters[k].default if k in sig.parameters else None
            if not _arg_ok(k, v, default):
                want = type(default).__name__ if default is not None else "number"
                raise _fail(src, f"{key}.{k}", f"expected {want} (default {default!r})", v)
            args[k] = tuple(v) if isinstance(v, list) else v
        prefix = args.pop("name", gen)
        for s in seeds:
            out.append(
                {
                    "world": f"{prefix}-{s}",
                    "source": gen,
                    "generator": gen,
                    "args": args,
                    "seed": s,
                    "key": {"generator": gen, "args": args, "name": prefix, "seed": s},
                }
            )
    return out


def load_suite(path: str | Path) -> list[Case]:
    """Read and validate a suite file; returns its cases (duplicates removed, suite order).

    Raises
    ------
    SuiteError
        When the file is unreadable, malformed or invalid (the message names file, key, value).
    """
    from .pipeline import METHODS

    p = Path(path)
    src = str(path)
    try:
        if p.stat().st_size > MAX_SUITE_BYTES:
            raise SuiteError(f"{src}: larger than the limit of {MAX_SUITE_BYTES} bytes")
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise SuiteError(f"{src}: cannot read the suite file ({e})") from e
    try:
        d = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise SuiteError(
            f"{src}: malformed YAML{where}: {getattr(e, 'problem', None) or e}"
        ) from None
    if not isinstance(d, dict):
        raise SuiteError(
            f"{src}: expected a mapping with keys worlds, methods, grid (got {type(d).__name__})"
        )
    allowed = {"name", "description", "worlds", "methods", "grid"}
    for k in d:
        if k not in allowed:
            raise _fail(src, str(k), f"unknown key; valid: {', '.join(sorted(allowed))}")
    worlds = _world_entries(src, p.resolve().parent, d.get("worlds"))
    methods = d.get("methods", ["pwb"])
    methods = [methods] if isinstance(methods, str) else methods
    if not isinstance(methods, list) or not methods:
        raise _fail(src, "methods", f"expected a non-empty list of: {', '.join(METHODS)}", methods)
    for i, m in enumerate(methods):
        if m not in METHODS:
            raise _fail(src, f"methods[{i}]", f"valid: {', '.join(METHODS)}", m)
    grids = d.get("grid")
    grids = grids if isinstance(grids, list) else [grids]
    params = [
        q
        for i, g in enumerate(grids)
        for q in _grid(src, "grid" if len(grids) == 1 else f"grid[{i}]", g)
    ]
    n = len(worlds) * len(methods) * len(params)
    if n > MAX_CASES:
        raise SuiteError(f"{src}: the suite expands to {n} cases, more than {MAX_CASES}")
    cases: dict[str, Case] = {}
    for w, m, q in itertools.product(worlds, dict.fromkeys(methods), params):
        cid = _digest({"world": w["key"], "method": m, "params": q})[:16]
        cases.setdefault(
            cid,
            Case(
                cid,
                w["world"],
                w["source"],
                m,
                q,
                w.get("data"),
                w.get("generator"),
                w.get("args", {}),
                w.get("seed"),
            ),
        )
    return list(cases.values())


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


def _build_world(case: Case):
    from .world import world_from_dict

    if case.world_data is not None:
        data = dict(case.world_data)
    else:
        data = _generator(case.generator)(seed=case.world_seed, **case.generator_args)
        data["name"] = case.world
    if case.params.get("margin") is not None:
        data["safety_margin"] = case.params["margin"]
    return world_from_dict(data, source=case.world_source)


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
    """Run one case; returns its row. Never raises: a failure is a row with status "error"."""
    from .pipeline import solve

    t0 = time.perf_counter()
    row = _row(case)
    try:
        world = _build_world(case)
        row["margin"] = world.safety_margin
        q = {k: v for k, v in case.params.items() if k not in ("margin", "lambda")}
        res = solve(world, method=case.method, lam=case.params["lambda"], **q)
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


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """A short hash of hybridplan's Python sources, as this process sees them: rows computed
    by different code are told apart (a rerun does not recompute them, but says so)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode() + b"\0")
        try:
            h.update(f.read_bytes())
        except OSError:
            pass
    return h.hexdigest()[:12]


#: Modules a worker imports before its first case, so that no case's stage timings include
#: import costs (the pipeline imports them lazily, on first use).
WARM_MODULES = (
    "hybridplan.pipeline",
    "hybridplan.routing.graph",
    "hybridplan.smoothing.pwb",
    "hybridplan.smoothing.pwl",
    "hybridplan.smoothing.nonlinear",
    "hybridplan.smoothing.curvature",
    "hybridplan.verify",
    "hybridplan.timing",
    "hybridplan.tracking.pure_pursuit",
    "hybridplan.metrics",
    "hybridplan.collision",
    "scipy.optimize",
    "toppra",
)


def _init_worker() -> None:
    """Per worker: one OpenMP thread, and the pipeline's modules imported."""
    import importlib

    os.environ["OMP_NUM_THREADS"] = "1"
    for name in WARM_MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: S112 - a module renamed in the core: it loads on first use
            continue


# ----------------------------------------------------------------------------- rows on disk


def read_rows(path: Path, repair: bool = False) -> list[dict[str, Any]]:
    """The rows of a ``rows.jsonl``; a truncated last line (a killed sweep) is skipped, and
    cut off the file when ``repair`` is true, so that the next append starts a clean line."""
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
    """Write ``rows`` to ``path`` as CSV (lead columns, then metrics, then timings), atomically."""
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


# ----------------------------------------------------------------------------- executors


def _context():
    methods = mp.get_all_start_methods()
    return mp.get_context("forkserver" if "forkserver" in methods else "spawn")


def _run_local(cases: list[Case], workers: int, emit: Callable[[dict], None]) -> None:
    """Run ``cases`` on a process pool, at most ``workers`` in flight.

    A worker that dies (a crash in a native library, out of memory) breaks the pool: the
    cases then in flight are rerun one at a time in a fresh pool, and a case whose worker dies
    while it runs alone gets an "error" row; the sweep goes on.
    """
    queue: deque[Case] = deque(cases)
    suspects: deque[Case] = deque()
    while queue or suspects:
        pool = ProcessPoolExecutor(workers, mp_context=_context(), initializer=_init_worker)
        inflight: dict[Any, tuple[Case, bool]] = {}  # future -> (case, running alone)
        try:
            while queue or suspects or inflight:
                if suspects:
                    if not inflight:
                        c = suspects.popleft()
                        inflight[pool.submit(run_case, c)] = (c, True)
                else:
                    while len(inflight) < workers and queue:
                        c = queue.popleft()
                        inflight[pool.submit(run_case, c)] = (c, False)
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                broken = {f for f in done if isinstance(f.exception(), BrokenProcessPool)}
                for f in done - broken:
                    c, _ = inflight.pop(f)
                    e = f.exception()
                    emit(
                        f.result()
                        if e is None
                        else {**_row(c), "message": f"{type(e).__name__}: {e}"}
                    )
                if broken:
                    raise BrokenProcessPool("a worker process died")
        except BrokenProcessPool:
            crashed = list(inflight.values())
            if len(crashed) == 1 and crashed[0][1]:
                emit(
                    {
                        **_row(crashed[0][0]),
                        "message": "the worker process died while "
                        "running this case alone (a crash in a native library, or out of memory)",
                    }
                )
            else:
                suspects.extendleft(c for c, _ in reversed(crashed))
            pool.shutdown(wait=True, cancel_futures=True)
            continue
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)


def _run_dask(cases: list[Case], address: str, emit: Callable[[dict], None]) -> None:
    """Run ``cases`` on the Dask distributed scheduler at ``address`` (its workers must be
    able to import hybridplan; the cases carry their worlds, so no shared files are needed)."""
    try:
        from distributed import Client, as_completed
    except ImportError as e:
        raise SuiteError(
            "--dask needs the 'distributed' package: pip install 'hybridplan[sweep]'"
        ) from e
    try:
        client = Client(address, set_as_default=False)  # connect timeout: dask's config
    except (OSError, TimeoutError, ValueError) as e:
        raise SuiteError(
            f"--dask {address}: cannot connect to a Dask scheduler there ({type(e).__name__}: {e})"
        ) from e
    try:
        client.run(_init_worker)
        futures = client.map(run_case, cases, key=[f"hybridplan-case-{c.case_id}" for c in cases])
        by_key = {f.key: c for f, c in zip(futures, cases, strict=True)}
        done = as_completed(futures, loop=client.loop)
        futures.clear()  # as_completed holds them; each is released once its row is written
        for f in done:
            c = by_key[f.key]
            try:
                row = f.result()
            except Exception as e:  # e.g. distributed.KilledWorker: a case that kills workers
                row = {**_row(c), "message": f"{type(e).__name__}: {e}"[:2000]}
            f.release()
            emit(row)
    finally:
        client.close()


# ----------------------------------------------------------------------------- progress, summary


class _Progress:
    """tqdm on stderr when it is installed, else a one-line counter redrawn with ``\\r``."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.n, self.enabled = total, done, enabled and total > done
        self.counts: dict[str, int] = {}
        self.t0 = time.perf_counter()
        self.bar = None
        if self.enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._draw()
            else:
                self.bar = tqdm(
                    total=total,
                    initial=done,
                    file=sys.stderr,
                    unit="case",
                    desc="sweep",
                    dynamic_ncols=True,
                )

    def update(self, status: str) -> None:
        self.n += 1
        self.counts[status] = self.counts.get(status, 0) + 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix(self.counts, refresh=False)
            self.bar.update(1)
        else:
            self._draw()

    def _draw(self) -> None:
        dt = time.perf_counter() - self.t0
        tally = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        print(
            f"\rsweep: {self.n}/{self.total} cases"
            + (f" ({tally})" if tally else "")
            + f", {dt:.0f} s",
            end="",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr, flush=True)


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
    """Per method: cases, statuses, median path length [m], median max deviation [m] and
    median smooth-stage time [ms], over the rows with status ok."""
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


def _lock(out: Path):
    """An exclusive lock on ``out`` (two sweeps appending to one rows.jsonl would duplicate)."""
    f = open(out / ".sweep.lock", "a")  # noqa: SIM115 - held for the sweep
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return f
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        f.close()
        raise SuiteError(f"--out {out}: another sweep is writing to this folder") from e
    return f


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
        Show a progress bar on stderr.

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
        bar = _Progress(len(cases), n_done, progress)
        new: dict[str, dict] = {}

        def emit(row: dict) -> None:
            writer.write(row)
            new[row["case_id"]] = row
            bar.update(row["status"])

        try:
            if todo and dask_address:
                _run_dask(todo, dask_address, emit)
            elif todo:
                _run_local(todo, min(workers or os.cpu_count() or 1, len(todo)), emit)
        finally:
            bar.close()
            writer.close()
        rows = [new.get(c.case_id) or old[c.case_id] for c in cases]
        export_csv(rows, out / "results.csv")
        figure = None
        if any(r["status"] == "ok" for r in rows):
            from .plotting.sweeps import plot_sweep

            figure = out / "sweep.png"
            plot_sweep(out / "results.csv", figure)
    finally:
        lock.close()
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
