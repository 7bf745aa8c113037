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


# --------------------------------------------------------------------------- shape and degree


def _signed_curvature(curve, per: int = 50) -> np.ndarray:
    """Curvature at ``per`` samples of each segment, signed as the steering sees it (times the
    gear), from the control points' own derivatives (any degree, Bernstein form here)."""
    P, n = curve.control_points, curve.control_points.shape[1] - 1
    t = np.linspace(0.0, 1.0, per)[:, None]
    out = []
    for seg, d in zip(P, curve.directions, strict=True):
        d1 = sum(
            math.comb(n - 1, k) * t**k * (1 - t) ** (n - 1 - k) * n * (seg[k + 1] - seg[k])
            for k in range(n)
        )
        dd = [seg[k + 2] - 2 * seg[k + 1] + seg[k] for k in range(n - 1)]
        d2 = sum(
            math.comb(n - 2, k) * t**k * (1 - t) ** (n - 2 - k) * n * (n - 1) * dd[k]
            for k in range(n - 1)
        )
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        out.append(d * cross / np.linalg.norm(d1, axis=1) ** 3)
    return np.array(out)


def _sign_changes_per_10m(curve, threshold: float = 0.05) -> float:
    k = _signed_curvature(curve).ravel()
    s = np.sign(k[np.abs(k) > threshold])
    return 10.0 * np.count_nonzero(s[1:] != s[:-1]) / curve.length


@pytest.mark.parametrize("seed", SEEDS)
def test_gear_paths_have_shape_driven_segments_and_few_sign_changes(solved, seed):
    """The coarse anchor: about one segment per metre, a fifth fewer or more than the fine
    anchor's (one per 0.35 rad of arc and per metre of line), and the smooth objective: no
    zig-zag of the curvature."""
    world, out = solved[seed]
    c = out.curve
    fine = sum(len(fit_anchor(g.states, g.direction, out.route.rho).control_points)
               for g in out.route.segments)  # fmt: skip
    assert len(c.control_points) <= min(0.8 * fine, 1.6 * c.length)
    assert _sign_changes_per_10m(c) <= 5.0
    for g, seg in zip(out.gears, out.route.segments, strict=True):
        assert g.n_segments >= 1 and g.arc_step > 0
        # the coarse anchor where it fits: more than the fine step's 0.35 rad
        assert g.arc_step > 0.35 or g.n_segments >= seg.length


def test_coarse_anchor_steps_keep_the_bound():
    """The coarse anchor's step: symmetric arc segments peak at 1 / (rho cos(step / 2)),
    inside the bound by the margin; the fine anchors follow."""
    from hybridplan.smoothing.gears import COARSE_MARGIN, anchor_steps

    kappa = 2.0
    for rho in (1.1 / kappa, 1.5 / kappa):
        groups = anchor_steps(rho, kappa, None)
        (step, line), *_ = groups[0]
        assert 0.35 < step <= 0.8 and line == 2.0
        assert 1.0 / (rho * math.cos(step / 2)) <= kappa * (1 - COARSE_MARGIN) + 1e-12
        assert groups[1][0][0] == 0.35
    # a turning radius with no room: the fine anchors only
    assert anchor_steps(1.0 / kappa, kappa, None)[0][0][0] == 0.35


def _casteljau_points(P: np.ndarray, n: int = 100) -> np.ndarray:
    out = []
    for t in np.linspace(0.0, 1.0, n + 1):
        Q = P.copy()
        while Q.shape[1] > 1:
            Q = (1 - t) * Q[:, :-1] + t * Q[:, 1:]
        out.append(Q[:, 0])
    return np.stack(out, axis=1).reshape(-1, 2)


@pytest.mark.parametrize("seed", SEEDS)
def test_degree_3_gear_segments_are_c2_safe_and_bounded(solved, seed):
    world, out2 = solved[seed]
    out = smooth_gears(world, out2.route, degree=3)
    assert out.ok, out.message
    c = out.curve
    assert c.degree == 3 and out.degree == 3 and not out.degree_fallback
    P, d = c.control_points, c.directions
    same = d[:-1] == d[1:]
    assert np.allclose(P[:-1, 3], P[1:, 0], atol=1e-9, rtol=0)  # C0
    out_leg, in_leg = P[:-1, 3] - P[:-1, 2], P[1:, 1] - P[1:, 0]
    assert np.allclose(out_leg[same], in_leg[same], atol=1e-7, rtol=0)  # C1 inside a gear
    dd_out = P[:-1, 3] - 2 * P[:-1, 2] + P[:-1, 1]
    dd_in = P[1:, 2] - 2 * P[1:, 1] + P[1:, 0]
    assert np.allclose(dd_out[same], dd_in[same], atol=1e-7, rtol=0)  # C2 inside a gear
    for k in np.flatnonzero(~same):  # cusps: anti-parallel legs
        cos = out_leg[k] @ in_leg[k] / (np.linalg.norm(out_leg[k]) * np.linalg.norm(in_leg[k]))
        assert cos < -1 + 1e-9
    # the curvature measured on the returned curve: continuous where the gear stays
    k = _signed_curvature(c)
    assert np.abs(k[1:, 0] - k[:-1, -1])[same].max(initial=0.0) <= 0.05
    assert np.abs(k).max() <= world.robot.kappa_max * (1 + 1e-6)
    assert c.curvature_bound <= world.robot.kappa_max * (1 + 1e-9)
    assert _clearance(world, _casteljau_points(P)) >= world.clearance - 1e-6
    assert np.allclose(P[0, 0], world.start.xy) and np.allclose(P[-1, 3], world.goal.xy)
    hs = _angle(d[0] * (P[0, 1] - P[0, 0]))
    hg = _angle(d[-1] * (P[-1, 3] - P[-1, 2]))
    assert abs(math.remainder(hs - world.start.yaw, 2 * math.pi)) < 1e-7
    assert abs(math.remainder(hg - world.goal.yaw, 2 * math.pi)) < 1e-7
    assert c.length <= 1.02 * out2.curve.length
    assert _sign_changes_per_10m(c) <= 5.0


def test_elevate_keeps_the_curve():
    from hybridplan.smoothing.gear_cubic import elevate

    rng = np.random.default_rng(3)
    P = rng.normal(size=(4, 3, 2))
    E = elevate(P, 3)
    assert E.shape == (4, 4, 2)
    assert np.allclose(_casteljau_points(E), _casteljau_points(P), atol=1e-12)
