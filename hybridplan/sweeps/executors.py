"""Executors of a sweep: run cases on local worker processes or on a Dask cluster, with progress.

Both executors take the function that runs one case (``run``, which must be picklable by
reference: a module-level function) and the function that makes a case's "error" row
(``error_row``), and hand each row to ``emit`` as its case finishes, in completion order.
:func:`hybridplan.sweeps.sweep.run_sweep` passes :func:`hybridplan.sweeps.sweep.run_case`.

Local workers are ``concurrent.futures`` processes started by a fork server, or spawned where
there is none (a script that runs a sweep needs the usual ``if __name__ == "__main__":``
guard). A case whose worker dies (a crash in a native library) becomes an error row and the
sweep goes on. Dask is imported only by :func:`run_dask`. :class:`Progress` draws the count
of finished cases on stderr.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from .suite import Case, SuiteError

__all__ = ["WARM_MODULES", "init_worker", "run_local", "run_dask", "Progress"]

#: A row of a sweep: column name to value.
Row = dict[str, Any]

#: Modules a worker imports before its first case, so that no case's stage timings include
#: import costs (the pipeline imports them lazily, on first use).
WARM_MODULES = (
    "hybridplan.pipeline",
    "hybridplan.routing.graph",
    "hybridplan.smoothing.pwb",
    "hybridplan.smoothing.pwl",
    "hybridplan.smoothing.nonlinear",
    "hybridplan.smoothing.curvature",
    "hybridplan.evaluation.verify",
    "hybridplan.timing",
    "hybridplan.tracking.pure_pursuit",
    "hybridplan.evaluation.metrics",
    "hybridplan.routing.collision",
    "scipy.optimize",
    "toppra",
)


def init_worker() -> None:
    """Prepare a worker process: one OpenMP thread, and the modules of ``WARM_MODULES``
    imported (one that fails to import is skipped: it loads on first use, if at all)."""
    import importlib

    os.environ["OMP_NUM_THREADS"] = "1"
    for name in WARM_MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: S112 - a module renamed in the core: it loads on first use
            continue


def _context():
    methods = mp.get_all_start_methods()
    return mp.get_context("forkserver" if "forkserver" in methods else "spawn")


def run_local(
    cases: list[Case],
    workers: int,
    run: Callable[[Case], Row],
    error_row: Callable[[Case], Row],
    emit: Callable[[Row], None],
) -> None:
    """Run ``cases`` on a local process pool, at most ``workers`` in flight.

    A worker that dies (a crash in a native library, out of memory) breaks the pool: the
    cases then in flight are rerun one at a time in a fresh pool, and a case whose worker dies
    while it runs alone gets an "error" row; the sweep goes on.

    Parameters
    ----------
    cases : list of Case
        The cases to run.
    workers : int
        Worker processes, >= 1.
    run : callable
        ``run(case) -> row``, run in the workers (a module-level function).
    error_row : callable
        ``error_row(case) -> row``: the row, with status "error", of a case whose ``run``
        raised or whose worker died; its ``message`` is then filled in.
    emit : callable
        ``emit(row)``, called in this process as each case finishes.
    """
    queue: deque[Case] = deque(cases)
    suspects: deque[Case] = deque()
    while queue or suspects:
        pool = ProcessPoolExecutor(workers, mp_context=_context(), initializer=init_worker)
        inflight: dict[Any, tuple[Case, bool]] = {}  # future -> (case, running alone)
        try:
            while queue or suspects or inflight:
                if suspects:
                    if not inflight:
                        c = suspects.popleft()
                        inflight[pool.submit(run, c)] = (c, True)
                else:
                    while len(inflight) < workers and queue:
                        c = queue.popleft()
                        inflight[pool.submit(run, c)] = (c, False)
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                broken = {f for f in done if isinstance(f.exception(), BrokenProcessPool)}
                for f in done - broken:
                    c, _ = inflight.pop(f)
                    e = f.exception()
                    emit(
                        f.result()
                        if e is None
                        else {**error_row(c), "message": f"{type(e).__name__}: {e}"}
                    )
                if broken:
                    raise BrokenProcessPool("a worker process died")
        except BrokenProcessPool:
            crashed = list(inflight.values())
            if len(crashed) == 1 and crashed[0][1]:
                emit(
                    {
                        **error_row(crashed[0][0]),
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


def run_dask(
    cases: list[Case],
    address: str,
    run: Callable[[Case], Row],
    error_row: Callable[[Case], Row],
    emit: Callable[[Row], None],
) -> None:
    """Run ``cases`` on the Dask distributed scheduler at ``address``.

    Its workers must be able to import hybridplan; the cases carry their worlds, so no shared
    files are needed. A case that fails on the cluster (e.g. ``distributed.KilledWorker``, a
    case that kills its workers) gets an "error" row.

    Parameters
    ----------
    cases : list of Case
        The cases to run.
    address : str
        Address of a running scheduler, e.g. ``"tcp://host:8786"``.
    run : callable
        ``run(case) -> row``, run on the workers (a module-level function).
    error_row : callable
        ``error_row(case) -> row``: the row, with status "error", of a case that failed; its
        ``message`` is then filled in.
    emit : callable
        ``emit(row)``, called in this process as each case finishes.

    Raises
    ------
    SuiteError
        When ``distributed`` is not installed, or no scheduler answers at ``address``.
    """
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
        client.run(init_worker)
        futures = client.map(run, cases, key=[f"hybridplan-case-{c.case_id}" for c in cases])
        by_key = {f.key: c for f, c in zip(futures, cases, strict=True)}
        done = as_completed(futures, loop=client.loop)
        futures.clear()  # as_completed holds them; each is released once its row is written
        for f in done:
            c = by_key[f.key]
            try:
                row = f.result()
            except Exception as e:  # e.g. distributed.KilledWorker: a case that kills workers
                row = {**error_row(c), "message": f"{type(e).__name__}: {e}"[:2000]}
            f.release()
            emit(row)
    finally:
        client.close()


# ----------------------------------------------------------------------------- progress


class Progress:
    """A sweep's progress on stderr. On a terminal: a bar redrawn in place (tqdm when it is
    installed, else a counter redrawn with ``\\r``). Otherwise (a log file, a pipe): plain
    lines, one about every 5 % of the cases and one at the end, never a ``\\r``.

    Parameters
    ----------
    total : int
        Cases in the sweep.
    done : int
        Cases already done (rows from an earlier run).
    enabled : bool
        Report anything at all (nothing is reported either when ``done == total``).
    tty : bool, optional
        Whether stderr is a terminal (default: ``sys.stderr.isatty()``).
    """

    def __init__(self, total: int, done: int, enabled: bool, tty: bool | None = None) -> None:
        self.total, self.n, self.enabled = total, done, enabled and total > done
        self.tty = _isatty(sys.stderr) if tty is None else tty
        self.step = max(1, (total - done) // 20)
        self.counts: dict[str, int] = {}
        self.t0 = time.perf_counter()
        self.bar = None
        if self.enabled and self.tty:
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
        """Count one more finished case, whose row has status ``status``."""
        self.n += 1
        self.counts[status] = self.counts.get(status, 0) + 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix(self.counts, refresh=False)
            self.bar.update(1)
        elif self.tty:
            self._draw()
        elif sum(self.counts.values()) % self.step == 0 or self.n == self.total:
            print(self._line(), file=sys.stderr, flush=True)

    def _line(self) -> str:
        dt = time.perf_counter() - self.t0
        tally = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        return (
            f"sweep: {self.n}/{self.total} cases"
            + (f" ({tally})" if tally else "")
            + (f", {dt:.0f} s")
        )

    def _draw(self) -> None:
        print("\r" + self._line(), end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        """End the bar (or the counter's line)."""
        if self.bar is not None:
            self.bar.close()
        elif self.enabled and self.tty:
            print(file=sys.stderr, flush=True)


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a replaced or closed stream
        return False
