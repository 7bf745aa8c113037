"""Tests of hybridplan.smoothing.nlcertificate: PWB-NL with the minimum speed as a variable
and its Markov-Lukacs certificate."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.errors import SmoothingError
from hybridplan.smoothing import nlobjective as nlo
from hybridplan.smoothing.nlcertificate import certificate_matrix, certificate_start

ROOT = Path(__file__).resolve().parents[1]


def _segments(seed: int, S: int = 200) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(S, 3, 2))


def _q(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``|a + t d|^2`` of each segment (rows) at each ``t`` (columns)."""
    a, d = P[:, 1] - P[:, 0], P[:, 2] - 2 * P[:, 1] + P[:, 0]
    v = a[:, None, :] + t[None, :, None] * d[:, None, :]
    return (v * v).sum(-1)


def _qmin(P: np.ndarray) -> np.ndarray:
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]
    return nlo.min_speed2(np, *[(v[:, 0], v[:, 1]) for v in (a, b, b - a)])


def _best_det(P: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The largest ``det M`` over ``c >= 0`` (``det`` is concave in ``c``: its maximiser
    clipped at 0), and the matrices' traces there."""
    a, d = P[:, 1] - P[:, 0], P[:, 2] - 2 * P[:, 1] + P[:, 0]
    c = np.maximum(0.0, 2.0 * ((a * a).sum(1) - r + (a * d).sum(1)))
    M = certificate_matrix(P, r, c)
    return np.linalg.det(M), np.trace(M, axis1=1, axis2=2)


def test_certificate_is_the_quadratic_for_every_t():
    P = _segments(0)
    rng = np.random.default_rng(1)
    r, c = rng.uniform(-1, 1, len(P)), rng.uniform(0, 2, len(P))
    M = certificate_matrix(P, r, c)
    t = np.linspace(-1.0, 2.0, 13)
    basis = np.stack([np.ones_like(t), t])  # [1 t]
    form = np.einsum("it,sij,jt->st", basis, M, basis) + c[:, None] * t * (1 - t)
    assert np.allclose(_q(P, t) - r[:, None], form, atol=1e-12)


def test_rows_hold_exactly_below_the_minimum_of_the_speed():
    """det M >= 0 and trace M >= 0 for some c >= 0 exactly when r <= min_t |a + t d|^2: the
    reformulation neither cuts the closed form's problem nor relaxes it."""
    P = _segments(2, 2000)
    q = _qmin(P)
    assert np.all(q <= _q(P, np.linspace(0, 1, 2001)).min(1) + 1e-12)  # the closed form
    for rel, feasible in ((1 - 1e-6, True), (1 + 1e-6, False)):
        det, trace = _best_det(P, rel * q)
        ok = (det >= 0) & (trace >= 0)
        assert ok.all() if feasible else not ok.any()


def test_start_is_strictly_feasible_with_the_largest_determinant():
    P = _segments(3)
    r, c = certificate_start(P)
    q = _qmin(P)
    assert np.all(r < q) and np.allclose(r, q, rtol=2e-6) and np.all(c >= 0)
    M = certificate_matrix(P, r, c)
    det = np.linalg.det(M)
    assert np.all(det > 0) and np.all(np.trace(M, axis1=1, axis2=2) > 0)
    # c maximises det over c >= 0 (finite differences of the hand-derived maximiser)
    h = 1e-6 * np.maximum(1.0, c)
    up = np.linalg.det(certificate_matrix(P, r, c + h))
    down = np.linalg.det(certificate_matrix(P, r, np.maximum(c - h, 0.0)))
    inside = c > h
    assert np.all(up <= det + 1e-12) and np.all(down[inside] <= det[inside] + 1e-12)
    assert np.allclose((up - down)[inside] / (2 * h[inside]), 0.0, atol=1e-6)


def _paper_problem(monkeypatch):
    """The PWB QP and optimum that hybridplan.solve hands PWB-NL on the paper's sparse world."""
    pytest.importorskip("casadi")
    import hybridplan.smoothing.nonlinear as nl

    sys.path.insert(0, str(ROOT / "scripts"))
    from reproduce_paper import paper_robot

    w = dataclasses.replace(
        paper_robot(hp.load_world(ROOT / "worlds" / "sparse.yaml")), objective="paper"
    )
    seen = {}

    def spy(prob, warm, **kw):
        seen.update(prob=prob, warm=warm, kw=kw)
        return warm, {}

    monkeypatch.setattr(nl, "solve_pwb_nl", spy)
    hp.solve(w, method="pwb-nl", route="graph", track=False, curvature_limit=False)
    monkeypatch.undo()
    return seen["prob"], seen["warm"], seen["kw"]


def test_certificate_solve_converges_within_the_rows_below_slsqp(monkeypatch):
    from hybridplan.smoothing.nlcertificate import ipopt_pwb_certificate
    from hybridplan.smoothing.nlipopt import CONVERGED
    from hybridplan.smoothing.nonlinear import solve_pwb_nl

    prob, warm, kw = _paper_problem(monkeypatch)
    lam, K2 = kw["lam"], nlo.curvature_scale(kw["kappa_ref"])
    x0 = prob.vector(warm.control_points)
    sol = ipopt_pwb_certificate(prob, x0, lam, K2)
    assert sol.converged and sol.status in CONVERGED  # IPOPT's own word
    # the rows, from the control points of the returned vector
    P = prob.control_points(sol.x)
    assert max(prob.qp.residuals(prob.vector(P))) <= 1e-8
    S = prob.n_segments
    r, c = sol.extra[:S], sol.extra[S:]
    q = _qmin(P)
    M = certificate_matrix(P, r, c)
    assert np.all(c >= 0) and np.all(np.linalg.eigvalsh(M)[:, 0] >= -1e-9 * np.abs(M).max())
    assert np.all(r <= q * (1 + 1e-9))  # a certificate: r is a lower bound of the minimum
    # the solver's objective (with r) is the paper's (with the minimum): r is the minimum
    # wherever the segment's curvature counts; where it hardly does, the barrier keeps r
    # below it by about mu / (the row's multiplier)
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    term = nlo.curvature_term(np, cross, q, lam, K2)
    f = nlo.pwb_objective_points(P, lam, K2)
    lifted = f - term.sum() + nlo.curvature_term(np, cross, r, lam, K2).sum()
    assert lifted == pytest.approx(f, rel=1e-6)
    counts = term >= 1e-3 * f
    assert counts.sum() >= 5
    assert np.allclose(r[counts], q[counts], rtol=1e-6, atol=0)
    assert f <= nlo.pwb_objective_points(warm.control_points, lam, K2)
    _, slsqp = solve_pwb_nl(prob, warm, lam=lam, kappa_ref=kw["kappa_ref"], solver="slsqp")
    assert f <= slsqp["nl_objective"]
    _, closed = solve_pwb_nl(prob, warm, lam=lam, kappa_ref=kw["kappa_ref"])
    assert f <= closed["nl_objective"]


def test_an_unknown_peak_formulation_is_refused(monkeypatch):
    from hybridplan.smoothing.nonlinear import solve_pwb_nl

    prob, warm, kw = _paper_problem(monkeypatch)
    with pytest.raises(SmoothingError, match="closed-form, certificate"):
        solve_pwb_nl(prob, warm, peak="sos")
