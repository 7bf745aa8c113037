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
