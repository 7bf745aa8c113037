"""Curvature-continuous PWB paths: Bezier curves of any degree, the cubic C2 QP, its
curvature bound, the option and the fallback to quadratic segments."""

from __future__ import annotations

import factory
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracle import assert_safe

import hybridplan as hp
from hybridplan.curves import (
    BezierCurve,
    bezier_curvature_bound,
    quad_bezier_length,
    quad_bezier_max_curvature,
)
from hybridplan.options import Options, OptionsError
from hybridplan.smoothing.cubic import extraction


def _elevate(P: np.ndarray) -> np.ndarray:
    """The same quadratic segments written as cubic ones."""
    return np.stack([P[:, 0], (P[:, 0] + 2 * P[:, 1]) / 3, (2 * P[:, 1] + P[:, 2]) / 3, P[:, 2]], 1)


points = st.lists(st.floats(-5, 5), min_size=12, max_size=12).map(
    lambda v: np.array(v).reshape(2, 3, 2)
)


@settings(max_examples=40, deadline=None)
@given(points)
def test_cubic_evaluation_matches_the_quadratic_it_elevates(P):
    quad, cub = BezierCurve(P), BezierCurve(_elevate(P))
    assert cub.degree == 3 and quad.degree == 2
    s = np.linspace(0.0, 2.0, 41)
    scale = 1.0 + np.abs(P).max()
    for order in (0, 1, 2):
        assert np.allclose(cub(s, order), quad(s, order), atol=1e-9 * scale**2)
    # (a cusp inside a segment, where the speed has a kink, costs the plain rule accuracy)
    assert cub.length == pytest.approx(quad.length, rel=1e-4, abs=1e-9)
    assert np.allclose(quad_bezier_length(P), cub.segment_lengths, rtol=1e-4, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(points)
def test_curvature_bound_is_above_and_close_to_the_peak(P):
    k = quad_bezier_max_curvature(P)
    b = bezier_curvature_bound(_elevate(P), 256)
    # (below 1e-100 1/m the products are subnormal numbers, without relative precision)
    finite = np.isfinite(k) & (k < 1e6) & (k > 1e-100)
    assert np.all(b[finite] >= k[finite] * (1 - 1e-9))
    # close to the peak where the speed keeps away from zero: a leg far below a micrometre
    # (hypothesis draws legs of 1e-45 m) lets the speed vanish to rounding, and the bound is
    # then infinite, as documented
    legs = np.linalg.norm(np.diff(P, axis=1), axis=2).min(axis=1)
    # nor where the segment folds back on itself (a cusp inside it: the hodograph
    # (1 - t) a + t b passes near zero although both legs are long)
    a, d = P[:, 1] - P[:, 0], P[:, 2] - 2 * P[:, 1] + P[:, 0]
    t = np.clip(
        -np.einsum("ij,ij->i", a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1
    )
    speed = np.linalg.norm(a + t[:, None] * d, axis=1)
    tight = finite & (k > 1e-6) & (k < 1e2) & (legs > 1e-6) & (speed > 1e-6)
    assert np.all(b[tight] <= k[tight] * 1.05 + 1e-9)


def _forward_segments(v) -> np.ndarray:
    """Two cubic segments whose legs all point forward (x at least 0.1 m): the speed keeps
    away from zero, as on the curvature restriction's iterates."""
    a = np.array(v).reshape(2, 4, 2)
    P = np.empty_like(a)
    P[:, 0] = a[:, 0]
    legs = np.stack([0.1 + np.abs(a[:, 1:, 0]), a[:, 1:, 1]], axis=-1)
    P[:, 1:] = a[:, :1] + np.cumsum(legs, axis=1)
    return P


cubic_points = st.lists(st.floats(-5, 5), min_size=16, max_size=16).map(_forward_segments)


@settings(max_examples=60, deadline=None)
@given(cubic_points, st.sampled_from([0.5, 0.999, 1.0, 1.001, 2.0]))
def test_coarse_curvature_bound_decides_as_the_fine_one(P, factor):
    """The bound on 16 parts of a segment is at least the bound on 256 (each of those parts
    lies in one of the 16), so :func:`curvature_bound_ok`, which asks the 16 parts before the
    256, answers as it does with the 256 parts alone, at limits around both bounds."""
    from hybridplan.smoothing import cubic

    fine, coarse = bezier_curvature_bound(P, 256), bezier_curvature_bound(P, cubic._COARSE_PARTS)
    # (both computed to about 1e-10 relative: within the decision's tolerance of 1e-9)
    assert np.all(np.isfinite(fine)) and np.all(coarse >= fine * (1 - 1e-9))
    curve = BezierCurve(P)
    for ref in (fine.max(), coarse.max()):
        if ref > 0:
            kappa = ref * factor
            answer = cubic.curvature_bound_ok(curve, kappa)
            coarse_parts, cubic._COARSE_PARTS = cubic._COARSE_PARTS, 256  # the 256 parts only
            try:
                assert answer == cubic.curvature_bound_ok(curve, kappa)
            finally:
                cubic._COARSE_PARTS = coarse_parts


def _narrow_passage_cubic(kept: dict | None = None, screen: float | None = None):
    """narrow_passage's plain cubic problem (first counts, ``kept``) and, from its optimum,
    the first curvature program with ``screen``: ``(plain, program, args)``."""
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.cubic import build_cubic, solve_cubic
    from hybridplan.smoothing.cubic_curvature import cubic_chord_terms
    from hybridplan.smoothing.smoother import pwb_corridor

    w = hp.load_world(factory.bundled("narrow_passage")[0])
    dec = decompose(w, "merged", w.clearance)
    cells, _ = graph_route(
        dec, w.start.xy, w.goal.xy, dec.locate(w.start.xy), dec.locate(w.goal.xy)
    )
    used, tries, _ = pwb_corridor(w, make_corridor(dec, cells))
    args = (used, w.start.xy, w.goal.xy, 0.1, tries[0], w.start.yaw, w.goal.yaw)
    plain = build_cubic(*args, heading_min=0.5, kept=kept)
    _, curve = solve_cubic(plain)
    D, ell0 = cubic_chord_terms(curve.control_points, w.robot.kappa_max)
    cv = {"dir": D, "ell0": ell0, "kappa": w.robot.kappa_max, "penalty": 1e3}
    kw = dict(heading_min=0.3, curvature=cv, guess_points=curve.control_points, screen=screen)
    return plain, build_cubic(*args, kept=kept, **kw), (args, kw)


def test_kept_parts_give_the_same_programs_as_fresh_builds():
    """A curvature program built after the plain problem of the same corridor, from the parts
    that build kept, is the program a fresh build assembles, array for array."""
    from hybridplan.smoothing.cubic import build_cubic

    _, a, (args, kw) = _narrow_passage_cubic(kept={})
    b = build_cubic(*args, **kw)
    for name in ("P", "C", "K"):
        assert (getattr(a.qp, name) != getattr(b.qp, name)).nnz == 0
    for name in ("q", "l", "u", "k"):
        assert np.array_equal(getattr(a.qp, name), getattr(b.qp, name))
    assert np.array_equal(a.T, b.T) and np.array_equal(a.guess, b.guess)


def test_screened_cubic_curvature_program_is_the_full_optimum():
    """The curvature program solved on the rows near its start point (the restriction's
    screen) and without Clarabel's iterative refinement, as the restriction solves it, has
    the optimum of the whole program solved with it: its objective, every row within
    tolerance."""
    from hybridplan.smoothing.cubic import solve_cubic
    from hybridplan.smoothing.cubic_curvature import SCREEN
    from hybridplan.smoothing.qp import solve_qp

    _, prob, _ = _narrow_passage_cubic(screen=SCREEN)
    sol, curve = solve_cubic(prob, backend="clarabel", refine=False)
    full = solve_qp(prob.qp, backend="clarabel")  # every row from the start, refined
    assert sol.found and full.found and sol.solver == "clarabel-screened"
    assert sol.info["working_rows"] < 0.6 * prob.qp.n_in
    f, f_ref = prob.qp.objective(sol.x), prob.qp.objective(full.x)
    assert abs(f - f_ref) <= 1e-7 * max(1.0, abs(f_ref))
    assert max(prob.qp.residuals(sol.x)) <= 1e-7


def test_chain_from_the_quadratic_path_ends_at_its_first_exact_iterate(monkeypatch):
    """office's chain from the bounded quadratic path: its first program's optimum has no
    slack, so the sequence ends there (one program; the chain's own restriction goes on to
    a second); the chain is C2 and within the bound."""
    from hybridplan.smoothing import cubic_curvature

    seen = []
    real = cubic_curvature.limit_curvature_cubic

    def spy(*a, **k):
        out = real(*a, **k)
        again = real(*a, **{**k, "stop_exact": False})
        seen.append((k.get("stop_exact", False), out, again))
        return out

    monkeypatch.setattr(cubic_curvature, "limit_curvature_cubic", spy)
    w = hp.load_world(factory.bundled("office")[0])
    res = hp.solve(w, route="graph", track=False, degree=3)
    assert res.metrics.get("degree_from") == "quadratic" and res.curve.degree == 3
    [(exact, out, again)] = [s for s in seen if s[0]]
    assert out.iterations == 1 and again.iterations >= 2
    assert out.curve.curvature_bound <= w.robot.kappa_max * (1 + 1e-9)
    assert np.array_equal(res.curve.control_points, out.curve.control_points)
    assert res.curve.c2_residual() < 1e-9


@settings(max_examples=30, deadline=None)
@given(points)
def test_halved_segments_are_the_same_curve(P):
    from hybridplan.smoothing.gear_cubic import elevate, halve

    for Q in (P, elevate(P, 3)):
        H = halve(Q)
        assert H.shape == (2 * len(Q), *Q.shape[1:])
        scale = 1.0 + np.abs(Q).max()
        s = np.linspace(0.0, len(Q), 17)
        assert np.allclose(BezierCurve(H)(2 * s), BezierCurve(Q)(s), atol=1e-12 * scale)


def test_a_long_chain_from_the_quadratic_path_is_made_again_halved(monkeypatch):
    """random2's chain from the bounded quadratic path with its counts is more than 2 %
    longer than it (its sequence ends at that first admissible iterate); with every segment
    halved it is shorter: that one is returned, C2 and within the bound (the tests' own check
    too)."""
    from hybridplan.smoothing import cubic_curvature
    from hybridplan.smoothing.smoother import HALVE_ABOVE
    from hybridplan.world.generators import random_world
    from hybridplan.world.model import world_from_dict

    seen = []
    real = cubic_curvature.limit_curvature_cubic

    def spy(*a, **k):
        out = real(*a, **k)
        seen.append((k.get("longer_than"), out))
        return out

    monkeypatch.setattr(cubic_curvature, "limit_curvature_cubic", spy)
    d = random_world(2)
    w = world_from_dict(d)
    quad = hp.solve(w, route="graph", track=False)
    res = hp.solve(w, route="graph", track=False, degree=3)
    [(longest, first), (none, halved)] = seen  # the counts of the quadratic path, halved
    assert longest == pytest.approx(HALVE_ABOVE * quad.curve.length) and none is None
    assert first.iterations == 1 and first.curve.length > longest
    assert np.array_equal(halved.curve.control_points, res.curve.control_points)
    assert res.status == "ok" and res.curve.degree == 3
    assert res.metrics.get("degree_from") == "quadratic"
    assert len(res.curve.control_points) == 2 * sum(quad.metrics["segments_per_cell"])
    assert res.curve.length <= HALVE_ABOVE * quad.curve.length
    assert res.curve.c2_residual() < 1e-9
    assert res.metrics["curvature_bound"] <= w.robot.kappa_max * (1 + 1e-6)
    assert_safe(d, res.curve, kappa_max=w.robot.kappa_max)


def test_extraction_is_a_c2_chain_with_clamped_ends():
    rng = np.random.default_rng(3)
    for S in (1, 2, 5, 9):
        D = rng.normal(size=(S + 3, 2))
        c = BezierCurve(np.einsum("skj,jd->skd", extraction(S), D))
        c0, c1 = c.continuity_residuals()
        assert max(c0, c1, c.c2_residual()) < 1e-12
        assert np.allclose(c(0.0), D[0]) and np.allclose(c(float(S)), D[-1])
        assert np.allclose(c(0.0, 1), 3 * (D[1] - D[0]))


def test_degree_option_is_checked_and_quiet_at_its_default():
    assert Options().degree == 2
    assert "degree" not in Options().to_dict(factory.build(factory.one_square()))
    with pytest.raises(OptionsError, match="degree must be one of 2, 3"):
        Options(degree=4)
    with pytest.raises(OptionsError, match="needs method pwb"):
        Options(degree=3, method="pwl")


@pytest.fixture(scope="module")
def cubic_result():
    w = factory.build(factory.l_shape())
    return w, hp.solve(w, degree=3, route="graph")


def test_cubic_path_is_curvature_continuous_safe_and_bounded(cubic_result):
    w, r = cubic_result
    assert r.status == "ok", r.message
    assert r.curve.degree == 3
    rep = assert_safe(factory.l_shape(), r.curve)
    assert rep.c2 is not None and rep.c2 < 1e-6
    m = r.metrics
    assert m["max_kappa_jump"] <= 0.05
    assert m["curvature_bound"] <= w.robot.kappa_max * (1 + 1e-6)
    assert m["curvature_bound"] >= m["max_curvature"] * (1 - 1e-9)
    d = r.to_dict()
    assert d["curve"]["degree"] == 3 and d["options"]["degree"] == 3
    assert np.asarray(d["curve"]["control_points"]).shape[1:] == (4, 2)


def test_oracle_evaluates_degree_n_on_its_own(cubic_result):
    import oracle

    _, r = cubic_result
    P = r.curve.control_points
    t = np.linspace(0.0, 1.0, 7)
    for i in (0, len(P) - 1):
        assert np.allclose(oracle._casteljau(P[i], t), r.curve(i + t), atol=1e-12)


def test_no_bounded_cubic_falls_back_to_quadratic(monkeypatch):
    from hybridplan.smoothing import smoother

    monkeypatch.setattr(smoother, "_smooth_cubic", _always_unbounded)
    monkeypatch.setattr(smoother, "_cubic_from_quadratic", lambda *a: None)
    w = factory.build(factory.l_shape())
    r = hp.solve(w, degree=3, route="graph", track=False)
    assert r.status == "ok" and r.curve.degree == 2
    assert "degree-3" in r.metrics["degree_fallback"]
    assert r.metrics["degree"] == 2


def test_a_failed_cubic_is_tried_again_from_the_bounded_quadratic_path(monkeypatch):
    """When the cubic restriction from the plain cubic optimum finds nothing, it runs again
    from the bounded quadratic path raised to degree 3 (within the bound, only C1)."""
    from hybridplan.smoothing import smoother

    monkeypatch.setattr(smoother, "_smooth_cubic", _always_unbounded)
    w = factory.build(factory.l_shape())
    r = hp.solve(w, degree=3, route="graph", track=False)
    assert r.status == "ok" and r.curve.degree == 3
    assert r.metrics["degree"] == 3 and r.metrics["degree_from"] == "quadratic"
    assert "degree_fallback" not in r.metrics
    assert r.curve.c2_residual() <= 1e-7
    assert r.metrics["curvature_bound"] <= w.robot.kappa_max * (1 + 1e-9)
    assert_safe(factory.l_shape(), r.curve)


def _always_unbounded(setup, settings, info, restrict=True):
    return None, "no degree-3 path within the curvature limit"


def test_cli_takes_the_degree():
    from hybridplan.cli import _solve_options, build_parser

    args = build_parser().parse_args(["solve", "w.yaml", "--degree", "3"])
    assert _solve_options(args).degree == 3


def _jump_where_the_gear_stays(curve) -> float:
    j = curve.curvature_jumps()
    return float(j[curve.directions[:-1] == curve.directions[1:]].max(initial=0.0))


def test_gear_route_in_degree_3_is_c2_within_each_gear_segment():
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    w = world_from_dict(random_heading_world(38))  # a pose boxed in: the gear route
    r2 = hp.solve(w, track=False)
    r = hp.solve(w, degree=3, track=False)
    assert r.status == "ok" and r.metrics["corridor"] == "gear regions"
    assert r.curve.degree == 3 and r.metrics["degree"] == 3
    assert "degree_fallback" not in r.metrics
    assert r.curve.c2_residual() <= 1e-7
    assert _jump_where_the_gear_stays(r.curve) <= 0.05 < _jump_where_the_gear_stays(r2.curve)
    assert r.metrics["curvature_bound"] <= w.robot.kappa_max * (1 + 1e-9)
    assert r.curve.length <= 1.02 * r2.curve.length
    assert_safe(random_heading_world(38), r.curve)


def test_even_segments_follow_the_chain_at_even_lengths():
    """A chain of 4 long segments on a line and 12 short ones on an arc (as a footprint's
    anchor after a tight turn): the cubic pieces of even_segments meet C0 and C1, keep the
    runs' joints and ends, stay on the chain and have lengths within a factor 2 of each other
    (the chain's: 7.6)."""
    import oracle
    from scipy.spatial import cKDTree

    from hybridplan.smoothing.gear_cubic import elevate, even_segments

    line = np.linspace([0.0, 0.0], [4.0, 0.0], 9)  # 4 quadratic segments of 1 m
    ang = np.linspace(-np.pi / 2, 0.0, 25)  # 12 of 0.13 m on the unit arc about (4, 1)
    arc = np.column_stack([4.0 + np.cos(ang), 1.0 + np.sin(ang)])
    pts = np.vstack([line, arc[1:]])
    P = np.stack([pts[0:-2:2], pts[1:-1:2], pts[2::2]], axis=1)  # (16, 3, 2), C0
    Q, counts = even_segments(P, [4, 12])
    assert Q.shape == (counts.sum(), 4, 2) and counts.min() >= 1
    assert abs(int(counts.sum()) - len(P)) <= 2
    assert np.allclose(Q[1:, 0], Q[:-1, 3], atol=1e-12)  # C0
    out, into = Q[:-1, 3] - Q[:-1, 2], Q[1:, 1] - Q[1:, 0]
    cos = (
        np.einsum("ij,ij->i", out, into)
        / np.linalg.norm(out, axis=1)
        / np.linalg.norm(into, axis=1)
    )
    assert cos.min() >= 1 - 1e-9  # the same tangent direction at every joint
    assert np.allclose(Q[counts[0] - 1, 3], P[3, 2]) and np.allclose(Q[0, 0], P[0, 0])
    assert np.allclose(Q[-1, 3], P[-1, 2])
    t = np.linspace(0.0, 1.0, 41)
    dense = np.vstack([oracle._casteljau(S, np.linspace(0, 1, 400)) for S in elevate(P, 3)])
    near = cKDTree(dense).query(np.vstack([oracle._casteljau(S, t) for S in Q]))[0]
    assert near.max() <= 5e-3
    lengths = np.linalg.norm(np.diff(Q, axis=1), axis=2).sum(axis=1)
    assert lengths.max() <= 2.0 * lengths.min()


def _cone_excess(points: np.ndarray, region: np.ndarray, cones) -> float:
    """Largest angle [rad] by which a sampled tangent (the oracle's de Casteljau) of segment
    ``i`` leaves the cone ``(phi, alpha)`` of its region ``region[i]`` (<= 0: inside)."""
    import oracle

    phi, alpha = np.array([cones[k] for k in region]).T
    T = oracle.tangents(points)
    ang = np.arctan2(T[..., 1], T[..., 0]) - phi[:, None]
    off = np.abs(np.remainder(ang + np.pi, 2 * np.pi) - np.pi)
    return float((off - alpha[:, None]).max())


@pytest.mark.parametrize("seed", [1, 4])
def test_footprint_degree_3_keeps_each_region_cone_and_the_margin(seed, monkeypatch):
    """Aisle worlds (a footprint robot, the footprint pass's gear route) in degree 3: every
    gear segment is a C2 cubic chain (no fallback; both seeds fell back to quadratic segments
    before the chain's segments were spread evenly, and seed 4's second gear segment takes
    the second density), each segment's sampled tangent stays in its region's cone and the
    footprint keeps the margin, measured by the oracle's own poses and shapely distances."""
    import oracle

    from hybridplan.smoothing import gear_cubic
    from hybridplan.world.generators import aisle_world
    from hybridplan.world.model import world_from_dict

    chains = []
    real = gear_cubic.cubic_gear_segment

    def spy(corridor, *a, **k):
        out = real(corridor, *a, **k)
        chains.append((corridor.cones, out))
        return out

    monkeypatch.setattr(gear_cubic, "cubic_gear_segment", spy)
    d = aisle_world(seed)
    w = world_from_dict(d)
    r = hp.solve(w, degree=3, track=False)
    assert r.status == "ok" and r.metrics["corridor"] == "footprint gear regions"
    assert r.curve.degree == 3 and r.metrics["degree"] == 3
    assert "degree_fallback" not in r.metrics
    assert np.array_equal(np.concatenate([c.points for _, c in chains]), r.curve.control_points)
    for cones, c in chains:
        region = np.repeat(np.arange(len(c.runs)), c.runs)
        assert _cone_excess(c.points, region, cones) <= 1e-7
    widths = [round(float(np.degrees(2.0 * a)), 3) for cones, _ in chains for _, a in cones]
    assert r.metrics["footprint_cones_deg"] == widths
    assert oracle.footprint_clearance(d, r.curve) >= d["safety_margin"] - 1e-6
    rep = oracle.check(d, r.curve)  # C0, C1, C2 and the poses (its clearance is the disc's)
    assert [p for p in rep.problems if not p.startswith("clearance")] == []
    assert rep.c2 is not None and rep.c2 <= 1e-6
    assert _jump_where_the_gear_stays(r.curve) <= 0.05
    assert r.metrics["curvature_bound"] <= w.robot.kappa_max * (1 + 1e-9)


def test_a_gear_segment_without_a_chain_makes_the_whole_path_quadratic(monkeypatch):
    """Where one gear segment has no C2 chain, every gear segment is quadratic and the
    fallback names that gear segment."""
    from hybridplan.smoothing import gear_cubic
    from hybridplan.world.generators import aisle_world
    from hybridplan.world.model import world_from_dict

    calls = []
    real = gear_cubic.cubic_gear_segment

    def second_fails(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            return gear_cubic.CubicGear(None, "no degree-3 path within the curvature limit")
        return real(*a, **k)

    monkeypatch.setattr(gear_cubic, "cubic_gear_segment", second_fails)
    r = hp.solve(world_from_dict(aisle_world(8)), degree=3, track=False)
    assert r.status == "ok" and r.curve.degree == 2 and len(calls) == 2
    assert r.metrics["degree"] == 2
    assert r.metrics["degree_fallback"].startswith("gear segment 1: no degree-3 path")


def _cone_corridor(with_cones: bool):
    """Three boxes turning left by 90 degrees, with cones of tangents (0 +- 15, 45 +- 50 and
    90 +- 15 degrees) or without."""
    import math

    from hybridplan.geometry import halfspaces
    from hybridplan.smoothing.corridor import Corridor

    boxes = [factory.rect(0.5, 0.5, 7.0, 1.6), factory.rect(5.0, 0.5, 9.0, 9.0)]
    boxes.append(factory.rect(7.4, 3.0, 8.6, 9.0))
    H, b = zip(*[halfspaces(np.array(r)) for r in boxes], strict=True)
    cones = ((0.0, math.radians(15)), (math.pi / 4, math.radians(50)))
    cones += ((math.pi / 2, math.radians(15)),)
    turns = [np.array([1.0, 1.0]), np.array([6.0, 1.0]), np.array([8.0, 4.0]), np.array([8.0, 8.0])]
    guide = tuple(np.array([p, q]) for p, q in zip(turns[:-1], turns[1:], strict=True))
    portals = tuple(np.array([p, p]) for p in turns[1:-1])
    return Corridor((0, 1, 2), H, b, b, portals, guide, cones if with_cones else None), cones


def test_plain_corridor_with_heading_cones_gives_the_c2_chain_in_the_cones():
    """The smoother's degree-3 path in a corridor with heading cones (a footprint's): a cubic
    chain, no fallback, each segment's sampled tangent in its region's cone; the same
    corridor without cones turns out of them (so the rows are what holds it)."""
    import math

    from hybridplan.smoothing import smoother

    w = factory.build(factory.base(bounds=[0.0, 0.0, 10.0, 10.0], start=[1.0, 1.0, 0.0],
                                   goal=[8.0, 8.0, math.pi / 2]))  # fmt: skip
    settings = smoother.SmoothSettings(method="pwb", lam=w.lam, curvature_limit=True, degree=3)
    excess = {}
    for with_cones in (True, False):
        corridor, cones = _cone_corridor(with_cones)
        setup = smoother._PWBSetup(w, corridor, [np.array([4, 4, 3])], w.lam)
        info: dict = {}
        curve, why = smoother._smooth_cubic(setup, settings, info)
        assert curve is not None, why
        assert curve.degree == 3 and curve.c2_residual() <= 1e-7
        assert curve.curvature_bound <= w.robot.kappa_max * (1 + 1e-9)
        region = np.repeat(np.arange(3), info["segments_per_cell"])
        excess[with_cones] = _cone_excess(curve.control_points, region, cones)
        for k, (H, b) in enumerate(zip(corridor.H, corridor.b_in, strict=True)):
            pts = curve.control_points[region == k].reshape(-1, 2)
            assert np.all(pts @ H.T <= b + 1e-7)  # the hull, hence the segment, in the box
    assert excess[True] <= 1e-7 < math.radians(5) < excess[False]


def test_plain_cubic_near_a_pose_comes_from_the_quadratic_path():
    """A random-heading world whose plain cubic restriction leaves slack near a pose: the
    chain from the bounded quadratic path is curvature continuous and within the bound."""
    from hybridplan.world.generators import random_heading_world
    from hybridplan.world.model import world_from_dict

    r = hp.solve(world_from_dict(random_heading_world(27)), degree=3, track=False)
    assert r.status == "ok" and r.metrics["corridor"] == "regions"
    assert r.curve.degree == 3 and r.metrics.get("degree_from") == "quadratic"
    assert _jump_where_the_gear_stays(r.curve) <= 0.05
    assert_safe(random_heading_world(27), r.curve)


def test_degree_three_from_the_bounded_quadratic_path_where_the_bound_is_needed():
    """Where the plain quadratic optimum peaks above the curvature limit, the cubic chain is
    made from the bounded quadratic path (``degree_from``) and keeps its length within 2 %;
    where it does not, the plain cubic chain is kept. Both C2 within the bound."""
    from hybridplan.evaluation.verify import check_path

    for name, needed in (("field", False), ("narrow_passage", True), ("office", True)):
        path = factory.bundled(name)[0]
        w = hp.load_world(path)
        quad = hp.solve(w, route="graph", track=False)
        res = hp.solve(w, route="graph", track=False, degree=3)
        assert res.status == "ok" and res.curve.degree == 3
        assert (quad.metrics["plain_max_curvature"] > w.robot.kappa_max) == needed
        assert (res.metrics.get("degree_from") == "quadratic") == needed
        assert res.metrics["path_length"] <= 1.02 * quad.metrics["path_length"]
        assert check_path(w, res.curve)["c2"] < 1e-6
        assert_safe(path, res.curve, kappa_max=w.robot.kappa_max)  # the tests' own check


def _exact_peak_squared(P, samples: int = 401):
    """The largest squared curvature of the cubic segment ``P`` (4, 2) at ``samples`` parameters,
    in exact rational arithmetic (``c^2 / w^3`` from the control points as fractions)."""
    from fractions import Fraction

    Q = [(Fraction(float(x)), Fraction(float(y))) for x, y in P]
    d1 = [(3 * (Q[k + 1][0] - Q[k][0]), 3 * (Q[k + 1][1] - Q[k][1])) for k in range(3)]
    d2 = [(2 * (d1[k + 1][0] - d1[k][0]), 2 * (d1[k + 1][1] - d1[k][1])) for k in range(2)]
    best = Fraction(0)
    for i in range(samples):
        t = Fraction(i, samples - 1)
        b = [(1 - t) ** 2, 2 * t * (1 - t), t**2]
        v = [sum(b[k] * d1[k][j] for k in range(3)) for j in (0, 1)]
        a = [(1 - t) * d2[0][j] + t * d2[1][j] for j in (0, 1)]
        w = v[0] ** 2 + v[1] ** 2
        if w == 0:
            return None  # a stop: the curvature is unbounded there
        best = max(best, (v[0] * a[1] - v[1] * a[0]) ** 2 / w**3)
    return best


@pytest.mark.parametrize("delta", [1e-2, 1e-4, 1e-7, 1e-10, 1e-13])
def test_curvature_bound_holds_where_the_speed_nearly_vanishes(delta):
    """A cubic segment whose speed almost vanishes inside (a near cusp, ``delta`` from an
    exact one): its bound is above the exact peak of the sampled curvature (rational
    arithmetic) or infinite, never a finite value below it (the rounding of the hodograph's
    polynomials is bounded and taken off their coefficients)."""
    from fractions import Fraction

    from hybridplan.curves import bezier_curvature_bound

    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, -1.0 + delta]])
    bound = float(bezier_curvature_bound(P[None], 256)[0])
    peak2 = _exact_peak_squared(P)
    assert peak2 is not None
    assert bound == np.inf or Fraction(bound) ** 2 >= peak2


def test_curvature_bound_rounding_margin_is_small_on_ordinary_segments(monkeypatch):
    """On well-conditioned cubic segments the rounding margin moves the bound by less than
    1e-6 relative (against the same bound without it), and the bound stays above the exact
    sampled peak and close to it."""
    from fractions import Fraction

    import hybridplan.curves as cv

    rng = np.random.default_rng(11)
    P = np.cumsum(rng.uniform(0.5, 1.5, (20, 4, 2)) * [1.0, 0.3], axis=1)  # forward legs
    bound = cv.bezier_curvature_bound(P, 256)
    monkeypatch.setattr(cv, "_rounding", lambda mags, degree: np.zeros((len(mags), 1)))
    plain = cv.bezier_curvature_bound(P, 256)
    assert np.all(bound >= plain) and np.all(bound <= plain * (1 + 1e-6))
    for seg, b in zip(P, bound, strict=True):
        peak = float(np.sqrt(float(_exact_peak_squared(seg))))
        assert Fraction(float(b)) ** 2 >= _exact_peak_squared(seg)
        assert b <= peak * (1 + 1e-2)  # 256 parts: close to the peak
