"""Sweeps: suite validation, rows and CSV, a killed sweep resumed, the same rows on Dask."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from factory import WORLDS_DIR

from hybridplan.cli import main
from hybridplan.sweeps.executors import Progress
from hybridplan.sweeps.sweep import SuiteError, load_suite, read_rows, run_case, run_sweep

SMALL = f"""
name: small
worlds:
  - file: {WORLDS_DIR / "sparse.yaml"}
  - file: {WORLDS_DIR / "narrow_passage.yaml"}
  - generator: random
    seeds: 0..1
    n_obstacles: 6
methods: [pwb, pwl]
grid: {{route: graph, track: false, curvature_limit: false}}
"""


def _write(tmp_path: Path, text: str, name: str = "suite.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _key(r) -> tuple:
    v = r.get("path_length")
    return r["case_id"], r["status"], None if v in (None, "") else round(float(v), 6)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The small suite run once locally with two workers: (suite path, out dir, exit status)."""
    d = tmp_path_factory.mktemp("small")
    suite = _write(d, SMALL)
    out = d / "out"
    return suite, out, run_sweep(suite, out, workers=2, progress=False)


BAD = [
    ("worlds: []\n", "key 'worlds'"),
    ("worlds: [{file: nowhere.yaml}]\n", "key 'worlds[0].file'"),
    ("worlds: [{generator: random, seeds: 0-49}]\n", "key 'worlds[0].seeds'"),
    ("worlds: [{generator: random, seeds: [0], obstacles: 3}]\n", "key 'worlds[0].obstacles'"),
    (
        "worlds: [{generator: random, seeds: [0], n_obstacles: 2.5}]\n",
        "key 'worlds[0].n_obstacles'",
    ),
    ("worlds: [{generator: maze, seeds: [0]}]\n", "key 'worlds[0].generator'"),
    ("worlds: [{generator: random, seeds: [0]}]\nmethods: [pwc]\n", "key 'methods[0]'"),
    ("worlds: [{generator: random, seeds: [0]}]\ngrid: {route: rrt}\n", "key 'grid.route'"),
    ("worlds: [{generator: random, seeds: [0]}]\ngrid: {margin: -1}\n", "key 'grid.margin'"),
    ("worlds: [{generator: random, seeds: [0]}]\ngrid: {lamda: 3}\n", "key 'grid.lamda'"),
    ("worlds: [{generator: random, seeds: [0]}]\ngrid: {track: yes please}\n", "key 'grid.track'"),
    ("worlds: [{generator: random, seeds: [0]}]\nworlds: []\n", "duplicate key"),
    ("worlds: [{generator: random, seeds: [0]}\n", "malformed YAML at line"),
    ("- just a list\n", "expected a mapping"),
    ("worlds: [{generator: random, seeds: [0]}]\nmethod: pwb\n", "key 'method'"),
]


