"""Curvature the robot can drive, checked by dense sampling; and how the paths are driven."""

from __future__ import annotations

import numpy as np
import pytest
from factory import BUNDLED, ROOT, bundled
from oracle import assert_safe

from hybridplan import load_world, solve

#: Worlds whose plain paths turn tighter than the robot can (narrow passage, office, parking).
TURNING = bundled("narrow_passage", "office", "parking")


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_bounded_curvature_on_bundled_worlds(path):
    w = load_world(path)
    res = solve(w, route="graph", track=False)
    assert res.status == "ok", res.message
    s = np.linspace(0.0, res.curve.s_max, 100 * res.curve.n_segments + 1)
    s = np.concatenate(
        [s, np.arange(res.curve.n_segments + 1) - 1e-9, np.arange(res.curve.n_segments) + 1e-9]
    )
    k = np.abs(res.curve.curvature(np.clip(s, 0, res.curve.s_max)))
    assert np.nanmax(k) <= w.robot.kappa_max * (1 + 1e-6), res.metrics.get("curvature_blocked_at")
    assert_safe(path, res.curve, kappa_max=w.robot.kappa_max)


def test_narrow_passage_pwb_driven_closer_than_pwl():
    """With a 0.5 m look-ahead the PWB path is tracked clearly better than the PWL path and
    the driven footprint stays clear of the obstacles."""
    w = load_world(ROOT / "worlds" / "narrow_passage.yaml")
    pwb = solve(w, method="pwb", route="graph", lookahead_distance=0.5)
    pwl = solve(w, method="pwl", route="graph", lookahead_distance=0.5)
    assert pwb.ok and pwl.ok
    assert pwb.metrics["reached_goal"] and pwl.metrics["reached_goal"]
    assert pwb.metrics["max_deviation"] < 0.7 * pwl.metrics["max_deviation"]
    assert pwb.metrics["max_deviation"] < w.safety_margin
    assert pwb.metrics["min_footprint_clearance"] > 0.0


def _curvature_subproblems(path):
    """The first curvature sub-QP of a bundled world as a cone and as an 8-gon, and how to
    build it: ``(world, cone, polygon, build_args, build_kwargs)``."""
    from hybridplan.cells.decomposition import decompose
    from hybridplan.routing.graph import graph_route
    from hybridplan.smoothing.corridor import make_corridor
    from hybridplan.smoothing.curvature import chord_terms
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb
    from hybridplan.smoothing.smoother import pwb_corridor

    w = load_world(path)
    dec = decompose(w, "merged", w.clearance)
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    cor, tries, _ = pwb_corridor(w, make_corridor(dec, cells))
    args = (cor, w.start.xy, w.goal.xy, w.lam, tries[0], w.start.yaw, w.goal.yaw)
    hmin = 1.0 / w.robot.kappa_max
    _, plain = solve_pwb(build_pwb(*args, heading_min=hmin))
    D, ell0 = chord_terms(plain.control_points, w.robot.kappa_max)
    spec = {"dir": D, "ell0": ell0, "kappa": w.robot.kappa_max, "penalty": 1e3}
    cone = build_pwb(*args, heading_min=hmin, curvature=spec)
    poly = build_pwb(*args, heading_min=hmin, curvature=spec | {"sides": 8})
    return w, cone, poly, args, {"heading_min": hmin, "curvature": spec}


@pytest.mark.parametrize(
    "path", bundled("narrow_passage", "office", "parking"), ids=lambda p: p.stem
)
def test_curvature_cone_is_exact_and_looser_than_the_polygon(path):
    from hybridplan.smoothing.qp import solve_qp

    w, cone, poly, _, _ = _curvature_subproblems(path)
    assert cone.qp.n_cones == cone.n_segments and poly.qp.n_cones == 0
    sc, sp_ = solve_qp(cone.qp), solve_qp(poly.qp)
    assert sc.found and sp_.found and sc.solver == "clarabel"
    # the 8-gon with apothem R cos(pi/8) + s lies in the disc of radius R + s / cos(pi/8):
    # the polygon's answer, its slacks so scaled, is a point of the cone problem, which
    # therefore does no worse
    S = cone.n_segments
    x_p = sp_.x.copy()
    x_p[cone.qp.n - S :] /= np.cos(np.pi / 8)
    assert max(cone.qp.residuals(x_p)) <= 1e-7
    fc, fp = cone.qp.objective(sc.x), cone.qp.objective(x_p)
    assert fc <= fp + 1e-7 * max(1.0, abs(fp))
    # each cone holds at the answer: |b - a| <= 2 kappa (2 l0 l - l0^2) + slack, recomputed
    P = cone.control_points(sc.x)
    bma = np.linalg.norm(P[:, 0] - 2 * P[:, 1] + P[:, 2], axis=1)
    ell, slack = sc.x[cone.qp.n - 2 * S : cone.qp.n - S], sc.x[cone.qp.n - S :]
    l0 = np.sqrt(cone.qp.k[0::3] / (-2.0 * w.robot.kappa_max))  # t's constant: -2 kappa l0^2
    rhs = 2 * w.robot.kappa_max * (2 * l0 * ell - l0**2) + slack
    assert np.all(bma <= rhs + 1e-6)
    # a point outside a cone shows up in the residual check
    x_bad = sc.x.copy()
    x_bad[cone.qp.n - S :] = -10.0  # slacks far below what the cones need
    assert cone.qp.residuals(x_bad)[1] > 1.0


