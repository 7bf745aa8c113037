"""The second OMPL attempt guided by the cells (issue 16): OMPL's PRM sampling the graph
route's corridor. Its routes are checked here with shapely on the obstacles as written (no code
shared with the library); the pipeline hook is exercised with the first OMPL attempt made to
fail, so that nothing here depends on how fast the machine is.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from oracle import assert_safe
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

import hybridplan as hp
from hybridplan.errors import RoutingError
from hybridplan.options import Options
from hybridplan.pipeline.stages import graph_cells, prepare
from hybridplan.routing.guided import plan_guided_route
from hybridplan.world.generators import slalom_world


def _union(data: dict):
    return unary_union([Polygon(o) for o in data["obstacles"]])


def _corridor(world):
    prep = prepare(world, Options(route="graph"))
    return [prep.dec.cells[c].vertices for c in graph_cells(world, prep).cells]


def _segments_clearance(data: dict, pts: np.ndarray) -> float:
    """Smallest distance [m] of the route's straight pieces to the obstacles and the bounds."""
    lines = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
    d_obs = shapely.distance(lines, _union(data))
    outer = box(*data["bounds"]).exterior
    d_bnd = shapely.distance(lines, outer)
    inside = shapely.contains_xy(box(*data["bounds"]), pts[:, 0], pts[:, 1])
    assert inside.all()
    return float(min(d_obs.min(), d_bnd.min()))


def test_a_guided_route_through_a_40_gate_slalom_keeps_the_margin():
    data = slalom_world(40)
    world = hp.world_from_dict(data)
    r = plan_guided_route(world, _corridor(world), time_limit=20.0)
    assert r.planner == "prm-corridor" and r.space == "se2"
    assert np.allclose(r.points[0], data["start"][:2]) and np.allclose(
        r.points[-1], data["goal"][:2]
    )
    # every straight piece keeps the clearance (a disc robot: checked continuously)
    assert _segments_clearance(data, r.points) >= data["safety_margin"] - 1e-9
    # it passes every gate: the route reaches the goal's end of the slalom
    assert r.points[:, 0].max() >= data["goal"][0] - 1e-9
    assert r.length > 3.0 * 40


def test_the_guided_route_is_reproducible_and_depends_on_the_seed():
    world = hp.world_from_dict(slalom_world(12))
    cells = _corridor(world)
    a = plan_guided_route(world, cells, time_limit=20.0, seed=3)
    b = plan_guided_route(world, cells, time_limit=20.0, seed=3)
    c = plan_guided_route(world, cells, time_limit=20.0, seed=4)
    assert np.array_equal(a.states, b.states)
    assert a.checks == b.checks
    assert not np.array_equal(a.states, c.states)


def test_a_footprint_robot_guided_route_has_valid_poses():
    data = slalom_world(10)
    data["robot"] = {"footprint": [[-0.15, -0.2], [0.55, -0.2], [0.55, 0.2], [-0.15, 0.2]]}
    world = hp.world_from_dict(data)
    r = plan_guided_route(world, _corridor(world), time_limit=20.0)
    region = _union(data)
    fp = np.asarray(data["robot"]["footprint"], dtype=float)
    for x, y, yaw in r.states[1:-1]:  # the planner's own states (the ends are the poses)
        c, s = math.cos(yaw), math.sin(yaw)
        body = Polygon(fp @ np.array([[c, s], [-s, c]]) + [x, y])
        assert body.distance(region) >= data["safety_margin"] - 1e-6
        assert box(*data["bounds"]).buffer(-data["safety_margin"] + 1e-6).contains(body)


def test_the_dubins_space_and_an_empty_corridor_are_refused():
    world = hp.world_from_dict(slalom_world(3))
    with pytest.raises(RoutingError, match="symmetric"):
        plan_guided_route(world, _corridor(world), space="dubins")
    with pytest.raises(RoutingError, match="at least one cell"):
        plan_guided_route(world, [])


def test_a_guided_attempt_that_runs_out_of_time_says_so():
    world = hp.world_from_dict(slalom_world(60))
    with pytest.raises(RoutingError, match="found no route in 0.001 s"):
        plan_guided_route(world, _corridor(world), time_limit=1e-3)


def _plain_fails(monkeypatch):
    from hybridplan.routing import ompl_route

    def no_route(world, **kw):
        raise RoutingError(f"OMPL RRTConnect found no route in {kw['time_limit']:g} s (test)")

    monkeypatch.setattr(ompl_route, "plan_route", no_route)


def test_solve_uses_the_guided_route_when_the_first_ompl_attempt_finds_none(monkeypatch):
    _plain_fails(monkeypatch)
    data = slalom_world(12)
    res = hp.solve(hp.world_from_dict(data), time_limit=10.0, track=False)
    assert res.status == "ok", res.message
    routes = [(a["what"], a["outcome"]) for a in res.attempts if a["stage"] == "route"]
    assert routes == [("ompl", "no_route"), ("ompl-guided", "ok")]
    # the first attempt had half the limit: RRTConnect returns at its first solution
    assert "found no route in 5 s" in res.attempts[0]["reason"]
    assert res.metrics["route_guided"] == res.warnings[-1]
    assert "route_fallback" not in res.metrics
    assert res.metrics["route_length"] > 3.0 * 12
    assert_safe(data, res.curve)
    assert _segments_clearance(data, np.asarray(res.route)) >= data["safety_margin"] - 1e-9


