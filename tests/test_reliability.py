"""Reliability under adversarial use: many obstacles, input-size limits, determinism across
processes, solver trust (infeasible verdicts LP-confirmed, a failing or lying ProxSuite falls
back to Clarabel), and a CLI that writes nothing for an invalid world.

Each piece goes through the public API (or the ``hybridplan`` command) so that the internals of
the smoother may change underneath.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import yaml
from factory import ROOT
from oracle import assert_safe

import hybridplan.world.model as hw
from hybridplan import WorldError, load_world, solve, world_from_dict
from hybridplan.smoothing import qp as hqp
from hybridplan.smoothing.qp import QProblem, lp_feasible, solve_qp
from hybridplan.world.generators import grid_world

#: Grid of small squares for the many-obstacles test: NX x NY obstacles (1000). How long it
#: takes is measured by the benchmarks, not asserted here.
NX, NY = 40, 25


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    env.pop("HYBRIDPLAN_DEBUG", None)
    env.update(extra)
    return env


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("hybridplan")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "hybridplan.cli"]


# ----------------------------------------------------------------------------- sizes
def test_many_obstacles_are_solved_and_the_path_is_safe(tmp_path):
    data = grid_world(NX, NY)
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(data))
    w = load_world(path)
    assert len(w.obstacles) == NX * NY
    res = solve(w, route="graph", track=False)
    # every gap between the squares is 0.8 m, four times the margin: a path exists
    assert res.status == "ok", res.message
    assert_safe(data, res.curve)


def _small_world(n_obstacles: int = 3) -> dict:
    """A valid world with ``n_obstacles`` squares in a row."""
    d = grid_world(n_obstacles, 1)
    d["bounds"] = [0.0, -1.0, float(n_obstacles) + 1.0, 2.0]
    d["start"], d["goal"] = [0.5, -0.5, 0.0], [n_obstacles + 0.5, -0.5, 0.0]
    return d


def _small_world_file(tmp_path: Path, n_obstacles: int = 3) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(_small_world(n_obstacles)))
    return path


def test_a_file_above_the_size_limit_is_refused_before_parsing(tmp_path, monkeypatch):
    good = _small_world_file(tmp_path)
    load_world(good)  # valid under the real limit
    size = good.stat().st_size
    monkeypatch.setattr(hw, "MAX_FILE_BYTES", size - 1)
    with pytest.raises(WorldError) as e:
        load_world(good)
    msg = str(e.value)
    assert str(good) in msg and str(size - 1) in msg and "limit" in msg, msg
    assert "\n" not in msg
    # refused on its size alone: garbage content is not even parsed
    junk = tmp_path / "junk.yaml"
    junk.write_text("{[: not yaml at all" * 50)
    monkeypatch.setattr(hw, "MAX_FILE_BYTES", 100)
    with pytest.raises(WorldError, match="limit"):
        load_world(junk)


def test_more_obstacles_than_the_limit_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(hw, "MAX_OBSTACLES", 2)
    path = _small_world_file(tmp_path, n_obstacles=3)
    with pytest.raises(WorldError) as e:
        load_world(path)
    msg = str(e.value)
    assert "obstacles" in msg and "2" in msg and str(path) in msg, msg
    with pytest.raises(WorldError, match="obstacles"):
        world_from_dict(_small_world(3))
    monkeypatch.setattr(hw, "MAX_OBSTACLES", 3)
    assert len(load_world(path).obstacles) == 3  # at the limit: accepted


def test_cli_reports_the_size_limit_as_invalid_input(tmp_path, monkeypatch, capsys):
    from hybridplan.cli import main

    path = _small_world_file(tmp_path)
    monkeypatch.setattr(hw, "MAX_FILE_BYTES", 10)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "limit" in err and "Traceback" not in err, err


# ----------------------------------------------------------------------------- determinism
_DETERMINISM = textwrap.dedent("""
    import json, sys
    from hybridplan import load_world, solve

    def strip(d):
        if isinstance(d, dict):
            return {k: strip(v) for k, v in d.items() if k not in ("timings", "seconds")
                    and not (k.endswith("_time") and k != "execution_time")}
        if isinstance(d, list):
            return [strip(v) for v in d]
        return d

    res = solve(load_world(sys.argv[1]), route="ompl", seed=int(sys.argv[2]))
    d = res.to_dict()
    for part in ("trajectory", "tracking"):  # the samples of the companion file too
        d[part + "_samples"] = {k: v.tolist() for k, v in getattr(res, part).arrays().items()}
    sys.stdout.write(json.dumps(strip(d), sort_keys=True))
