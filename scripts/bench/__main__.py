"""Benchmarks of hybridplan: pipeline stages, the PWB QP against other solvers, PWB-QP vs
PWB-NL, scaling in the number of cells, and CLI start-up time.

Run by hand (never in CI; its output is not committed)::

    OMP_NUM_THREADS=1 python scripts/bench --out results/bench
    python scripts/bench --only qp,scaling --sizes 10 100 1000 --solve-timeout 120

Sections (``--only``, comma separated, default all), one module each in this folder:

* ``stages``  per-stage timings of :func:`hybridplan.solve` (route graph and ompl, tracking on)
  on every bundled world: medians of ``--repeats`` runs [ms];
* ``pwbqp``   the PWB QP as the pipeline builds it (graph route, safe regions): build and
  screened solve against full solves (the library's, ProxSuite dense/sparse, OSQP, Clarabel);
* ``qp``      the paper's PWB QP of each bundled world (cells of the graph route, the first
  LP-feasible number of segments per cell) solved by ProxSuite dense, ProxSuite sparse, OSQP and
  Clarabel at the same absolute tolerance ``--eps`` (default 1e-8): times, ratios to ProxSuite,
  objective agreement; plus the cost of the smoother's attempts (1, 2, 3 segments per cell);
* ``nl``      PWB-QP (build + solve) against PWB-NL (SLSQP) on the pipeline's problem, NL
  started at the QP optimum and at the QP's own guess; and the smooth stage of both methods;
* ``scaling`` QP build and solve for about 10 ... 10000 cells (``corridor_world`` and
  ``field_world``), each solve in a subprocess with a time-out;
* ``startup`` ``hybridplan --help`` and ``hybridplan validate worlds/sparse.yaml`` (median of 10).

Any other module here that defines ``run(args)`` is a section too, after these, by name. A
section module may define ``add_arguments(parser)`` for its own options (``--eps`` and
``--qp-repeats`` are shared and defined here) and ``CSV``, the file its rows go to (default
``<section>.csv``). ``run`` returns a list of row dicts, or a dict from CSV file name to rows.

Only public functions are called, each behind try/except: when the library changes, a failing
piece prints what failed and the rest still runs. Tables go to stdout, CSV files to ``--out``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

from common import ROOT, fail, machine_info, write_csv

HERE = Path(__file__).resolve().parent
#: The built-in sections, in the order they run; discovered ones follow, by name.
ORDER = ("stages", "pwbqp", "qp", "nl", "scaling", "startup")
NOT_SECTIONS = {"common", "problems"}


def discover(folder: Path = HERE) -> dict[str, ModuleType]:
    """The section modules of ``folder``: every ``*.py`` (not ``_*``, ``common``, ``problems``)
    whose module defines a callable ``run``. A module that fails to import is reported and
    skipped."""
    names = [
        p.stem
        for p in sorted(folder.glob("*.py"))
        if not p.stem.startswith("_") and p.stem not in NOT_SECTIONS
    ]
    names.sort(key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
    sections = {}
    for name in names:
        try:
            mod = importlib.import_module(name)
        except Exception as e:  # noqa: BLE001
            fail(f"import of section module {name}.py", e)
            continue
        if callable(getattr(mod, "run", None)):
            sections[name] = mod
    return sections


class _SectionOptions:
    """An argument group that skips (and reports) an option another section already defined,
    so that one section's options cannot stop the others from running."""

    def __init__(self, group, section: str) -> None:
        self._group, self._section = group, section

    def add_argument(self, *names, **kwargs):
        try:
            return self._group.add_argument(*names, **kwargs)
        except argparse.ArgumentError as e:
            print(f"  !! section {self._section}: option skipped: {e}", file=sys.stderr)
            return None

    def __getattr__(self, attr):
        return getattr(self._group, attr)


def build_parser(sections: Mapping[str, ModuleType]) -> argparse.ArgumentParser:
    """The shared options and those of every section module, one group per section."""
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default=str(ROOT / "results" / "bench"), help="CSV folder")
    ap.add_argument(
        "--only", default=",".join(sections), help=f"comma separated, of: {', '.join(sections)}"
    )
    ap.add_argument("--qp-repeats", type=int, default=20, help="QP repeats (pwbqp, qp, nl)")
    ap.add_argument("--eps", type=float, default=1e-8, help="absolute tolerance of all QP solvers")
    for name, mod in sections.items():
        if callable(getattr(mod, "add_arguments", None)):
            title = " ".join((mod.__doc__ or "").split("\n\n")[0].split()) or None
            mod.add_arguments(_SectionOptions(ap.add_argument_group(name, title), name))
    return ap


def _csv_files(name: str, mod: ModuleType, result) -> dict[str, list[dict]]:
    """``{file name: rows}`` of what a section's ``run`` returned."""
    if isinstance(result, Mapping):
        return dict(result)
    csv = getattr(mod, "CSV", None)
    return {csv if isinstance(csv, str) else f"{name}.csv": list(result or [])}


def run_sections(args, sections: Mapping[str, ModuleType]) -> None:
    """Run the sections named by ``args.only`` in that order, each behind try/except, and
    write their CSV files to ``args.out``."""
    out = Path(args.out)
    for name in [s.strip() for s in args.only.split(",") if s.strip()]:
        if name not in sections:
            print(f"unknown section {name!r}; valid: {', '.join(sections)}")
            continue
        t = time.perf_counter()
        try:
            result = sections[name].run(args)
            for fname, rows in _csv_files(name, sections[name], result).items():
                write_csv(out, fname, rows)
        except Exception as e:  # noqa: BLE001
            fail(f"section {name}", e)
        print(f"  [{name}: {time.perf_counter() - t:.1f} s]", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, record the machine, run the sections; exit status 0."""
    sections = discover()
    args = build_parser(sections).parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    info = machine_info()
    print("machine:", json.dumps(info))
    (out / "machine.json").write_text(json.dumps(info, indent=1))
    run_sections(args, sections)
    return 0


if __name__ == "__main__":
    sys.exit(main())
