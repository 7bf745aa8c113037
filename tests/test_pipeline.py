"""End to end: OMPL route, post-smoothing of a user's OMPL plan, determinism, result.json."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest
from factory import BUNDLED, ROOT
from oracle import assert_safe

from hybridplan import load_world, smooth, solve
from hybridplan.result import WALL_CLOCK_KEYS
from hybridplan.resultfile import read_arrays


def _drop_timings(d):
    if isinstance(d, dict):
        return {
            k: _drop_timings(v) for k, v in d.items() if k not in (*WALL_CLOCK_KEYS, "plan_time")
        }
    if isinstance(d, list):
        return [_drop_timings(v) for v in d]
    return d


def _assert_verified(world, res):
    assert res.status == "ok", res.message
    assert_safe(world, res.curve)


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_solve_default_ompl_route(path):
    """The default pipeline (OMPL route, curvature bound on): safe by the oracle, and within
    the robot's curvature bound on every bundled world (sampled by the oracle's own formula)."""
    w = load_world(path)
    res = solve(w, route="ompl", seed=3, track=False)
    _assert_verified(w, res)
    assert res.metrics.get("curvature_limited") is not False, res.metrics["curvature_blocked_at"]
    assert_safe(w, res.curve, kappa_max=w.robot.kappa_max)


@pytest.mark.parametrize("planner", ["rrtstar", "bitstar"])
def test_solve_optimising_planners(planner):
    w = load_world(ROOT / "worlds" / "sparse.yaml")
    _assert_verified(w, solve(w, route="ompl", planner=planner, time_limit=0.3, track=False))


def test_smooth_a_plan_made_with_omples_own_api():
    spec = importlib.util.spec_from_file_location(
        "smooth_ompl_plan", ROOT / "scripts" / "smooth_ompl_plan.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    w = load_world(ROOT / "worlds" / "sparse.yaml")
    res = mod.plan_with_ompl(w, seconds=0.5, seed=2)
    _assert_verified(w, res)
    assert res.options["route"] == "user"


def test_smooth_accepts_waypoint_arrays():
    w = load_world(ROOT / "worlds" / "sparse.yaml")
    ref = solve(w, route="graph", track=False)
    res = smooth(np.asarray(ref.route), w, track=False)
    _assert_verified(w, res)


def test_same_seed_same_result_bytes():
    w = load_world(ROOT / "worlds" / "narrow_passage.yaml")
    a = solve(w, route="ompl", seed=7).to_dict()
    b = solve(w, route="ompl", seed=7).to_dict()
    assert json.dumps(_drop_timings(a), sort_keys=True) == json.dumps(
        _drop_timings(b), sort_keys=True
    )


def test_cli_solve_writes_result_json(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "hybridplan.cli",
            "solve",
            str(ROOT / "worlds" / "narrow_passage.yaml"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "leaked" not in p.stderr + p.stdout and "Traceback" not in p.stderr
    d = json.loads((tmp_path / "result.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 1000
    assert d["status"] == "ok" and d["curve"]["type"] == "pwb"
    assert np.array(d["curve"]["control_points"]).shape[1:] == (3, 2)
    for k in (
        "path_length",
        "max_curvature",
        "min_clearance",
        "n_variables",
        "n_constraints",
        "execution_time",
        "max_deviation",
        "mean_deviation",
        "max_driven_curvature",
        "steering_saturation",
        "final_position_error",
        "final_heading_error",
        "min_footprint_clearance",
    ):
        assert k in d["metrics"], k
    for k in ("decompose", "route", "smooth", "total"):
        assert k in d["metrics"]["timings"]
    # result.json summarises the trajectory and the drive; their samples are in result.npz
    assert set(d["trajectory"]) >= {"duration", "samples", "peak_speed", "peak_accel"}
    assert set(d["tracking"]) >= {"execution_time", "samples", "reached_goal", "peak_steering"}
    assert d["trajectory"]["peak_speed"] <= 1.0 * (1 + 1e-4)  # TOPPRA solver tolerance
    arrays = read_arrays(tmp_path / "result.npz")
    assert {f"trajectory_{k}" for k in ("t", "x", "y", "yaw", "v", "kappa")} <= set(arrays)
    assert {f"tracking_{k}" for k in ("t", "x", "y", "yaw", "v", "steer")} <= set(arrays)
    assert len(arrays["trajectory_v"]) == d["trajectory"]["samples"]
    assert max(arrays["trajectory_v"]) <= 1.0 * (1 + 1e-4)


@pytest.mark.parametrize("name", ["sparse", "narrow_passage", "office"])
@pytest.mark.parametrize("method", ["pwl-nl", "pwb-nl"])
def test_nonlinear_baselines_verified(method, name):
    w = load_world(ROOT / "worlds" / f"{name}.yaml")
    res = solve(w, method=method, route="graph", track=False)
    _assert_verified(w, res)
    assert "nl_status" in res.metrics
