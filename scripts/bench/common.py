"""What every benchmark section shares: text tables, CSV files, machine information, the bundled
worlds and medians that skip failed measurements.

Importing this module sets ``OMP_NUM_THREADS=1`` unless the caller chose otherwise: it must
happen before ProxSuite loads, and one thread is the fastest setting on this machine.
"""

from __future__ import annotations

import csv
import math
import os
import platform
import statistics
import subprocess
import sys
import traceback
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

#: The repository root (``scripts/bench/common.py`` -> two folders up).
ROOT = Path(__file__).resolve().parents[2]

#: Versions recorded in ``machine.json``.
PACKAGES = ("proxsuite", "osqp", "clarabel", "scipy", "numpy", "shapely", "ompl", "toppra")


def median(xs) -> float:
    """Median of the finite values of ``xs`` (``None`` and nan skipped); nan if none is left."""
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return statistics.median(xs) if xs else float("nan")


def fail(what: str, e: BaseException) -> None:
    """Report a failed piece of a benchmark on stdout (with a traceback if ``BENCH_DEBUG``)."""
    print(f"  !! {what} failed: {type(e).__name__}: {e}", flush=True)
    if os.environ.get("BENCH_DEBUG"):
        traceback.print_exc()


def _fmt(v, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else format(v, spec)
    return str(v)


def table(title: str, rows: list[dict], cols: list[str], spec: str = ".3g") -> None:
    """Print ``rows`` as an aligned text table.

    Parameters
    ----------
    title : str
        Printed above the table after ``==``.
    rows : list of dict
        One dict per row; a missing key prints as ``-``.
    cols : list of str
        The keys to print, in order (also the header).
    spec : str
        Format of float cells (``format(v, spec)``); other values print with ``str``.
    """
    print(f"\n== {title}")
    if not rows:
        print("  (no rows)")
        return
    cells = [[_fmt(r.get(c), spec) for c in cols] for r in rows]
    w = [max(len(c), *(len(x[i]) for x in cells)) for i, c in enumerate(cols)]
    print("  " + "  ".join(c.rjust(w[i]) for i, c in enumerate(cols)))
    for x in cells:
        print("  " + "  ".join(v.rjust(w[i]) for i, v in enumerate(x)))
    sys.stdout.flush()


def write_csv(out: Path, name: str, rows: list[dict]) -> None:
    """Write ``rows`` to ``out / name``; the columns are every key, in order of first use.

    Nothing is written for no rows.
    """
    if not rows:
        return
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(out / name, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    print(f"  -> {out / name}")


def bundled_worlds() -> list[Path]:
    """The world files under ``worlds/``, sorted by name."""
    return sorted((ROOT / "worlds").glob("*.yaml"))


def _git(*argv: str) -> str:
    cmd = ["git", "-C", str(ROOT), *argv]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=10).stdout.strip()


def machine_info() -> dict:
    """Python, platform, CPU, thread setting, package versions and the git revision
    (``+dirty`` when ``hybridplan/`` has uncommitted changes) of this run."""
    info = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cores": os.cpu_count(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from importlib import metadata

    for pkg in PACKAGES:
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            info[pkg] = None
    try:
        rev = _git("rev-parse", "--short", "HEAD")
        dirty = _git("status", "--porcelain", "hybridplan")
        info["git"] = rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    import hybridplan

    info["hybridplan_path"] = str(Path(hybridplan.__file__).parent)
    return info
