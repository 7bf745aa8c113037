"""The route kind decided from the poses: a pose facing a wall goes to the gear route first."""

from __future__ import annotations

import math

import factory

import hybridplan as hp
from hybridplan.options import Options
from hybridplan.pipeline.decide import BOXED_IN, decide_route, free_arc_length


def _facing_wall(gap: float) -> hp.World:
    """A start 1 m from a wall it faces, ``gap`` [m] of free room beyond the clearance."""
    d = factory.base(
        name="facing_wall",
        obstacles=[factory.rect(1.0 + gap + 0.2, 0.0, 10.0, 4.5)],
        start=[1.0, 1.0, 0.0],
        goal=[1.0, 5.5, 0.0],
    )
    return factory.build(d)


def test_open_poses_decide_nothing():
    world = factory.build(factory.empty_box())
    dec = decide_route(world, Options())
    assert not dec.gears and dec.reason == ""
    rho = 1.0 / world.robot.kappa_max
    assert dec.free_arcs["start"] >= BOXED_IN * rho - 1e-9


def test_free_arc_length_is_the_distance_to_a_wall_ahead():
    """Straight towards a wall: the straight arc runs free up to the wall minus the clearance
    (to within a sample step), and no arc can be longer than the turning arcs' room."""
    world = _facing_wall(0.3)
    rho = 1.0 / world.robot.kappa_max
    free = free_arc_length(world, world.start, 1.0, 3.0 * rho)
    assert free < 3.0 * rho
    # the straight arc alone would stop 0.3 m ahead; turning arcs get farther, never past
    # the whole length asked for
    assert free >= 0.3 - 0.05 * rho


def test_boxed_in_pose_goes_to_the_gear_route_first():
    world = _facing_wall(0.1)
    dec = decide_route(world, Options())
    assert dec.gears and "start" in dec.reason
    res = hp.solve(world, track=False)
    assert res.attempts[0]["what"] == "gears first"
    if res.ok:
        assert res.metrics["max_curvature"] <= world.robot.kappa_max * (1 + 1e-6)


def test_no_decision_without_the_curvature_limit():
    world = _facing_wall(0.1)
    assert not decide_route(world, Options(curvature_limit=False)).gears
    assert not decide_route(world, Options(method="pwl")).gears
    assert math.isfinite(decide_route(world, Options()).seconds)


def test_ompl_detour_is_replaced_by_the_graph_route():
    """An OMPL route far longer than the graph route over the cells is a detour: the graph
    route's cells are kept, the comparison recorded in attempts and a warning given."""
    import numpy as np

    from hybridplan.pipeline.ledger import Ledger
    from hybridplan.pipeline.routes import DETOUR, _held_against_graph
    from hybridplan.pipeline.stages import RouteStage, graph_cells, prepare

    world = factory.build(factory.one_square())
    opts = Options(track=False)
    prep = prepare(world, opts)
    graph = graph_cells(world, prep)
    ref = float(np.linalg.norm(np.diff(graph.points, axis=0), axis=1).sum())
    # the same cells, but a route that wanders: 1.5 times as long
    wander = np.vstack([graph.points[:1], graph.points[:1] + [0.0, 0.25 * ref], graph.points[1:]])
    long_route = RouteStage("ompl", wander, graph.cells, 0.0, None)
    own = float(np.linalg.norm(np.diff(wander, axis=0), axis=1).sum())
    assert own > DETOUR * ref
    ledger = Ledger(world, opts)
    kept = _held_against_graph(ledger, world, prep, long_route)
    assert kept.source == "graph"
    assert ledger.attempts[-1].outcome == "kept graph" and ledger.warnings
    short = RouteStage("ompl", graph.points, graph.cells, 0.0, None)
    ledger = Ledger(world, opts)
    assert _held_against_graph(ledger, world, prep, short) is short
    assert ledger.attempts[-1].outcome == "kept ompl"


def test_a_late_verdict_is_a_timeout():
    """A result that is not ok, reached after the deadline ran out, says timeout (the stage
    named), never infeasible; a decomposition verdict stays; an ok stays ok."""
    from hybridplan.pipeline.ledger import Ledger
    from hybridplan.pipeline.solve import _late_verdict
    from hybridplan.result import Result

    world = _facing_wall(0.1)
    ledger = Ledger(world, Options(deadline=1.0))
    ledger.t0 -= 2.0  # the deadline ran out a second ago
    smooth = {"stage": "smooth", "what": "x", "outcome": "unbounded", "reason": "", "seconds": 0}
    late = _late_verdict(ledger, Result("infeasible", "curvature: ...", "pwb", attempts=[smooth]))
    assert late.status == "timeout" and "smooth stage" in late.message
    assert late.metrics["timeout_stage"] == "smooth"
    cut = {"stage": "decompose", "what": "decompose", "outcome": "infeasible", "reason": ""}
    exact = _late_verdict(ledger, Result("infeasible", "gap", "pwb", attempts=[cut]))
    assert exact.status == "infeasible"
    assert _late_verdict(ledger, Result("ok", "", "pwb")).status == "ok"
    fresh = Ledger(world, Options(deadline=30.0))
    assert _late_verdict(fresh, Result("infeasible", "x", "pwb", attempts=[smooth])).status == (
        "infeasible"
    )


def _corridor(width: float, yaw: float) -> hp.World:
    """A corridor along x of ``width`` [m] between two walls, the start at x = 2 with heading
    ``yaw`` [rad], the goal at its far end facing along it."""
    lo, hi = 3.0 - width / 2, 3.0 + width / 2
    d = factory.base(
        name="corridor",
        obstacles=[factory.rect(0.0, 0.0, 10.0, lo), factory.rect(0.0, hi, 10.0, 6.0)],
        start=[2.0, 3.0, yaw],
        goal=[9.0, 3.0, 0.0],
        safety_margin=0.05,
    )
    return factory.build(d)


def test_a_pose_facing_along_its_route_connects_forward():
    import numpy as np

    from hybridplan.pipeline.decide import route_connections

    world = _corridor(1.2, 0.0)
    dec = route_connections(world, np.array([[2.0, 3.0], [9.0, 3.0]]), Options())
    assert not dec.gears and dec.reason == ""
    assert set(dec.free_arcs) == {"start", "goal"}
    assert all(math.isfinite(v) for v in dec.free_arcs.values())


def test_a_pose_facing_away_from_its_route_in_a_narrow_corridor_needs_gears():
    """Facing back down a corridor narrower than a turn: no forward curve of 1.25 turning
    radii joins the route ahead, so the gear route is planned first (and it drives)."""
    import numpy as np

    from hybridplan.pipeline.decide import CONNECT_RADIUS, route_connections

    world = _corridor(1.2, math.pi)
    rho = CONNECT_RADIUS / world.robot.kappa_max
    assert 2.0 * rho > 1.2  # no U-turn fits
    dec = route_connections(world, np.array([[2.0, 3.0], [9.0, 3.0]]), Options())
    assert dec.gears and "start has no forward connection" in dec.reason
    assert dec.free_arcs["start"] == math.inf and math.isfinite(dec.free_arcs["goal"])
    assert not decide_route(world, Options()).gears  # its arcs alone run free: 2 m behind it
    res = hp.solve(world, track=False)
    assert res.ok, res.message
    assert [a["what"] for a in res.attempts if a["stage"] == "decide"] == ["gears first"]
    assert res.metrics["n_cusps"] >= 1
    assert not route_connections(
        world, np.array([[2.0, 3.0], [9.0, 3.0]]), Options(method="pwl")
    ).gears