@pytest.mark.parametrize(
    "path", bundled("narrow_passage", "office", "parking"), ids=lambda p: p.stem
)
def test_screened_curvature_program_is_the_full_optimum(path):
    from hybridplan.smoothing.pwb import Assembly, build_pwb, solve_pwb
    from hybridplan.smoothing.qp import solve_qp

    _, cone, _, args, kw = _curvature_subproblems(path)
    # the same program with its working set started at the points of its own optimum
    P = cone.control_points(solve_qp(cone.qp).x)
    sub = build_pwb(*args, **kw, assembly=Assembly(guess_points=P))
    sol, curve = solve_pwb(sub, backend="clarabel")
    full = solve_qp(sub.qp, backend="clarabel")  # every row from the start
    assert sol.found and full.found and sol.solver == "clarabel-screened"
    assert sol.info["working_rows"] < sub.qp.n_in
    f, f_ref = sub.qp.objective(sol.x), sub.qp.objective(full.x)
    assert abs(f - f_ref) <= 1e-7 * max(1.0, abs(f_ref))
    assert max(sub.qp.residuals(sol.x)) <= 1e-7


def test_kept_curvature_outcome_equals_a_fresh_one():
    """Within one solve's context an outcome of the curvature restriction asked again with the
    same inputs is the kept one, equal to what a fresh run computes; inputs that differ in one
    value are not served from it, and outside the context nothing is kept."""
    import hybridplan.smoothing.curvature as cv
    from hybridplan.smoothing.pwb import build_pwb, solve_pwb

    w, _, _, args, kw = _curvature_subproblems(bundled("parking")[0])
    cor, start, goal, lam, per_cell, sy, gy = args
    _, plain = solve_pwb(build_pwb(*args, heading_min=kw["heading_min"]))
    P = plain.control_points
    call = dict(heading_min=kw["heading_min"], smoothness=w.smoothness_weight)

    def run(kappa=w.robot.kappa_max):
        return cv.limit_curvature(cor, start, goal, lam, per_cell, (sy, gy), kappa, P, **call)

    with cv.kept_outcomes() as kept:
        first = run()
        assert first.curve is not None and len(kept) == 1
        assert run() is first
        other = run(0.99 * w.robot.kappa_max)
        assert other is not first and len(kept) == 2
    fresh = run()  # outside: computed again, the same
    assert fresh is not first and run() is not fresh
    assert np.array_equal(fresh.curve.control_points, first.curve.control_points)
    assert fresh.iterations == first.iterations


def test_held_heading_names_a_heading_leg_at_its_smallest_length():
    """An outcome is held at a heading when its worst segment leaves the start (or reaches
    the goal) with a given yaw along a leg no longer than the heading minimum."""
    from hybridplan.smoothing.curvature import _held_heading

    P = np.array([[[0, 0], [1, 0], [1, 1]], [[1, 1], [1, 2], [2, 3]], [[2, 3], [2.5, 3], [3, 3]]])
    P = P.astype(float)
    yaws = (0.0, 0.0)
    assert _held_heading(P, 0, yaws, 1.0)  # first leg 1.0 = the minimum
    assert not _held_heading(P, 0, yaws, 0.9)  # longer than the minimum
    assert not _held_heading(P, 0, (None, 0.0), 1.0)  # a free start heading holds nothing
    assert _held_heading(P, 2, yaws, 0.5) and not _held_heading(P, 2, (0.0, None), 0.5)
    assert not _held_heading(P, 1, yaws, 10.0)  # an inner segment has no heading leg


def test_counts_not_tried_after_a_held_heading_change_nothing():
    """Where the first segment counts end held at a pose's heading, the later counts without
    fewer segments at the ends are skipped; on such a world (random-heading seed 22, whose
    plain corridors end on the gear route) the result equals the one with every count run."""
    import hybridplan.smoothing.curvature as cv
    import hybridplan.smoothing.smoother as sm
    from hybridplan.result import WALL_CLOCK_KEYS
    from hybridplan.world.generators import random_heading_world

    assert sm._fewer_at_ends([1, 3, 2], [2, 3, 2]) and sm._fewer_at_ends([2, 3, 1], [2, 3, 2])
    assert not sm._fewer_at_ends([4, 6, 4], [2, 3, 2]) and sm._fewer_at_ends(2, 1)
    calls, held = [], []
    real = cv.limit_curvature

    def spy(*args, **kw):
        out = real(*args, **kw)
        calls.append(np.atleast_1d(args[4]).tolist())
        held.append(out.held_heading)
        return out

    def strip(o):
        if isinstance(o, dict):
            return {k: strip(v) for k, v in o.items() if k not in {*WALL_CLOCK_KEYS, "attempts"}}
        return [strip(v) for v in o] if isinstance(o, list) else o

    world = random_heading_world(22)
    mp = pytest.MonkeyPatch()
    try:
        mp.setattr(cv, "limit_curvature", spy)
        skipped = solve(world, {"track": False})
        n_skipped = len(calls)
        assert any(held), "no count ended held at a heading: the case tests nothing"
        mp.setattr(sm, "_fewer_at_ends", lambda pc, first: True)
        every = solve(world, {"track": False})
    finally:
        mp.undo()
    assert len(calls) - n_skipped > n_skipped  # every count run: more restrictions
    assert strip(skipped.to_dict()) == strip(every.to_dict())