""")


def test_same_world_options_and_seed_give_identical_bytes_in_two_processes():
    world = str(ROOT / "worlds" / "narrow_passage.yaml")
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _DETERMINISM, world, "11"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=_env(PYTHONHASHSEED=str(h)),
        )
        for h in (1, 2)
    ]  # different hash seeds: no dependence on set/dict order
    outs = []
    for p in procs:
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0, err.decode()[-2000:]
        outs.append(out)
    a, b = outs
    d = json.loads(a)
    assert d["status"] == "ok", d["message"]
    assert d["options"]["seed"] == 11 and d["options"]["route"] == "ompl"
    assert "execution_time" in d["metrics"]  # kept: it is a result, not a wall-clock time
    if a != b:
        da, db = json.loads(a), json.loads(b)
        diff = [k for k in sorted(set(da) | set(db)) if da.get(k) != db.get(k)]
        pytest.fail(f"results differ between processes in keys {diff}")


# ----------------------------------------------------------------------------- solver trust
def _qp(C=None, lo=None, hi=None, A=None, b=None, q=(-1.0, -1.0)) -> QProblem:
    n = 2
    return QProblem(
        P=sp.identity(n, format="csc"),
        q=np.asarray(q, float),
        A=sp.csc_matrix((0, n)) if A is None else sp.csc_matrix(np.asarray(A, float)),
        b=np.zeros(0) if b is None else np.asarray(b, float),
        C=sp.csc_matrix((0, n)) if C is None else sp.csc_matrix(np.asarray(C, float)),
        l=np.zeros(0) if lo is None else np.asarray(lo, float),
        u=np.zeros(0) if hi is None else np.asarray(hi, float),
    )


INFEASIBLE = {
    "x0>=1 and x0<=0": _qp(C=[[1, 0], [1, 0]], lo=[1, -np.inf], hi=[np.inf, 0]),
    "l>u on one row": _qp(C=[[1, 0]], lo=[1], hi=[0]),
    "x0=1 and x0=2": _qp(A=[[1, 0], [1, 0]], b=[1, 2]),
    "x0=1 and x0<=0": _qp(C=[[1, 0]], lo=[-np.inf], hi=[0], A=[[1, 0]], b=[1]),
}


@pytest.mark.parametrize("backend", ["auto", "dense", "sparse", "clarabel"])
@pytest.mark.parametrize("case", list(INFEASIBLE), ids=list(INFEASIBLE))
def test_infeasible_qp_is_reported_infeasible_without_a_point(case, backend):
    prob = INFEASIBLE[case]
    assert not lp_feasible(prob)  # the oracle agrees that no point exists
    sol = solve_qp(prob, backend=backend)
    assert sol.found is False and sol.status == "infeasible" and sol.x is None, sol


def test_infeasible_verdict_comes_from_the_lp(monkeypatch):
    """If the LP said 'feasible', the same problem must not be reported infeasible."""
    prob = INFEASIBLE["x0>=1 and x0<=0"]
    monkeypatch.setattr(hqp, "lp_feasible", lambda *a, **k: True)
    sol = solve_qp(prob)
    assert sol.status != "infeasible" and not sol.found and sol.x is None, sol


class _FakeProxQP:
    """Stands in for ``proxsuite.proxqp.{dense,sparse}.QP``: never solves; reports ``status``
    and returns ``x`` (the behaviours ProxSuite was seen to have: MAX_ITER on a feasible
    problem, or a bogus verdict)."""

    calls = 0

    def __init__(self, status, x, *shape):
        import types

        self.n = shape[0]
        self.settings = types.SimpleNamespace()
        info = types.SimpleNamespace(
            status=status, iter=4000, setup_time=0.0, solve_time=0.0, run_time=0.0
        )
        self.results = types.SimpleNamespace(info=info, x=np.full(self.n, x))

    def init(self, *a, **k):
        pass

    def solve(self, *a, **k):
        type(self).calls += 1

    def update(self, *a, **k):
        pass


def _feasible_pwb():
    from hybridplan import load_world
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.pwb import build_pwb

    w = load_world(ROOT / "worlds" / "sparse.yaml")
    dec = decompose(w, "merged", w.clearance)
    cells, _ = graph_route(
        dec, w.start.xy, w.goal.xy, dec.locate(w.start.xy), dec.locate(w.goal.xy)
    )
    for per_cell in (1, 2, 3):
        prob = build_pwb(
            make_corridor(dec, cells),
            w.start.xy,
            w.goal.xy,
            w.lam,
            per_cell,
            w.start.yaw,
            w.goal.yaw,
        ).qp
        if lp_feasible(prob):
            return prob
    raise AssertionError("no feasible PWB problem on sparse.yaml with 1 to 3 segments per cell")


@pytest.mark.parametrize("behaviour", ["max_iter", "primal_infeasible", "solved_but_wrong"])
def test_a_failing_or_lying_proxsuite_falls_back_to_clarabel(monkeypatch, behaviour):
    import proxsuite

    prob = _feasible_pwb()
    ref = solve_qp(prob)  # the real ProxSuite (or whatever the library picks) first
    assert ref.found
    f_ref = prob.objective(ref.x)
    out = proxsuite.proxqp.QPSolverOutput
    status, x = {
        "max_iter": (out.PROXQP_MAX_ITER_REACHED, 0.0),
        "primal_infeasible": (out.PROXQP_PRIMAL_INFEASIBLE, 0.0),
        "solved_but_wrong": (out.PROXQP_SOLVED, 1e3),
    }[behaviour]

    class Fake(_FakeProxQP):
        calls = 0

        def __init__(self, *shape):
            super().__init__(status, x, *shape)

    monkeypatch.setattr(proxsuite.proxqp.dense, "QP", Fake)
    monkeypatch.setattr(proxsuite.proxqp.sparse, "QP", Fake)
    for backend in ("auto", "dense", "sparse"):
        sol = solve_qp(prob, backend=backend)
        assert sol.found and sol.status == "solved", (backend, sol)
        assert not sol.solver.startswith("proxsuite"), (backend, sol.solver)
        assert "clarabel" in sol.solver
        eq, ineq = prob.residuals(sol.x)  # verified here, independently of the library
        assert eq <= 1e-7 and ineq <= 1e-7
        assert abs(prob.objective(sol.x) - f_ref) <= 1e-6 * max(1.0, abs(f_ref))
    assert Fake.calls >= 3, "the fake ProxSuite was not called: the test did not test anything"


# ----------------------------------------------------------------------------- CLI
BAD_WORLDS = {
    "malformed": "bounds: [0, 0, 10\nstart: [1, 1]\n",
    "unknown key": "bounds: [0, 0, 10, 6]\nstart: [1, 3]\ngoal: [9, 3]\nspeed: 3\n",
    "start in obstacle": (
        "bounds: [0, 0, 10, 6]\nobstacles: [[[0, 0], [3, 0], [3, 6], [0, 6]]]\n"
        "start: [1, 3]\ngoal: [9, 3]\n"
    ),
    "python tag": "bounds: !!python/object/apply:os.system ['true']\nstart: [1, 3]\ngoal: [9, 3]\n",
}


@pytest.mark.parametrize("case", list(BAD_WORLDS), ids=list(BAD_WORLDS))
def test_cli_solve_on_an_invalid_world_writes_nothing_and_exits_2(tmp_path, case):
    world = tmp_path / "bad.yaml"
    world.write_text(BAD_WORLDS[case])
    out = tmp_path / "out"
    plot = tmp_path / "elsewhere.png"
    p = subprocess.run(
        [*_cli(), "solve", str(world), "--out", str(out), "--plot", str(plot)],
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
    )
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert str(world) in p.stderr, p.stderr
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())
    assert not plot.exists()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.yaml"]
