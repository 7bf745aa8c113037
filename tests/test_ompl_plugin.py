"""hybridplan inside an OMPL program: the environment's SpaceInformation, HybridPlanner in
SimpleSetup (solve, clear, solve again, an expiring termination condition), post-smoothing of
seeded OMPL plans checked by the independent oracle, the docs page and the benchmark log."""

from __future__ import annotations

import math
import re
import sqlite3
import subprocess
import sys
import time

import factory
import numpy as np
import oracle
import pytest
import yaml

from hybridplan.errors import RoutingError
from hybridplan.options import OptionsError
from hybridplan.routing.ompl_route import _step_length
from hybridplan.world.generators import random_world

ob = pytest.importorskip("ompl.base")
og = pytest.importorskip("ompl.geometric")
ou = pytest.importorskip("ompl.util")

from hybridplan.ompl import Environment, HybridPlanner, smooth_path, smooth_solution  # noqa: E402

ROOT = factory.ROOT


@pytest.fixture(autouse=True)
def _quiet():
    ou.setLogLevel(ou.LogLevel.LOG_WARN)


def _described(name: str) -> dict:
    """A world description: a bundled world's YAML, or a random world of the generators."""
    if name.startswith("random"):
        return random_world(int(name[6:]), n_obstacles=8)
    return yaml.safe_load((factory.WORLDS_DIR / f"{name}.yaml").read_text())


def _setup(env: Environment, start, goal) -> og.SimpleSetup:
    ss = og.SimpleSetup(env.si)
    ss.setStartAndGoalStates(env.state(*start), env.state(*goal))
    return ss


def _poses(world) -> tuple[tuple, tuple]:
    s, g = world.start, world.goal
    return (s.x, s.y, s.yaw or 0.0), (g.x, g.y, g.yaw or 0.0)


def _assert_safe_between(desc: dict, res, start, goal):
    """The oracle on ``res``'s curve, with the plan's poses (and yaws) as start and goal."""
    desc = {**desc, "start": list(start), "goal": list(goal)}
    kappa = res.options.get("curvature_limit") and factory.build(desc).robot.kappa_max
    oracle.assert_safe(desc, res.curve, kappa_max=kappa or None)


def test_environment_without_poses_checks_the_footprint_at_the_margin():
    desc = _described("parking")
    desc.pop("start"), desc.pop("goal")
    env = Environment(desc, space="reedsshepp")
    world = env.world
    si = env.si
    assert env.si is si  # built once
    rng = np.random.default_rng(3)
    xmin, ymin, xmax, ymax = world.bounds
    for x, y, yaw in zip(
        rng.uniform(xmin, xmax, 200),
        rng.uniform(ymin, ymax, 200),
        rng.uniform(-math.pi, math.pi, 200),
        strict=True,
    ):
        assert si.isValid(env.state(x, y, yaw)) == env.checker.is_valid(x, y, yaw)
    extent = si.getStateSpace().getMaximumExtent()
    expected = min(0.01, _step_length(world, "reedsshepp") / extent)
    assert si.getStateValidityCheckingResolution() == pytest.approx(expected)
    assert env.checks >= 200


@pytest.mark.parametrize("name", ["office", "narrow_passage", "random4"])
def test_seeded_plans_post_smoothed_are_safe(name):
    """RRTConnect plans of three seeds, post-smoothed in place: ok and safe by the oracle (end
    poses with the plan's yaws), or refused with a reason."""
    desc = _described(name)
    env = Environment(desc, track=False)
    start, goal = _poses(env.world)
    for seed in (1, 2, 3):
        ou.RNG.setSeed(seed)
        ss = _setup(env, start, goal)
        ss.setPlanner(og.RRTConnect(env.si))
        assert ss.solve(2.0) and ss.haveExactSolutionPath()
        res = smooth_solution(ss, env)
        if not res.ok:
            assert res.message, res.status
            continue
        _assert_safe_between(desc, res, start, goal)
        states = np.array(
            [(s.getX(), s.getY(), s.getYaw()) for s in ss.getSolutionPath().getStates()]
        )
        np.testing.assert_allclose(states[0], start, atol=1e-6)
        np.testing.assert_allclose(states[-1, :2], goal[:2], atol=1e-6)


def test_smooth_path_keeps_the_plan_poses_and_falls_back_at_a_pose():
    """A plan leaving the start against its heading: its cells admit no curvature-bounded
    path near the start, so the same poses are planned for (the gear route), with a warning."""
    desc = _described("sparse")
    env = Environment(desc, track=False)
    w = env.world
    d = math.atan2(w.goal.y - w.start.y, w.goal.x - w.start.x)
    way = np.column_stack([np.linspace(w.start.xy, w.goal.xy, 20), np.full(20, d)])
    way[0, 2] = d + math.pi - 0.2
    res = smooth_path(env, way)
    assert res.ok, res.message
    assert any(m.startswith("plan fallback") for m in res.warnings)
    _assert_safe_between(desc, res, way[0], way[-1])


