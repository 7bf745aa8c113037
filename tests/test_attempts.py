"""Tests of the pipeline's attempts, warnings, route fallback and deadline, and of the CLI's
option handling (every invalid option: exit 2, one line, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPARSE = ROOT / "worlds" / "sparse.yaml"
OFFICE = ROOT / "worlds" / "office.yaml"


def test_attempts_record_the_route_and_the_smoothing():
    res = hp.solve(hp.load_world(SPARSE), route="graph", track=False)
    stages = [(a["stage"], a["outcome"]) for a in res.attempts]
    assert stages == [("route", "ok"), ("smooth", "ok")]
    assert all(a["seconds"] >= 0 for a in res.attempts)
    assert [a["what"] for a in res.to_dict()["attempts"]] == [a["what"] for a in res.attempts]


def test_a_route_without_a_forward_connection_is_replaced_before_smoothing():
    # office's OMPL route passes the table on the side that asks for a hairpin at the goal:
    # the graph route, which reaches the goal forward, is smoothed first, and only it
    res = hp.solve(hp.load_world(OFFICE), track=False)
    assert res.ok
    decided = [a for a in res.attempts if a["stage"] == "decide"]
    assert [(a["what"], a["outcome"]) for a in decided] == [("graph first", "graph")]
    assert "goal has no forward connection" in decided[0]["reason"]
    smoothed = [a for a in res.attempts if a["stage"] == "smooth"]
    assert len(smoothed) == 1 and smoothed[0]["outcome"] == "ok"
    assert smoothed[0]["what"].startswith("graph cells")
    assert "route_fallback" in res.metrics and res.metrics.get("n_cusps", 0) == 0


def test_a_curvature_fallback_is_an_attempt_with_its_reason():
    # both poses connect forward to the OMPL route, whose cells still admit no
    # curvature-bounded path (a tight spot along it): the fallbacks follow, each recorded
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    res = hp.solve(world_from_dict(random_heading_world(12)), track=False)
    assert res.ok
    assert not [a for a in res.attempts if a["stage"] == "decide"]
    smoothed = [a for a in res.attempts if a["stage"] == "smooth"]
    assert smoothed[0]["outcome"] == "unbounded" and smoothed[-1]["outcome"] == "ok"
    assert all(a["reason"] for a in smoothed[:-1])
    assert "route_fallback" in res.metrics


def test_ompl_without_a_route_falls_back_to_the_graph_route(monkeypatch):
    from hybridplan.errors import RoutingError
    from hybridplan.routing import guided, ompl_route

    def no_route(*a, **kw):  # independent of the machine's speed: neither OMPL attempt finds one
        raise RoutingError(f"OMPL found no route in {kw.get('time_limit', 0):g} s (test)")

    monkeypatch.setattr(ompl_route, "plan_route", no_route)
    monkeypatch.setattr(guided, "plan_guided_route", no_route)
    w = hp.load_world(SPARSE)
    res = hp.solve(w, track=False)
    assert res.ok, res.message
    assert res.attempts[0]["outcome"] == "no_route"
    # the corridor-guided OMPL attempt comes second (no route either), then the graph
    assert res.attempts[1] == {**res.attempts[1], "what": "ompl-guided", "outcome": "no_route"}
    assert res.attempts[2] == {**res.attempts[2], "what": "graph", "outcome": "ok"}
    assert res.warnings and "OMPL found no route" in res.warnings[0]
    assert res.metrics["route_fallback"] == res.warnings[0]


def test_an_exhausted_deadline_is_a_timeout_naming_the_stage():
    res = hp.solve(hp.load_world(SPARSE), deadline=1e-9)
    assert res.status == "timeout"
    assert "before the route stage" in res.message and res.curve is None


@pytest.mark.parametrize(
    "transform, needle",
    [
        (lambda P, w: P[3:4], "1 point"),
        (lambda P, w: P[::-1], "reversed"),
        (lambda P, w: np.array([w.start.xy, w.goal.xy]), "crosses an obstacle"),
        (lambda P, w: np.vstack([P[:2], [[-5.0, -5.0]], P[2:]]), "outside the bounds"),
        (lambda P, w: np.vstack([P[0] + [3.0, 0.0], P[1:]]), "starts 3.000 m from the start"),
    ],
)
def test_smooth_reports_what_it_repaired(transform, needle):
    w = hp.load_world(SPARSE)
    P = np.asarray(hp.solve(w, route="graph", track=False).route)
    res = hp.smooth(transform(P, w), w, track=False)
    assert any(needle in m for m in res.warnings), res.warnings
    assert res.attempts[0]["outcome"] == "repaired"
    assert needle in res.attempts[0]["reason"]


def test_a_clean_user_route_has_no_warning():
    w = hp.load_world(SPARSE)
    ref = hp.solve(w, route="graph", track=False, method="pwl")
    res = hp.smooth(ref.curve.points, w, track=False)
    assert res.ok and res.warnings == []


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--planner", "foo"], "unknown planner 'foo'"),
        (["--seed", "-5"], "(got -5)"),
        (["--method", "nope"], "unknown method 'nope'"),
        (["--lambda", "nan"], "lambda"),
        (["--time-limit", "0"], "time_limit"),
        (["--deadline", "-1"], "deadline"),
    ],
)
def test_cli_invalid_option_exits_2_before_any_work(tmp_path, capsys, args, needle):
    out = tmp_path / "o"
    code = main(["solve", str(SPARSE), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_output_place_is_checked_first(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["solve", str(SPARSE), "--out", str(afile)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert afile.read_text() == "x"


def test_cli_names_are_case_insensitive_and_verbose_prints_attempts(tmp_path, capsys):
    code = main(
        ["solve", str(SPARSE), "--method", "PWB", "--route", "GRAPH", "--no-plot", "--no-track",
         "--out", str(tmp_path), "--verbose"]
    )  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    assert "attempt [route] graph: ok" in out and "attempt [smooth]" in out
    d = json.loads((tmp_path / "result.json").read_text())
    assert d["options"]["method"] == "pwb" and d["attempts"][0]["what"] == "graph"


def test_a_stage_that_produces_nan_is_an_error_naming_it(monkeypatch, capsys, tmp_path):
    import hybridplan.pipeline.attempts as attempts
    from hybridplan.curves import BezierCurve
    from hybridplan.pipeline.solve import NumericError
    from hybridplan.smoothing.smoother import Smoothing

    def nan_smoother(world, dec, cells, settings):
        P = np.full((2, 3, 2), np.nan)
        return Smoothing(BezierCurve(P), "ok", {})

    monkeypatch.setattr(attempts, "smooth_in_cells", nan_smoother)
    with pytest.raises(NumericError, match="the smooth stage produced a non-finite value"):
        hp.solve(hp.load_world(SPARSE), route="graph", track=False)
    code = main(["solve", str(SPARSE), "--route", "graph", "--no-plot", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 1 and "smooth stage" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "result.json").exists()


def test_a_path_that_cannot_be_timed_is_not_ok(monkeypatch):
    import hybridplan.timing as timing
    from hybridplan.errors import TimingError

    def fails(curve, robot, **kw):
        raise TimingError("TOPPRA found no time-parameterisation")

    monkeypatch.setattr(timing, "time_parameterize", fails)
    res = hp.solve(hp.load_world(SPARSE), route="graph")
    assert res.status == "infeasible" and res.metrics["infeasible_reason"] == "timing"
    assert "TOPPRA" in res.message and res.curve is not None  # kept for inspection


def test_ok_needs_the_drive_a_deadline_before_it_is_a_timeout(monkeypatch):
    import importlib

    solve_mod = importlib.import_module("hybridplan.pipeline.ledger")
    real = solve_mod.Ledger.remaining

    def out_after_the_check(self):  # the budget runs out once the path has been checked
        return -1.0 if "verify" in self.timings else real(self)

    monkeypatch.setattr(solve_mod.Ledger, "remaining", out_after_the_check)
    res = hp.solve(hp.load_world(SPARSE), route="graph")
    assert res.status == "timeout" and "before the timing stage" in res.message
    assert res.curve is None and res.trajectory is None
