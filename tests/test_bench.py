"""The benchmarks still run (a small slice of them) and measure what they say: the pipeline's
QP through the screened solve, a scaling row through the banded method, the start-up of the
CLI; and the dispatcher runs any section module dropped into ``scripts/bench/``."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
import textwrap

from factory import ROOT

BENCH = ROOT / "scripts" / "bench"


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _bench(*argv, bench=BENCH, timeout=300):
    p = subprocess.run(
        [sys.executable, str(bench), *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert p.returncode == 0, p.stderr
    return p


def test_bench_pwbqp_section(tmp_path):
    out = tmp_path / "b"
    p = _bench("--only", "pwbqp", "--qp-repeats", "2", "--out", out)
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
    assert (out / "machine.json").is_file()


def test_bench_scaling_section(tmp_path):
    out = tmp_path / "s"
    argv = ["--only", "scaling", "--sizes", "10", "100", "--scale-worlds", "corridor"]
    argv += ["--scale-solvers", "banded", "lib-auto", "--solve-timeout", "120", "--out", out]
    _bench(*argv, timeout=600)
    rows = [r for r in _rows(out / "scaling.csv") if r.get("target") in ("10", "100")]
    assert len(rows) == 2
    big = next(r for r in rows if r["target"] == "100")
    assert int(big["n"]) >= 400  # the library's banded range
    assert big["lp"] == "feasible"  # the LP of the worker process
    assert big["banded_st"] == "solved" and big["lib-auto_st"] == "solved/banded"
    assert math.isfinite(float(big["build+best_s"]))
    assert int(big["route_cells"]) > int(rows[0]["route_cells"])


def test_bench_scaling_pipeline_section(tmp_path):
    out = tmp_path / "sp"
    argv = [
        "--only",
        "scaling_pipeline",
        "--gates",
        "2",
        "4",
        "--grid",
        "12",
        "--no-ompl",
        "--repeats",
        "2",
    ]
    p = _bench(*argv, "--out", out, timeout=300)
    assert "failed" not in p.stdout, p.stdout
    rows = _rows(out / "scaling_pipeline.csv")
    assert [(r["family"], r["size"], r["via"]) for r in rows] == [
        ("slalom", "2", "graph"),
        ("slalom", "4", "graph"),
        ("grid", "12", "graph"),
    ]
    assert all(r["status"] == "ok" and float(r["total"]) > 0 for r in rows)
    ratios = _rows(out / "scaling_pipeline_ratios.csv")
    assert len(ratios) == 1 and float(ratios[0]["size x"]) == 2.0


def test_bench_results_section(tmp_path):
    out = tmp_path / "r"
    p = _bench("--only", "results", "--result-gates", "3", "--result-repeats", "1", "--out", out)
    assert "failed" not in p.stdout, p.stdout
    (row,) = _rows(out / "results.csv")
    assert row["status"] == "ok" and row["same"] == "yes"
    # the samples moved out: result.json is smaller than with them inside
    assert float(row["json [kB]"]) < float(row["dense json [kB]"])
    assert float(row["npz [kB]"]) > 0


def test_bench_startup_section(tmp_path):
    out = tmp_path / "e"
    _bench("--only", "startup", "--startup-repeats", "1", "--out", out)
    rows = _rows(out / "startup.csv")
    timed = {r["command"]: r for r in rows if r["rc"]}
    assert set(timed) == {
        "python -c pass",
        "python -c 'import hybridplan'",
        "hybridplan --help",
        "hybridplan validate worlds/sparse.yaml",
        "hybridplan solve worlds/sparse.yaml --no-plot --json",
    }
    assert all(r["rc"] == "0" and float(r["median_ms"]) > 0 for r in timed.values())
    imports = [r["command"].split()[1] for r in rows if not r["rc"]]
    assert imports and any(name.startswith("hybridplan") for name in imports)
    # the heavy solvers and planners are not among what validate imports most
    heavy = ("ompl", "fcl", "proxsuite", "clarabel", "toppra")
    assert not [n for n in imports if n.split(".")[0] in heavy], imports


PLUGIN = '''
"""A toy section: one row per --toy-rows, the square of its index."""

CSV = "toy_rows.csv"


def add_arguments(parser):
    parser.add_argument("--toy-rows", type=int, default=1)
    parser.add_argument("--eps", type=float, default=1.0)  # taken: skipped, reported


def run(args):
    return [{"i": i, "square": i * i, "eps": args.eps} for i in range(args.toy_rows)]
'''


def test_bench_discovers_section_modules(tmp_path):
    bench = tmp_path / "bench"
    shutil.copytree(BENCH, bench, ignore=shutil.ignore_patterns("__pycache__"))
    (bench / "toy.py").write_text(textwrap.dedent(PLUGIN))
    (bench / "broken.py").write_text("raise RuntimeError('half-written section')\n")
    (bench / "helper.py").write_text("VALUE = 1  # no run(): not a section\n")
    out = tmp_path / "out"
    p = _bench("--help", bench=bench)
    assert "--toy-rows" in p.stdout and "toy" in p.stdout and "helper" not in p.stdout
    p = _bench("--only", "toy,nosuch", "--toy-rows", "3", "--eps", "0.5", "--out", out, bench=bench)
    assert "import of section module broken.py failed" in p.stdout
    unknown = [ln for ln in p.stdout.splitlines() if ln.startswith("unknown section 'nosuch'")]
    assert unknown and unknown[0].endswith(", toy")  # built-in sections first, then toy
    assert "option skipped" in p.stderr and "--eps" in p.stderr
    rows = _rows(out / "toy_rows.csv")
    assert [(int(r["i"]), int(r["square"]), float(r["eps"])) for r in rows] == [
        (0, 0, 0.5),
        (1, 1, 0.5),
        (2, 4, 0.5),
    ]


def test_bench_footprint_section(tmp_path):
    out = tmp_path / "f"
    _bench("--only", "footprint", "--footprint-worlds", "2", "--out", out)
    rows = _rows(out / "footprint.csv")
    assert sorted(r["planner"] for r in rows) == ["hybridplan", "hybridplan", "ompl-rs", "ompl-rs"]
    for r in rows:  # a body closer than the margin is flagged; no ok path may have one
        if r["ok"] == "True" and r["body"]:
            assert (float(r["body"]) < float(r["margin"]) - 1e-6) == (r["violation"] == "True")
        if r["planner"] == "hybridplan" and r["ok"] == "True":
            assert r["violation"] == "False"


def _maps_module(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import maps

    return maps


def test_bench_maps_json_measures_the_stages_of_a_generated_map(tmp_path, monkeypatch):
    maps = _maps_module(monkeypatch)
    import hybridplan as hp

    argv = ["--kind", "street", "--rows", "160", "--cols", "160", "--res", "1"]
    p = subprocess.run(
        [sys.executable, str(BENCH / "maps.py"), *argv, "--repeats", "2", "--no-solve", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout.strip().splitlines()[-1])
    for k in maps.STAGES:
        assert len(m["cpu"][k]) == 2 and len(m["wall"][k]) == 2
    # the same map, generated here: its pieces and cells are the figures reported
    w = hp.load_world(maps.generate(tmp_path, "street", 160, 160, 1.0))
    assert m["info"]["pieces"] == len(w.obstacles)
    assert m["info"]["cells"] == len(hp.decompose(w, "merged", w.clearance).cells)
    assert m["info"]["pixels"] == 160 * 160
    info = m["info"]
    assert info["peak memory (max RSS) [MB]"] >= info["RSS before the map [MB]"] > 0
    assert info["peak Python allocations [MB]"] > 0


def test_bench_maps_scaling_prints_one_row_per_map(monkeypatch, capsys):
    maps = _maps_module(monkeypatch)
    monkeypatch.setattr(maps, "SCALING", (("street", 96, 1.0), ("street", 128, 0.5)))
    maps.main(["--scaling", "--repeats", "1"])
    out = capsys.readouterr().out
    assert "failed" not in out, out
    assert "street 96 x 96, 1 m" in out and "street 128 x 128, 0.5 m" in out
    assert "peak RSS [MB]" in out and "YAML to decomposition" in out
