"""Start-up: wall time of ``hybridplan --help``, ``hybridplan validate worlds/sparse.yaml`` and
a cold ``hybridplan solve worlds/sparse.yaml --no-plot --json`` in a subprocess (median of
``--startup-repeats``), and what ``validate`` imports, by cumulative time
(``python -X importtime``)."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, fail, median, table

CSV = "startup.csv"
IMPORTS_SHOWN = 10  # the slowest imports listed
IMPORT_DEPTH = 5  # indentation of -X importtime: three levels deep at most


def add_arguments(parser) -> None:
    """``--startup-repeats``: subprocess runs per command."""
    parser.add_argument("--startup-repeats", type=int, default=10)


def _commands() -> dict[str, list[str]]:
    exe = Path(sys.executable).with_name("hybridplan")
    cli = [str(exe)] if exe.exists() else [sys.executable, "-m", "hybridplan.cli"]
    return {
        "python -c pass": [sys.executable, "-c", "pass"],
        "python -c 'import hybridplan'": [sys.executable, "-c", "import hybridplan"],
        "hybridplan --help": [*cli, "--help"],
        "hybridplan validate worlds/sparse.yaml": [
            *cli,
            "validate",
            str(ROOT / "worlds/sparse.yaml"),
        ],
        "hybridplan solve worlds/sparse.yaml --no-plot --json": [
            *cli,
            "solve",
            str(ROOT / "worlds/sparse.yaml"),
            "--no-plot",
            "--json",
            "--out",
            str(Path(tempfile.gettempdir()) / "hybridplan-startup"),
        ],
    }


def _time_command(label: str, cmd: list[str], repeats: int) -> dict:
    ts, rc = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, timeout=120)
        ts.append(time.perf_counter() - t)
        rc = p.returncode
    return {
        "command": label,
        "median_ms": 1e3 * median(ts),
        "min_ms": 1e3 * min(ts),
        "max_ms": 1e3 * max(ts),
        "rc": rc,
    }


def _import_rows() -> list[dict]:
    """The slowest imports of the validate command (cumulative [ms])."""
    cmd = [sys.executable, "-X", "importtime", "-m", "hybridplan.cli", "validate"]
    p = subprocess.run(
        [*cmd, str(ROOT / "worlds/sparse.yaml")], capture_output=True, text=True, timeout=120
    )
    top = []
    for ln in p.stderr.splitlines():
        parts = ln.split("|")
        if len(parts) == 3 and parts[1].strip().isdigit():
            name = parts[2].rstrip()
            if len(name) - len(name.lstrip()) <= IMPORT_DEPTH:
                top.append((int(parts[1]) / 1e3, name.strip()))
    return [
        {"command": f"  import {name} (validate, -X importtime, cumulative)", "median_ms": ms}
        for ms, name in sorted(top, reverse=True)[:IMPORTS_SHOWN]
    ]


def run(args) -> list[dict]:
    """Start-up times of the CLI; prints table (e)."""
    rows = []
    for label, cmd in _commands().items():
        try:
            rows.append(_time_command(label, cmd, args.startup_repeats))
        except Exception as e:  # noqa: BLE001
            fail(f"start-up {label}", e)
    try:
        rows += _import_rows()
    except Exception as e:  # noqa: BLE001
        fail("importtime", e)
    table(
        f"(e) start-up, wall time of a subprocess [ms], median of {args.startup_repeats}",
        rows,
        ["command", "median_ms", "min_ms", "max_ms", "rc"],
        ".1f",
    )
    return rows
