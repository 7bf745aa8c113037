"""The benchmark script still runs (a small slice of it) and measures what it says: the
pipeline's QP through the screened solve, and a scaling row through the banded method."""

from __future__ import annotations

import csv
import math
import subprocess
import sys

from factory import ROOT

BENCH = ROOT / "scripts" / "bench.py"


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_bench_pwbqp_section(tmp_path):
    out = tmp_path / "b"
    p = subprocess.run(
        [sys.executable, str(BENCH), "--only", "pwbqp", "--qp-repeats", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "failed" not in p.stdout, p.stdout
    rows = _rows(out / "pwb_qp.csv")
    assert len(rows) == len(list((ROOT / "worlds").glob("*.yaml")))
    for r in rows:
        assert r["solver"] == "proxsuite-screened"
        assert int(r["working"]) < int(r["n_in"])
        assert float(r["build+solve_ms"]) > 0  # a figure is written; speed is not asserted
        # every direct solver reached the screened optimum
        for s in ("proxsuite-dense", "proxsuite-sparse", "osqp", "clarabel"):
            assert float(r[f"{s}_df"]) < 1e-6, (r["world"], s, r[f"{s}_df"])


def test_bench_scaling_section(tmp_path):
    out = tmp_path / "s"
    cmd = [sys.executable, str(BENCH), "--only", "scaling", "--sizes", "10", "100"]
    cmd += ["--scale-worlds", "corridor", "--scale-solvers", "banded", "lib-auto"]
    cmd += ["--solve-timeout", "120", "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    rows = [r for r in _rows(out / "scaling.csv") if r.get("target") in ("10", "100")]
    assert len(rows) == 2
    big = next(r for r in rows if r["target"] == "100")
    assert int(big["n"]) >= 400  # the library's banded range
    assert big["banded_st"] == "solved" and big["lib-auto_st"] == "solved/banded"
    assert math.isfinite(float(big["build+best_s"]))
