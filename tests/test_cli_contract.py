"""The command line's contract: every exit status, messages that name the bad value, the
place of an infeasible problem on stderr, and result.json written byte for byte the same."""

from __future__ import annotations

import json

import pytest
import yaml
from factory import DATA_DIR, WORLDS_DIR

import hybridplan.routing.ompl_route as ompl_route
from hybridplan import load_world, solve
from hybridplan.cli import main
from hybridplan.errors import RoutingError
from hybridplan.result import WALL_CLOCK_KEYS

SPARSE = WORLDS_DIR / "sparse.yaml"
TIMING_KEYS = set(WALL_CLOCK_KEYS)


def _no_route(*args, **kwargs):
    raise RoutingError("OMPL rrtconnect found no route within 1 s")


def _no_routes(monkeypatch) -> None:
    """OMPL and the graph route both find nothing (the pipeline falls back from one to the
    other, so only both failing is ``no_route``)."""
    import hybridplan.routing.graph as graph

    monkeypatch.setattr(ompl_route, "plan_route", _no_route)
    monkeypatch.setattr(graph, "graph_route", _no_route)


def test_a_planner_that_finds_nothing_gives_no_route_from_solve(monkeypatch):
    _no_routes(monkeypatch)
    res = solve(load_world(SPARSE), route="ompl", track=False)
    assert res.status == "no_route" and res.curve is None
    assert "found no route" in res.message and "graph route" in res.message
    assert res.to_dict()["status"] == "no_route"


def test_ompl_finding_nothing_falls_back_to_the_graph_route(monkeypatch):
    monkeypatch.setattr(ompl_route, "plan_route", _no_route)
    res = solve(load_world(SPARSE), route="ompl", track=False)
    # the corridor-guided OMPL attempt comes before the graph route (either may give it)
    assert res.ok and "found no route" in res.warnings[0]
    assert res.attempts[1]["what"] == "ompl-guided"


def test_no_route_exits_4_and_says_so_on_stderr(monkeypatch, capsys, tmp_path):
    _no_routes(monkeypatch)
    code = main(["solve", str(SPARSE), "--no-plot", "--no-track", "--out", str(tmp_path)])
    assert code == 4
    err = capsys.readouterr().err
    assert "no_route" in err and "found no route" in err and "Traceback" not in err


def test_an_internal_error_exits_1_in_one_line(monkeypatch, capsys, tmp_path):
    import hybridplan.pipeline as pipeline

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(pipeline, "solve", broken)
    monkeypatch.delenv("HYBRIDPLAN_DEBUG", raising=False)
    code = main(["solve", str(SPARSE), "--route", "graph", "--no-plot", "--out", str(tmp_path)])
    assert code == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "RuntimeError: a bug" in err and "Traceback" not in err


def test_infeasible_exits_3_and_stderr_names_the_place(capsys, tmp_path):
    world = DATA_DIR / "infeasible_gap.yaml"
    code = main(["solve", str(world), "--route", "graph", "--no-plot", "--out", str(tmp_path)])
    assert code == 3
    err = capsys.readouterr().err
    # the gap of tests/data/infeasible_gap.yaml is between two boxes at x = 5, y = 2.5
    assert "infeasible" in err and "near (5.00, 2.50)" in err, err


#: (key path, bad value, text that the message must contain)
BAD_VALUES = [
    (("robot", "wheelbase"), 1000.0, "1000"),
    (("robot", "wheelbase"), 1.0e308, "1e+308"),
    (("smoother", "lambda"), 1.0e30, "1e+30"),
    (("smoother", "lambda"), -2.5, "-2.5"),
    (("robot", "max_speed"), "fast", "'fast'"),
    (("robot", "max_steering_deg"), 95.0, "95"),
    (("safety_margin",), float("nan"), "nan"),
    (("start",), [0.8, 0.8, 90.0], "90"),
    (("goal",), [50.0, 7.2], "50.0"),
    (("bounds",), [0, 0, -12, 8], "-12"),
]


@pytest.mark.parametrize(("keys", "value", "shown"), BAD_VALUES, ids=lambda v: str(v))
def test_bad_input_message_names_key_and_value(keys, value, shown, tmp_path, capsys):
    data = yaml.safe_load(SPARSE.read_text())
    d = data
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    code = main(["solve", str(path), "--route", "graph", "--no-plot", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and keys[-1] in err and shown in err, err
    assert not out.exists()  # nothing written


CASES = [
    ("sparse", "pwb", ["--no-track"]),
    ("sparse", "pwl", ["--no-track"]),
    ("office", "pwb", []),  # with timing and tracking
    ("parking", "pwl", ["--no-track"]),
    ("narrow_passage", "pwb", ["--no-track", "--no-curvature-limit"]),
]


def _without_timings(d):
    if isinstance(d, dict):
        return {k: _without_timings(v) for k, v in d.items() if k not in TIMING_KEYS}
    if isinstance(d, list):
        return [_without_timings(v) for v in d]
    return d


@pytest.mark.parametrize(("world", "method", "extra"), CASES, ids=[f"{w}-{m}" for w, m, _ in CASES])
def test_result_json_written_twice_is_the_same(world, method, extra, tmp_path, capsys):
    """Byte for byte, once the wall-clock timing values are taken out: the same key order and
    the same numbers as written (re-serialised from the parsed file, floats round-trip)."""
    texts = []
    for run in ("a", "b"):
        out = tmp_path / run
        args = ["solve", str(WORLDS_DIR / f"{world}.yaml"), "--route", "graph", "--no-plot"]
        assert main([*args, "--method", method, *extra, "--out", str(out)]) == 0
        raw = (out / "result.json").read_text()
        texts.append(json.dumps(_without_timings(json.loads(raw)), indent=1))
    capsys.readouterr()
    assert texts[0] == texts[1]
    assert json.loads(texts[0])["method"] == method


def test_warnings_never_reach_the_terminal_unless_asked_for(monkeypatch, capsys):
    import warnings

    import hybridplan.cli as cli

    def noisy(args):
        warnings.warn("invalid value encountered in distance", RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(cli, "_cmd_validate", noisy)
    monkeypatch.delenv("HYBRIDPLAN_DEBUG", raising=False)
    assert main(["validate", str(SPARSE)]) == 0
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("HYBRIDPLAN_DEBUG", "1")
    assert main(["validate", str(SPARSE)]) == 0
    assert "warning: RuntimeWarning: invalid value encountered" in capsys.readouterr().err
