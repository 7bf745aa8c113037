"""The fast PWB QP path: the vectorised build (dense and sparse alike, no implied rows) and the
screened ProxSuite solve (same optimum as the full problem, checked against Clarabel)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from factory import BUNDLED, bundled

from hybridplan import load_world
from hybridplan.cells.decomposition import decompose
from hybridplan.routing.graph import graph_route
from hybridplan.smoothing.corridor import make_corridor
from hybridplan.smoothing.pwb import Assembly, build_pwb, solve_pwb
from hybridplan.smoothing.qp import solve_qp
from hybridplan.smoothing.smoother import pwb_corridor


def _dense(M):
    return M.toarray() if sp.issparse(M) else np.asarray(M)


def _problem(path, per_cell=None, **kw):
    """The pipeline's problem (safe regions, first segment counts), or the cell corridor's
    with ``per_cell`` segments per cell."""
    w = load_world(path)
    dec = decompose(w, "merged", w.clearance)
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    cor = make_corridor(dec, cells)
    if per_cell is None:
        cor, tries, _ = pwb_corridor(w, cor)
        per_cell = tries[0]
    args = (cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw)
    hmin = 1.0 / w.robot.kappa_max
    return cor, args, build_pwb(*args, heading_min=hmin, assembly=Assembly(**kw)), hmin


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_screened_solve_is_the_full_optimum(path):
    cor, _, prob, _ = _problem(path)
    qp = prob.qp
    sol, curve = solve_pwb(prob)
    full = solve_qp(qp)  # every row from the start
    ref = solve_qp(qp, backend="clarabel")
    assert sol.found and full.found and ref.found
    assert sol.solver == "proxsuite-screened"
    assert sol.info["working_rows"] < qp.n_in  # the working set did leave rows out
    f, f_ref = qp.objective(sol.x), qp.objective(ref.x)
    assert abs(f - f_ref) <= 1e-7 * max(1.0, abs(f_ref))
    assert abs(qp.objective(full.x) - f_ref) <= 1e-7 * max(1.0, abs(f_ref))
    assert np.max(np.abs(sol.x - ref.x)) < 1e-4
    assert max(qp.residuals(sol.x)) <= 1e-7
    # the rows left out of the build are implied: every control point is in its segment's cell
    # (both the entry and the exit polytope), checked on the cells' own inequalities
    P = curve.control_points
    S = len(prob.seg)
    for i, c in enumerate(prob.seg):
        H, b = cor.H[c], np.minimum(cor.b_in[c], cor.b_out[c])
        ks = [k for k in range(3) if (i, k) not in ((0, 0), (S - 1, 2))]  # not the end points
        assert np.all(H @ P[i, ks].T <= b[:, None] + 1e-7)


@pytest.mark.parametrize("path", bundled("field", "narrow_passage", "office"), ids=lambda p: p.stem)
def test_screening_from_nothing_still_reaches_the_optimum(path):
    _, _, prob, _ = _problem(path)
    empty = solve_qp(prob.qp, working=np.zeros(0, dtype=int))
    ref = solve_qp(prob.qp, backend="clarabel")
    assert empty.found and ref.found
    f_ref = prob.qp.objective(ref.x)
    assert abs(prob.qp.objective(empty.x) - f_ref) <= 1e-7 * max(1.0, abs(f_ref))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_dense_and_sparse_builds_agree(path):
    _, args, d, hmin = _problem(path, dense=True)
    s = build_pwb(*args, heading_min=hmin, assembly=Assembly(dense=False))
    assert isinstance(d.qp.P, np.ndarray) and sp.issparse(s.qp.P)
    for a, b in ((d.qp.P, s.qp.P), (d.qp.C, s.qp.C), (d.T, s.T)):
        assert np.allclose(_dense(a), _dense(b), rtol=1e-14, atol=1e-12)
    for a, b in ((d.qp.q, s.qp.q), (d.qp.l, s.qp.l), (d.qp.u, s.qp.u)):
        assert np.allclose(a, b, rtol=1e-14, atol=1e-12)
    assert np.array_equal(d.working, s.working)


def test_screened_infeasible_is_confirmed():
    # one segment per cell is infeasible on the field world (an LP says so)
    _, _, prob, _ = _problem(bundled("field")[0], per_cell=1)
    sol, curve = solve_pwb(prob)
    assert curve is None and sol.status == "infeasible" and sol.solver == "highs-lp"
    assert solve_qp(prob.qp).status == "infeasible"


def test_screen_none_has_no_working_set():
    _, _, prob, _ = _problem(bundled("narrow_passage")[0], screen=None)
    assert prob.working is None and prob.guess is None
    sol, _ = solve_pwb(prob)
    assert sol.found and sol.solver != "proxsuite-screened"


def _tiny(rows, lo, hi):
    from hybridplan.smoothing.qp import QProblem

    C = np.asarray(rows, dtype=float)
    return QProblem(
        P=np.eye(2),
        q=np.array([-1.0, 0.0]),
        A=sp.csc_matrix((0, 2)),
        b=np.zeros(0),
        C=C,
        l=np.asarray(lo, float),
        u=np.asarray(hi, float),
    )


@pytest.mark.parametrize("start", [[0, 1], [0], []], ids=["both", "one", "none"])
def test_screened_infeasible_subset_is_reported_infeasible(start):
    # x0 <= -1 and x0 >= 1: no point; the working set holds both, one or neither row at first
    qp = _tiny([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]], [-np.inf, 1.0, -5.0], [-1.0, np.inf, 5.0])
    sol = solve_qp(qp, working=np.array(start, dtype=int))
    assert not sol.found and sol.status == "infeasible" and sol.solver == "highs-lp"


def test_screened_adds_the_violated_rows():
    # the unconstrained optimum x = (1, 0) violates x0 <= 0.5 only: one more round adds it
    qp = _tiny([[1.0, 0.0], [0.0, 1.0]], [-np.inf, -np.inf], [0.5, 3.0])
    sol = solve_qp(qp, working=np.zeros(0, dtype=int))
    assert sol.found and sol.solver == "proxsuite-screened"
    assert sol.info["rounds"] == 2 and sol.info["working_rows"] == 1
    assert np.allclose(sol.x, [0.5, 0.0], atol=1e-8)


def test_screened_clarabel_with_cones():
    from hybridplan.smoothing.qp import QProblem

    # min |x - (3, 0)|^2 / 2 with |x| <= 1 (a cone: t = 1, v = x) and x0 <= 0.8
    K = sp.csr_matrix(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    k = np.array([1.0, 0.0, 0.0])
    base = dict(P=np.eye(2), q=np.array([-3.0, 0.0]), A=sp.csc_matrix((0, 2)), b=np.zeros(0))
    lo, hi = np.array([-np.inf]), np.array([0.8])
    qp = QProblem(**base, C=np.array([[1.0, 0.0]]), l=lo, u=hi, K=K, k=k)
    sol = solve_qp(qp, backend="clarabel", working=np.zeros(0, dtype=int))
    assert sol.found and sol.solver == "clarabel-screened" and sol.info["rounds"] == 2
    assert np.allclose(sol.x, [0.8, 0.0], atol=1e-6)
    # x0 >= 2 instead: outside the unit disc, so no point at all; the linear rows alone have
    # points, so no LP can prove it: the answer is "failed", never a path
    bad = QProblem(
        **base, C=np.array([[1.0, 0.0]]), l=np.array([2.0]), u=np.array([np.inf]), K=K, k=k
    )
    out = solve_qp(bad, backend="clarabel", working=np.zeros(0, dtype=int))
    assert not out.found and out.x is None and out.status == "failed"


def test_sparse_assembly_matches_the_dense_one(monkeypatch):
    """Above 400 variables the matrices are assembled sparse; with the threshold raised the
    same problem is assembled dense: both give the same numbers (plain and curvature)."""
    import hybridplan.smoothing.pwb as pwb
    from hybridplan import world_from_dict
    from hybridplan.smoothing.curvature import chord_terms
    from hybridplan.world.generators import corridor_world

    w = world_from_dict(corridor_world(70))
    dec = decompose(w, "merged", w.clearance)
    s, g = dec.locate(w.start.xy), dec.locate(w.goal.xy)
    cells, _ = graph_route(dec, w.start.xy, w.goal.xy, s, g)
    args = (make_corridor(dec, cells), w.start.xy, w.goal.xy, w.lam, 2, w.start.yaw, w.goal.yaw)
    plain = build_pwb(*args)
    assert plain.qp.n > 400 and sp.issparse(plain.qp.P) and sp.issparse(plain.T)
    D, ell0 = chord_terms(plain.control_points(plain.guess), w.robot.kappa_max)
    spec = {"dir": D, "ell0": ell0, "kappa": w.robot.kappa_max, "penalty": 1e3}
    curv = build_pwb(*args, curvature=spec)
    monkeypatch.setattr(pwb, "DENSE_BUILD_MAX_VARIABLES", 10_000)
    plain_d, curv_d = (
        build_pwb(*args, assembly=Assembly(dense=False)),
        build_pwb(*args, curvature=spec),
    )
    assert isinstance(plain_d.T, np.ndarray)  # computed dense this time
    for a, b in ((plain, plain_d), (curv, curv_d)):
        for x, y in ((a.qp.P, b.qp.P), (a.qp.C, b.qp.C), (a.T, b.T)):
            assert np.allclose(_dense(x), _dense(y), rtol=1e-13, atol=1e-11)
        for x, y in ((a.qp.q, b.qp.q), (a.qp.l, b.qp.l), (a.qp.u, b.qp.u), (a.guess, b.guess)):
            assert np.allclose(x, y, rtol=1e-13, atol=1e-11)
    assert np.allclose(curv.qp.K.toarray(), curv_d.qp.K.toarray()) and np.allclose(
        curv.qp.k, curv_d.qp.k
    )
