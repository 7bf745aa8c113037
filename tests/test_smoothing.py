"""The PWB and PWL QPs: optimum against a second solver, constraints, clearance (shapely),
continuity, end points, headings, and the infeasible status."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import osqp
import pytest
import scipy.sparse as sp
from factory import BUNDLED, DATA_DIR, bundled
from oracle import assert_safe

from hybridplan import load_world, solve
from hybridplan.cells.decomposition import decompose
from hybridplan.curves import BezierCurve, quad_bezier_length, quad_bezier_max_curvature
from hybridplan.routing.graph import graph_route
from hybridplan.smoothing.corridor import make_corridor
from hybridplan.smoothing.pwb import build_pwb, solve_pwb
from hybridplan.smoothing.pwl import build_pwl, solve_pwl
from hybridplan.smoothing.qp import lp_feasible, solve_qp


def _osqp_objective(qp) -> float:
    """Optimum of the same QP by OSQP (an independent solver), polished, tight tolerances."""
    A = sp.vstack([qp.A, qp.C]).tocsc()
    lo = np.concatenate([qp.b, qp.l])
    hi = np.concatenate([qp.b, qp.u])
    m = osqp.OSQP()
    m.setup(
        sp.triu(qp.P).tocsc(),
        qp.q,
        A,
        lo,
        hi,
        eps_abs=1e-9,
        eps_rel=1e-9,
        max_iter=200000,
        polishing=True,
        verbose=False,
    )
    r = m.solve()
    assert "solved" in str(r.info.status).lower(), r.info.status
    return float(0.5 * r.x @ (qp.P @ r.x) + qp.q @ r.x)


def _corridor(world):
    dec = decompose(world, "merged", world.clearance)
    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    cells, _ = graph_route(dec, world.start.xy, world.goal.xy, s, g)
    return dec, make_corridor(dec, cells)


@pytest.mark.parametrize("path", bundled("field", "narrow_passage", "office"), ids=lambda p: p.stem)
def test_pwb_optimum_matches_second_solver(path):
    w = load_world(path)
    _, cor = _corridor(w)
    for per_cell in (1, 2, 3):
        prob = build_pwb(cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw)
        sol, curve = solve_pwb(prob)
        if curve is not None:
            break
    assert curve is not None
    ours = prob.qp.objective(sol.x)
    theirs = _osqp_objective(prob.qp)
    assert ours == pytest.approx(theirs, rel=1e-5, abs=1e-6)
    eq, ineq = prob.qp.residuals(sol.x)
    assert eq < 1e-7 and ineq < 1e-7


@pytest.mark.parametrize("path", bundled("field", "narrow_passage", "office"), ids=lambda p: p.stem)
def test_pwl_optimum_matches_second_solver(path):
    w = load_world(path)
    _, cor = _corridor(w)
    qp, _, _ = build_pwl(cor, w.start.xy, w.goal.xy)
    sol = solve_qp(qp)
    assert sol.found
    assert qp.objective(sol.x) == pytest.approx(_osqp_objective(qp), rel=1e-5, abs=1e-6)


def test_pwb_objective_is_the_papers():
    """The assembled quadratic form equals sum |P1-P0|^2 + |P2-P1|^2 + lam |P2-P0|^2."""
    w = load_world(bundled("field")[0])
    _, cor = _corridor(w)
    prob = build_pwb(cor, w.start.xy, w.goal.xy, 7.0, 2)
    rng = np.random.default_rng(0)
    x = rng.normal(size=prob.qp.n)
    P = prob.control_points(x)
    J = (
        np.sum((P[:, 1] - P[:, 0]) ** 2)
        + np.sum((P[:, 2] - P[:, 1]) ** 2)
        + 7.0 * np.sum((P[:, 2] - P[:, 0]) ** 2)
    )
    const = prob.qp.objective(np.zeros(prob.qp.n))
    fixed = np.sum((P[0, 0]) ** 2) * 0  # constants of fixed points are dropped by the QP
    del fixed
    J0 = _paper_objective(prob.control_points(np.zeros(prob.qp.n)), 7.0)
    assert prob.qp.objective(x) - const == pytest.approx(J - J0, rel=1e-9, abs=1e-9)


def _paper_objective(P, lam):
    return (
        np.sum((P[:, 1] - P[:, 0]) ** 2)
        + np.sum((P[:, 2] - P[:, 1]) ** 2)
        + lam * np.sum((P[:, 2] - P[:, 0]) ** 2)
    )


@pytest.mark.parametrize("method", ["pwb", "pwl"])
@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_solve_graph_route_verified_independently(path, method):
    w = load_world(path)
    res = solve(w, method=method, route="graph", track=False)
    assert res.status == "ok", res.message
    assert_safe(path, res.curve)


def test_infeasible_gap_names_where():
    w = load_world(DATA_DIR / "infeasible_gap.yaml")
    res = solve(w, route="graph", track=False)
    assert res.status == "infeasible"
    assert "near (" in res.message and res.curve is None


def test_infeasible_gap_cli_exit_status(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "hybridplan.cli",
            "solve",
            str(DATA_DIR / "infeasible_gap.yaml"),
            "--route",
            "graph",
            "--no-track",
            "--no-plot",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 3, p.stderr
    assert "Traceback" not in p.stderr + p.stdout
    data = json.loads((tmp_path / "result.json").read_text())
    assert data["status"] == "infeasible" and data["curve"] is None


def test_lp_feasibility_check_detects_conflict():
    w = load_world(bundled("field")[0])
    _, cor = _corridor(w)
    prob = build_pwb(cor, w.start.xy, w.goal.xy, 10.0, 2)
    assert lp_feasible(prob.qp)
    bad = type(prob.qp)(
        P=prob.qp.P,
        q=prob.qp.q,
        A=prob.qp.A,
        b=prob.qp.b,
        C=sp.vstack([prob.qp.C, prob.qp.C[:1], -prob.qp.C[:1]]).tocsc(),
        l=np.r_[prob.qp.l, 5.0, 5.0 - 1e3],
        u=np.r_[prob.qp.u, np.inf, -5.0 + 1e3 - 2e3],
    )
    assert not lp_feasible(bad)
    sol = solve_qp(bad)
    assert not sol.found and sol.status == "infeasible" and sol.x is None


def test_curve_math_against_sampling_and_finite_differences():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(6, 3, 2))
    P[1:, 0] = P[:-1, 2]
    c = BezierCurve(P)
    s = np.linspace(0, c.s_max, 60001)
    k = np.abs(c.curvature(s))
    assert np.all(quad_bezier_max_curvature(P) >= 0)
    assert c.max_curvature == pytest.approx(np.nanmax(k), rel=1e-3)
    h = 1e-6
    s0 = np.array([0.3, 1.7, 4.2])
    fd1 = (c(s0 + h) - c(s0 - h)) / (2 * h)
    fd2 = (c(s0 + h, 1) - c(s0 - h, 1)) / (2 * h)
    assert np.allclose(fd1, c(s0, 1), atol=1e-6)
    assert np.allclose(fd2, c(s0, 2), atol=1e-4)
    from scipy.integrate import quad

    oracle = sum(
        quad(
            lambda t, S=S: np.linalg.norm(2 * ((1 - t) * (S[1] - S[0]) + t * (S[2] - S[1]))),
            0,
            1,
            limit=200,
            epsabs=1e-13,
        )[0]
        for S in P
    )
    assert quad_bezier_length(P).sum() == pytest.approx(oracle, rel=1e-6)


def test_pwl_solution_lies_on_portals():
    w = load_world(bundled("field")[0])
    _, cor = _corridor(w)
    sol, poly, _ = solve_pwl(cor, w.start.xy, w.goal.xy)
    assert sol.found
    for x, (a, b) in zip(poly.points[1:-1], cor.portals, strict=True):
        t = np.dot(x - a, b - a) / np.dot(b - a, b - a)
        assert -1e-9 <= t <= 1 + 1e-9
        assert np.linalg.norm(a + t * (b - a) - x) < 1e-9


@pytest.mark.parametrize("method", ["pwb", "pwl"])
@pytest.mark.parametrize("path", bundled("field", "narrow_passage", "office"), ids=lambda p: p.stem)
def test_paper_polytopes_never_return_an_unsafe_path(path, method):
    """The paper's literal safe polytopes: infeasible or unsafe here, and said so; an ``ok``
    path (if any) passes the same independent clearance check."""
    w = load_world(path)
    res = solve(w, method=method, route="graph", track=False, polytopes="paper")
    assert res.status in ("ok", "infeasible", "error")
    if res.status == "ok":
        assert_safe(path, res.curve)
    else:
        assert res.curve is None
        assert "paper's safe polytopes" in res.message or "confirmed by an LP" in res.message