def test_simple_setup_solves_clears_and_solves_again():
    env = Environment("worlds/sparse.yaml", track=False)
    start, goal = _poses(env.world)
    ss = _setup(env, start, goal)
    planner = HybridPlanner(env.si, env)
    ss.setPlanner(planner)
    for _ in range(2):
        assert ss.solve(5.0) and ss.haveExactSolutionPath()
        assert planner.result.ok and planner.route is not None
        path = ss.getSolutionPath()
        poses = np.array([(s.getX(), s.getY(), s.getYaw()) for s in path.getStates()])
        np.testing.assert_allclose(poses[0], start, atol=1e-6)
        np.testing.assert_allclose(poses[-1], goal, atol=1e-6)
        assert env.checker.clearances(poses).min() >= env.world.safety_margin - 1e-6
        assert set(planner.timings) >= {"inner", "smooth"}
        ss.clear()
        assert planner.result is None and not ss.haveSolutionPath()


def test_expired_termination_condition_returns_promptly():
    env = Environment("worlds/office.yaml", track=False)
    ss = _setup(env, *_poses(env.world))
    planner = HybridPlanner(env.si, env)
    ss.setPlanner(planner)
    t = time.perf_counter()
    status = ss.solve(1e-6)
    assert time.perf_counter() - t < 0.5
    assert status.getStatus() in (
        ob.PlannerStatus.TIMEOUT,
        ob.PlannerStatus.APPROXIMATE_SOLUTION,
    )
    assert not ss.haveExactSolutionPath() and planner.result is None


def test_reeds_shepp_planner_with_another_inner_planner():
    desc = _described("parking")
    env = Environment(desc, space="reedsshepp", track=False)
    start, goal = _poses(env.world)
    ss = _setup(env, start, goal)
    planner = HybridPlanner(env.si, env, inner="rrtconnect")
    planner.setInner(lambda si: og.RRTConnect(si))
    planner.setLambda(5.0)
    ss.setPlanner(planner)
    assert ss.solve(5.0) and ss.haveExactSolutionPath(), planner.result
    assert planner.getLambda() == 5.0 and planner.result.options["lambda"] == 5.0
    _assert_safe_between(desc, planner.result, start, goal)


def test_parameters_are_validated():
    env = Environment("worlds/sparse.yaml")
    planner = HybridPlanner(env.si, env)
    with pytest.raises(RoutingError, match="valid: .*RRTConnect"):
        planner.setInner("NoSuchPlanner")
    with pytest.raises(OptionsError, match="lambda"):
        planner.setLambda(-1.0)
    planner.setTrack(False)
    planner.setMethod("pwl")
    assert (planner.getTrack(), planner.getMethod(), planner.getInner()) == (
        False,
        "pwl",
        "RRTConnect",
    )


def test_no_nanobind_leaks_at_exit():
    code = (
        "from ompl import geometric as og\n"
        "from hybridplan.ompl import Environment, HybridPlanner\n"
        "env = Environment('worlds/sparse.yaml', track=False)\n"
        "w = env.world\n"
        "ss = og.SimpleSetup(env.si)\n"
        "ss.setStartAndGoalStates(env.state(w.start.x, w.start.y, w.start.yaw),"
        " env.state(w.goal.x, w.goal.y, 0.0))\n"
        "planner = HybridPlanner(env.si, env)\n"
        "ss.setPlanner(planner)\n"
        "print(ss.solve(2.0).asString())\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stderr
    assert "Exact solution" in p.stdout
    assert "leaked" not in p.stderr + p.stdout


def test_docs_page_runs(monkeypatch, capsys):
    text = (ROOT / "docs" / "ompl.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 4
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"docs/ompl.md python block {i + 1}", "exec"), namespace)
    assert "ok" in capsys.readouterr().out


def test_benchmark_log_is_read_by_ompl_statistics(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "bench" / "ompl_log.py"),
            *("--out", tmp_path, "--ompl-worlds", "sparse", "--ompl-random", "0"),
            *("--ompl-runs", "1", "--ompl-time", "0.1", "--ompl-planners", "hybrid,rrtconnect"),
        ],
        capture_output=True,
        text=True,
        timeout=240,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "peak curvature" in p.stdout
    log = tmp_path / "sparse.log"
    db = tmp_path / "bench.db"
    stats = subprocess.run(
        [sys.executable, "-m", "ompl.ompl_benchmark_statistics", str(log), "-d", str(db)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert stats.returncode == 0, stats.stdout + stats.stderr
    con = sqlite3.connect(db)
    names = [r[0] for r in con.execute("SELECT name FROM plannerConfigs")]
    assert any("Hybrid" in n for n in names) and any("RRTConnect" in n for n in names)
    cols = [r[1] for r in con.execute("PRAGMA table_info(runs)")]
    assert {"time", "solved", "peak_curvature", "min_clearance", "cusps", "verified"} <= set(cols)
    solved = con.execute("SELECT solved FROM runs").fetchall()
    assert len(solved) == 2