def test_the_graph_route_is_the_last_resort_after_both_ompl_attempts(monkeypatch):
    _plain_fails(monkeypatch)
    from hybridplan.routing import guided

    def also_none(world, corridor, **kw):
        raise RoutingError("OMPL PRM sampling the corridor found no route (test)")

    monkeypatch.setattr(guided, "plan_guided_route", also_none)
    res = hp.solve(hp.world_from_dict(slalom_world(4)), track=False)
    assert res.status == "ok", res.message
    routes = [(a["what"], a["outcome"]) for a in res.attempts if a["stage"] == "route"]
    assert routes == [("ompl", "no_route"), ("ompl-guided", "no_route"), ("graph", "ok")]
    assert "route_guided" not in res.metrics
    assert "corridor found no route" in res.metrics["route_fallback"]


def test_an_optimising_planner_keeps_its_whole_time_limit(monkeypatch):
    _plain_fails(monkeypatch)
    res = hp.solve(
        hp.world_from_dict(slalom_world(4)), planner="rrtstar", time_limit=2.0, track=False
    )
    assert "found no route in 2 s" in res.attempts[0]["reason"]


def test_a_guided_route_between_lead_points_starts_and_ends_at_the_poses():
    data = slalom_world(6)
    world = hp.world_from_dict(data)
    a, b = np.array([1.3, 1.0]), np.array([data["goal"][0] - 0.3, data["goal"][1]])
    r = plan_guided_route(world, _corridor(world), time_limit=20.0, leads=(a, b))
    assert np.allclose(r.points[0], data["start"][:2]) and np.allclose(r.points[1], a)
    assert np.allclose(r.points[-1], data["goal"][:2]) and np.allclose(r.points[-2], b)
    assert _segments_clearance(data, r.points) >= data["safety_margin"] - 1e-9
    # lead points too close to a wall: planned between the poses themselves
    r = plan_guided_route(world, _corridor(world), time_limit=20.0, leads=(a, [b[0], 0.05]))
    assert not np.allclose(r.points[1], a)  # not through the lead points
    assert np.allclose(r.points[-1], data["goal"][:2])


def test_a_reeds_shepp_guided_route_has_valid_states():
    data = slalom_world(5)
    world = hp.world_from_dict(data)
    r = plan_guided_route(world, _corridor(world), time_limit=20.0, space="reedsshepp")
    assert r.space == "reedsshepp" and len(r.states) > 10  # the curves, sampled
    d = shapely.distance(shapely.points(r.points), _union(data))
    assert d.min() >= data["safety_margin"] - 1e-9


@pytest.mark.parametrize("timed_out", [True, False])
def test_the_poses_get_a_second_ompl_attempt_only_when_the_lead_poses_could_not_start(
    monkeypatch, timed_out
):
    from hybridplan.routing import ompl_route

    calls = []

    def fails(world, **kw):
        calls.append((world.start.x, world.start.y))
        if timed_out:
            raise ompl_route.NoRouteInTime(f"found no route in {kw['time_limit']:g} s (test)")
        raise RoutingError("the start pose is too close to an obstacle (test)")

    monkeypatch.setattr(ompl_route, "plan_route", fails)
    world = hp.world_from_dict(slalom_world(4))
    res = hp.solve(world, track=False)
    assert res.ok, res.message
    # out of time between the lead poses: no second full time limit between the poses
    assert len(calls) == (1 if timed_out else 2)
    assert calls[0] != (world.start.x, world.start.y)  # the first one starts at the lead point
    if not timed_out:
        assert calls[1] == (world.start.x, world.start.y)


def test_a_map_world_plans_its_route_in_the_graph_routes_cells_first():
    """On a map world the guided route is the first route (no attempt across the whole map
    before it), recorded with its reason; its path is safe by the tests' own check."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    path = root / "worlds" / "warehouse_map.yaml"
    world = hp.load_world(path)
    assert world.grid is not None
    res = hp.solve(world, track=False)
    assert res.ok, res.message
    routes = [(a["what"], a["outcome"]) for a in res.attempts if a["stage"] == "route"]
    assert routes[0] == ("ompl-guided", "ok")
    assert "a map world" in res.attempts[0]["reason"] and "map world" in res.metrics["route_guided"]
    assert_safe(world, res.curve)
    # a polygon world keeps RRTConnect across its free space first
    plain = hp.solve(hp.load_world(root / "worlds" / "sparse.yaml"), track=False)
    assert plain.attempts[0]["what"] == "ompl"


def test_a_map_worlds_gear_route_is_planned_in_the_graph_routes_cells():
    """A start facing away from its route on a map: the gear route comes from OMPL's PRM in the
    Reeds-Shepp space sampling the graph route's cells and their neighbours (RRTConnect across
    the map finds none in its time on larger maps), and drives: safe by the tests' own check,
    within the curvature limit, with cusps."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    world = hp.load_world(root / "worlds" / "warehouse_map.yaml")
    planner = hp.Planner(world, track=False)
    start = (world.start.x, world.start.y, math.pi)
    res = planner.plan(start, None)
    assert res.ok, res.message
    assert res.metrics["gear_route_planner"] == "prm-corridor"
    assert 1 <= res.metrics["n_cusps"] <= 4
    from oracle import describe

    desc = dict(describe(root / "worlds" / "warehouse_map.yaml"), start=list(start))
    assert_safe(desc, res.curve, kappa_max=world.robot.kappa_max)
    # a polygon world plans its gear route with RRTConnect
    from hybridplan.routing.gears import plan_gear_route

    assert plan_gear_route(hp.load_world(root / "worlds" / "parking.yaml")).planner == "rrtconnect"
