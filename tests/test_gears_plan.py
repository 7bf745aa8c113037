"""Gear planning: Reeds-Shepp/Dubins routes split at cusps and smoothed per gear segment.

Every guarantee is checked here with code that shares nothing with the library's
construction: shapely distances of dense samples (Bezier points evaluated below), leg
vectors from the control points, and headings from the world's poses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from hybridplan.curves import quad_bezier_max_curvature
from hybridplan.pipeline.gears import solve_gears
from hybridplan.routing.gears import plan_gear_route
from hybridplan.smoothing.anchor import anchor_regions, fit_anchor
from hybridplan.smoothing.gears import paper_objective, smooth_gears
from hybridplan.world.generators import random_heading_world
from hybridplan.world.model import world_from_dict

SEEDS = (2, 11, 33, 36)  # worlds whose routes have 2, 1, 3 and 2 cusps


# --------------------------------------------------------------------------- the checker


def _samples(P: np.ndarray, n: int = 200) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n + 1)[None, :, None]
    pts = (1 - t) ** 2 * P[:, None, 0] + 2 * (1 - t) * t * P[:, None, 1] + t**2 * P[:, None, 2]
    return pts.reshape(-1, 2)


def _clearance(world, pts: np.ndarray) -> float:
    outer = box(*world.bounds)
    p = shapely.points(pts)
    d = np.where(shapely.within(p, outer), shapely.distance(p, outer.exterior), -1.0)
    if world.obstacles:
        region = shapely.union_all([Polygon(o) for o in world.obstacles])
        d = np.minimum(
            d, np.where(shapely.intersects(p, region), -1.0, shapely.distance(p, region))
        )
    return float(d.min())


def _angle(u: np.ndarray) -> float:
    return math.atan2(u[1], u[0])


def _check_curve(world, curve) -> None:
    P, d = curve.control_points, curve.directions
    kmax = world.robot.kappa_max
    assert np.all(quad_bezier_max_curvature(P) <= kmax * (1 + 1e-9))
    assert np.allclose(P[:-1, 2], P[1:, 0], atol=1e-9, rtol=0)  # C0
    out, into = P[:-1, 2] - P[:-1, 1], P[1:, 1] - P[1:, 0]
    same = d[:-1] == d[1:]
    assert np.allclose(out[same], into[same], atol=1e-7, rtol=0)  # C1 inside a gear
    for k in np.flatnonzero(~same):  # cusps: anti-parallel legs
        cos = out[k] @ into[k] / (np.linalg.norm(out[k]) * np.linalg.norm(into[k]))
        assert cos < -1 + 1e-9
    assert np.allclose(P[0, 0], world.start.xy) and np.allclose(P[-1, 2], world.goal.xy)
    hs = _angle(d[0] * (P[0, 1] - P[0, 0]))
    hg = _angle(d[-1] * (P[-1, 2] - P[-1, 1]))
    assert abs(math.remainder(hs - world.start.yaw, 2 * math.pi)) < 1e-7
    assert abs(math.remainder(hg - world.goal.yaw, 2 * math.pi)) < 1e-7
    assert _clearance(world, _samples(P)) >= world.clearance - 1e-6


@pytest.fixture(scope="module")
def solved():
    out = {}
    for seed in SEEDS:
        world = world_from_dict(random_heading_world(seed))
        out[seed] = (world, solve_gears(world, time_limit=1.0, seed=0))
    return out


# --------------------------------------------------------------------------- tests


def test_generator_is_deterministic_and_in_range():
    for seed in range(6):
        a, b = random_heading_world(seed), random_heading_world(seed)
        assert a == b
        w = world_from_dict(a)
        side = w.bounds[2]
        assert 10.0 <= side <= 30.0 and w.bounds[:2] == (0.0, 0.0) and w.bounds[3] == side
        assert 3 <= len(a["obstacles"]) <= 25
        assert 0.1 <= w.safety_margin <= 0.3 and 0.0 <= w.robot.radius <= 0.3
        assert (w.start.x, w.start.y) == (1.0, 1.0)
        assert (w.goal.x, w.goal.y) == (side - 1.0, side - 1.0)
        assert -math.pi <= w.start.yaw < math.pi and -math.pi <= w.goal.yaw < math.pi
        assert _clearance(w, np.array([w.start.xy, w.goal.xy])) >= w.clearance


@pytest.mark.parametrize("seed", SEEDS)
def test_solved_paths_are_drivable(solved, seed):
    world, out = solved[seed]
    assert out.ok, out.message
    assert out.curve.n_cusps == out.route.n_cusps
    _check_curve(world, out.curve)
    # the smoothing only improves on its anchor
    for g in out.gears:
        assert g.objective <= g.anchor_objective + 1e-9


def test_route_splits_at_exact_cusps(solved):
    world, out = solved[33]
    route = out.route
    assert route.n_cusps >= 1
    segs = route.segments
    for a, b in zip(segs[:-1], segs[1:], strict=True):
        assert a.direction == -b.direction
        assert np.array_equal(a.states[-1], b.states[0])
    for seg in segs:  # every step moves along direction * heading
        X, yaw = seg.states[:, :2], seg.states[:-1, 2]
        along = np.einsum(
            "ij,ij->i", np.diff(X, axis=0), np.column_stack([np.cos(yaw), np.sin(yaw)])
        )
        assert np.all(seg.direction * along > -1e-9)
    assert np.allclose(route.states[0, :2], world.start.xy)
    assert np.allclose(route.states[-1, :2], world.goal.xy)
    # the dense route keeps the clearance (measured here, not trusted)
    assert _clearance(world, route.states[:, :2]) >= world.clearance - 1e-9


def test_dubins_route_is_forward_only():
    world = world_from_dict(
        {
            "bounds": [0, 0, 12, 10],
            "obstacles": [[[5, 0], [6, 0], [6, 6], [5, 6]]],
            "start": [2, 2, 3.0],  # facing the wall behind: a forward loop first
            "goal": [9, 2, -1.57],
            "robot": {"radius": 0.1},
            "safety_margin": 0.15,
        }
    )
    route = plan_gear_route(world, time_limit=1.0, seed=0, reverse=False)
    assert route.space == "dubins" and route.n_cusps == 0
    out = smooth_gears(world, route)
    assert out.ok, out.message
    assert np.all(out.curve.directions == 1)
    _check_curve(world, out.curve)


def test_anchor_on_an_arc_is_within_the_bound_and_inside_its_regions():
    rho, phi = 0.55, 2.5  # an arc of 2.5 rad, then a straight piece, driven in reverse
    s = np.linspace(0.0, rho * phi, 200)
    arc = np.column_stack([rho * np.sin(s / rho), rho * (1 - np.cos(s / rho)), s / rho])
    end = arc[-1]
    line = np.column_stack(
        [
            end[0] + np.linspace(0, 2, 100)[1:] * math.cos(end[2]),
            end[1] + np.linspace(0, 2, 100)[1:] * math.sin(end[2]),
            np.full(99, end[2]),
        ]
    )
    states = np.vstack([arc, line]) + np.array([5.0, 5.0, 0.0])
    states[:, 2] += math.pi  # heading opposite to the motion: reverse
    anchor = fit_anchor(states, -1, rho)
    P = anchor.control_points
    # a symmetric segment on the arc turning by theta peaks at 1 / (rho cos(theta / 2))
    assert quad_bezier_max_curvature(P).max() <= 1.0 / (rho * math.cos(0.35 / 2)) + 1e-6
    world = world_from_dict(
        {"bounds": [0, 0, 12, 12], "start": [5, 5], "goal": [8, 8], "safety_margin": 0.2}
    )
    corridor, runs = anchor_regions(world, P, world.clearance)
    assert runs.sum() == len(P)
    seg = np.repeat(np.arange(len(runs)), runs)
    for i, c in enumerate(seg):  # every control point of a segment in its region
        H, b = corridor.H[c], corridor.b_in[c]
        assert np.all(P[i] @ H.T <= b + 1e-9)
    assert paper_objective(P, 10.0) > 0


def test_an_unreachable_bound_is_an_outcome_not_an_exception(solved):
    world, out = solved[2]
    bad = smooth_gears(world, out.route, kappa_limit=0.05)
    assert not bad.ok and bad.reason == "curvature"
    assert "gear segment 0" in bad.message and "near (" in bad.message


def _route(pieces, rho: float, step: float = 0.02) -> np.ndarray:
    """Poses every ``step`` metres along arcs (+1 / -1, angle) and lines (0, length)."""
    x, y, yaw, out = 3.0, 3.0, 0.3, []
    total = sum(abs(v) * rho if c else v for c, v in pieces)
    marks = np.append(np.arange(0.0, total, step), total)
    done, k = 0.0, 0
    for c, v in pieces:
        length = abs(v) * rho if c else v
        while k < len(marks) and marks[k] <= done + length + 1e-12:
            u = marks[k] - done
            if c:
                yk = yaw + c * u / rho
                out.append(
                    (
                        x + rho / c * (np.sin(yk) - np.sin(yaw)),
                        y + rho / c * (np.cos(yaw) - np.cos(yk)),
                        yk,
                    )
                )
            else:
                out.append((x + u * np.cos(yaw), y + u * np.sin(yaw), yaw))
            k += 1
        if c:
            y1 = yaw + c * length / rho
            x, y = (
                x + rho / c * (np.sin(y1) - np.sin(yaw)),
                y + rho / c * (np.cos(yaw) - np.cos(y1)),
            )
            yaw = y1
        else:
            x, y = x + length * np.cos(yaw), y + length * np.sin(yaw)
        done += length
    return np.array(out)


def test_anchor_through_inflections_and_tiny_arcs_keeps_the_bound_and_the_route():
    rho = 0.55
    # a line, an inflection, a tiny arc between two lines (shorter than a sample step)
    pieces = [(0, 2.0), (1, 0.6), (-1, 0.25), (0, 1.0), (1, 0.02), (0, 1.5), (-1, 1.2)]
    states = _route(pieces, rho)
    P = fit_anchor(states, 1, rho).control_points
    assert quad_bezier_max_curvature(P).max() <= 1.0 / (rho * math.cos(0.35 / 2)) * 1.001
    route = shapely.LineString(states[:, :2])
    gap = shapely.distance(shapely.points(_samples(P)), route).max()
    assert gap <= 0.01  # within a centimetre of the route everywhere
    assert np.allclose(P[0, 0], states[0, :2]) and np.allclose(P[-1, 2], states[-1, :2])


@pytest.mark.parametrize("tiny", [1.6e-4, 6e-4])
def test_a_tiny_arc_before_a_line_leaves_no_kink(tiny):
    """A Reeds-Shepp route may begin with an arc of a fraction of a milliradian; its legs
    (rho tan(phi / 2), a tenth of a millimetre) next to a line's made a kink of hundreds of
    1/m. Such an arc is part of the line now: the bound holds, the end headings too."""
    rho = 1.2
    pieces = [(1, tiny), (0, 3.0), (-1, 0.8), (0, 0.5), (1, tiny), (0, 2.0)]
    states = _route(pieces, rho)
    A = fit_anchor(states, 1, rho)
    P = A.control_points
    assert quad_bezier_max_curvature(P).max() <= 1.0 / (rho * math.cos(0.35 / 2)) * 1.001
    t0 = P[0, 1] - P[0, 0]
    assert abs(math.remainder(math.atan2(t0[1], t0[0]) - states[0, 2], 2 * math.pi)) < 1e-9
    t1 = P[-1, 2] - P[-1, 1]
    assert abs(math.remainder(math.atan2(t1[1], t1[0]) - states[-1, 2], 2 * math.pi)) < 1e-9
    gap = shapely.distance(shapely.points(_samples(P)), shapely.LineString(states[:, :2])).max()
    assert gap <= 0.01