@pytest.mark.parametrize(("text", "where"), BAD, ids=[w for _, w in BAD])
def test_invalid_suite_exits_2_naming_the_key(tmp_path, capsys, text, where):
    suite = _write(tmp_path, text)
    with pytest.raises(SuiteError, match="Suite|suite|key|YAML|mapping") as e:
        load_suite(suite)
    assert where in str(e.value) and str(suite) in str(e.value)
    out = tmp_path / "out"
    assert main(["sweep", str(suite), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hybridplan: error: ") and where in err
    assert not out.exists()  # nothing written


def test_invalid_suite_through_the_command_has_no_traceback(tmp_path):
    suite = _write(tmp_path, "worlds: [{generator: random, seeds: [0]}]\ngrid: {kind: hex}\n")
    p = subprocess.run(
        [sys.executable, "-m", "hybridplan.cli", "sweep", str(suite), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and "key 'grid.kind'" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_bad_workers_exits_2(tmp_path, capsys):
    suite = _write(tmp_path, SMALL)
    assert main(["sweep", str(suite), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_suite_expansion_and_stable_ids(tmp_path):
    cases = load_suite(_write(tmp_path, SMALL))
    assert len(cases) == 8 and len({c.case_id for c in cases}) == 8
    # the same content gives the same ids, whatever the key order and spelling of the grid
    again = load_suite(
        _write(
            tmp_path,
            SMALL.replace(
                "{route: graph, track: false, curvature_limit: false}",
                "{curvature_limit: [false], track: false, route: graph, seed: 0}",
            ),
            "b.yaml",
        )
    )
    assert [c.case_id for c in again] == [c.case_id for c in cases]
    assert {c.world for c in cases} == {"sparse", "narrow_passage", "random-0", "random-1"}


def test_small_sweep_writes_rows_csv_and_figure(small, capsys):
    suite, out, status = small
    assert status == 0
    rows = read_rows(out / "rows.jsonl")
    ids = [c.case_id for c in load_suite(suite)]
    assert sorted(r["case_id"] for r in rows) == sorted(ids)
    assert all(r["status"] == "ok" for r in rows), [r["message"] for r in rows]
    table = _csv(out / "results.csv")
    assert [r["case_id"] for r in table] == ids  # suite order
    for col in (
        "world",
        "method",
        "route",
        "margin",
        "lambda",
        "status",
        "message",
        "path_length",
        "n_variables",
        "n_constraints",
        "time_smooth",
        "time_total",
    ):
        assert col in table[0], col
    assert all(float(r["path_length"]) > 0 and float(r["time_smooth"]) > 0 for r in table)
    assert (out / "sweep.png").stat().st_size > 10_000
    # a rerun runs nothing and leaves the rows as they were
    before = (out / "rows.jsonl").read_bytes()
    assert run_sweep(suite, out, workers=2, progress=False) == 0
    assert (out / "rows.jsonl").read_bytes() == before
    assert "8 cases (0 run now, 8 from an earlier run)" in capsys.readouterr().out


def test_run_case_is_a_pure_function_of_the_case(small):
    case = load_suite(small[0])[0]
    a, b = run_case(case), run_case(case)

    def drop(r):
        return {k: v for k, v in r.items() if not k.startswith("time_") and not k.endswith("_time")}

    assert drop(a) == drop(b) and a["status"] == "ok"


def test_failing_case_becomes_an_error_row(tmp_path):
    # start and goal cannot keep 3 m from the bounds in the 3 m wide start band
    suite = _write(
        tmp_path,
        SMALL.replace(
            "n_obstacles: 6", "n_obstacles: 6\n    margin: 3.0\n    max_attempts: 2"
        ).replace("0..1", "[0]"),
    )
    out = tmp_path / "out"
    assert run_sweep(suite, out, workers=1, progress=False) == 1  # finished, with an error
    rows = {r["world"] + r["method"]: r for r in _csv(out / "results.csv")}
    assert len(rows) == 6
    bad = rows["random-0pwb"]
    assert bad["status"] == "error" and "WorldError" in bad["message"]
    assert rows["sparsepwb"]["status"] == "ok"


def test_killed_sweep_resumes_with_every_case_once(tmp_path):
    suite = _write(
        tmp_path,
        f"""
worlds:
  - generator: random
    seeds: 0..4
    n_obstacles: 10
  - file: {WORLDS_DIR / "sparse.yaml"}
methods: [pwb, pwl]
grid: {{route: graph, track: true, margin: [0.2], curvature_limit: false}}
""",
    )
    ids = [c.case_id for c in load_suite(suite)]
    assert len(ids) == 12
    out, full = tmp_path / "out", tmp_path / "full"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    n_kill = 3
    p = subprocess.run(
        [sys.executable, "-c", KILL_AFTER, str(suite), str(out), str(n_kill)],
        env=env,
        start_new_session=True,  # the kill takes the sweep's own process group only
        capture_output=True,
        timeout=300,
    )
    assert p.returncode == -signal.SIGKILL, p.stderr.decode()[-2000:]
    rows = out / "rows.jsonl"
    assert rows.read_bytes().count(b"\n") == n_kill  # killed right after its third row
    with open(rows, "ab") as f:  # and as if the kill had cut a row in half
        f.write(b'{"case_id": "' + ids[-1].encode() + b'", "sta')
    cmd = [sys.executable, "-m", "hybridplan.cli", "sweep", str(suite), "--out", str(out)]
    r = subprocess.run([*cmd, "--workers", "1"], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"({len(ids) - n_kill} run now, {n_kill} from an earlier run)" in r.stdout
    assert "\r" not in r.stderr  # stderr is a pipe: plain progress lines
    assert "sweep: 12/12 cases" in r.stderr
    assert not any(p.name.startswith(".") for p in out.iterdir()), list(out.iterdir())
    lines = rows.read_bytes().splitlines()
    got = [json.loads(line)["case_id"] for line in lines]  # every line whole
    assert sorted(got) == sorted(ids)
    # the resumed rows equal those of an uninterrupted run, but for the timings
    assert run_sweep(suite, full, workers=2, progress=False) == 0
    resumed = {r["case_id"]: _untimed(r) for r in read_rows(rows)}
    whole = {r["case_id"]: _untimed(r) for r in read_rows(full / "rows.jsonl")}
    assert resumed == whole


def _untimed(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith("time_") and not k.endswith("_time")}


#: Runs a sweep with one worker and kills its whole process group right after the N-th row
#: is written and fsynced: a kill at a known place, whatever the machine's speed.
KILL_AFTER = """
import os, signal, sys
from hybridplan.sweeps import sweep

n = int(sys.argv[3])
write = sweep._RowWriter.write
count = [0]


def write_then_die(self, row):
    write(self, row)
    count[0] += 1
    if count[0] == n:
        os.killpg(os.getpgrp(), signal.SIGKILL)


sweep._RowWriter.write = write_then_die
if __name__ == "__main__":
    sys.exit(sweep.run_sweep(sys.argv[1], sys.argv[2], workers=1, progress=False))
"""


@pytest.mark.parametrize("tty", [False, True])
def test_progress_is_plain_lines_off_a_terminal(tty, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm", None)  # the built-in counter, not tqdm
    bar = Progress(45, 5, True, tty=tty)
    for i in range(40):
        bar.update("ok" if i % 4 else "infeasible")
    bar.close()
    err = capsys.readouterr().err
    assert "sweep: 45/45 cases (infeasible 10, ok 30)" in err
    if tty:
        assert err.count("\r") == 41  # redrawn in place
    else:
        assert "\r" not in err and err.count("\n") == 20  # every 2 cases of 40, one per line


def test_dask_local_cluster_gives_the_same_rows(small, tmp_path):
    import distributed  # a declared test dependency: its absence is a failure

    suite, out, _ = small
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=":0"
    ) as cluster:
        out2 = tmp_path / "dask"
        assert run_sweep(suite, out2, dask_address=cluster.scheduler_address, progress=False) == 0
    local = {_key(r) for r in _csv(out / "results.csv")}
    remote = {_key(r) for r in _csv(out2 / "results.csv")}
    assert remote == local and len(remote) == 8


def test_dask_unreachable_scheduler_exits_2(tmp_path, capsys):
    import dask
    import distributed  # noqa: F401 - a declared test dependency

    suite = _write(tmp_path, SMALL)
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        assert (
            main(["sweep", str(suite), "--out", str(tmp_path / "o"), "--dask", "tcp://127.0.0.1:9"])
            == 2
        )
    assert "cannot connect" in capsys.readouterr().err


CRASHY = """
import os
import sys

from hybridplan.sweeps import sweep


def run_case(case):
    if case.world == "random-1" and case.method == "pwl":
        os._exit(7)  # as a segfault in a native library would end the worker
    return sweep.run_case(case)


if __name__ == "__main__":
    sweep.run_case = run_case  # the pool submits the module's run_case
    sys.exit(sweep.run_sweep(sys.argv[1], sys.argv[2], workers=2, progress=False))
"""


def test_a_case_that_kills_its_worker_is_an_error_row_and_the_rest_run(tmp_path):
    (tmp_path / "crashy.py").write_text(CRASHY)
    suite = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(tmp_path)}
    p = subprocess.run(
        [sys.executable, "-m", "crashy", str(suite), str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert p.returncode == 1, p.stderr  # finished, with one error row
    rows = {(r["world"], r["method"]): r for r in _csv(out / "results.csv")}
    assert len(rows) == 8
    bad = rows.pop(("random-1", "pwl"))
    assert bad["status"] == "error" and "worker process died" in bad["message"]
    assert all(r["status"] == "ok" for r in rows.values())


def test_suite_yaml_aliases_and_huge_ranges_are_refused(tmp_path):
    with pytest.raises(SuiteError, match="aliases"):
        load_suite(_write(tmp_path, "a: &x [1, 2]\nworlds: *x\n"))
    with pytest.raises(SuiteError, match="worlds\\[0\\].seeds"):
        load_suite(_write(tmp_path, "worlds: [{generator: random, seeds: 0..999999999}]\n"))


def test_sweep_figure_is_titled_after_the_suite_and_small_groups_are_points(tmp_path, monkeypatch):
    import hybridplan.plotting.world as pw
    from hybridplan.plotting.sweeps import plot_sweep

    rows = [("pwb", 10.0 + i, 0.1 + 0.01 * i, 5 + i) for i in range(6)]
    rows += [("pwl", 12.0, 0.3, 5), ("pwl", 13.0, 0.2, 6)]  # two rows: drawn as points
    csv_path = tmp_path / "results.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "status",
                "method",
                "margin",
                "path_length",
                "max_deviation",
                "route_cells",
                "time_smooth",
            ]
        )
        for m, length, dev, cells in rows:
            w.writerow(["ok", m, 0.2, length, dev, cells, 0.01])
    figs = []
    monkeypatch.setattr(pw, "save", lambda fig, path: figs.append(fig))
    assert plot_sweep(csv_path, tmp_path / "sweep.png", title="my-suite")
    fig = figs[0]
    assert fig._suptitle.get_text() == "my-suite: 8 ok rows of 8"
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"median", "mean", "each run (groups of < 5)"} <= set(labels)
    points = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and len(ln.get_xdata()) == 2]
    assert len(points) == 1 and sorted(points[0].get_ydata()) == [12.0, 13.0]
    assert "safety margin(s)" in [t.get_text() for t in fig.axes[1].get_legend().get_texts()]


def test_a_second_sweep_on_the_same_folder_is_refused_and_no_lock_file_stays(tmp_path):
    from hybridplan.sweeps.sweep import _lock, _unlock

    out = tmp_path / "out"
    out.mkdir()
    # the lock is taken the way another process would hold it: a descriptor of the folder
    held = _lock(out)
    try:
        suite = _write(tmp_path, SMALL)
        with pytest.raises(SuiteError, match="another sweep is writing to this folder"):
            run_sweep(suite, out, workers=1, progress=False)
    finally:
        _unlock(held)
    assert list(out.iterdir()) == []  # refused before writing anything, no lock file
    again = _lock(out)  # released: can be taken again
    _unlock(again)
