"""The banded interior-point QP solver against Clarabel, and its honest failures."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from hybridplan import world_from_dict
from hybridplan.cells.decomposition import decompose
from hybridplan.routing.graph import graph_route
from hybridplan.smoothing.backends import clarabel_solve
from hybridplan.smoothing.banded import solve_banded
from hybridplan.smoothing.bandsystem import _band_map, _one_sided
from hybridplan.smoothing.corridor import make_corridor
from hybridplan.smoothing.curvature import chord_terms
from hybridplan.smoothing.pwb import build_pwb
from hybridplan.smoothing.qp import QProblem
from hybridplan.world.generators import corridor_world

TOL = 1e-9


def _qp(P, q, C, l, u) -> QProblem:  # noqa: E741
    n = P.shape[0]
    A, b = sp.csc_matrix((0, n)), np.zeros(0)
    l, u = np.asarray(l, float), np.asarray(u, float)  # noqa: E741
    return QProblem(sp.csc_matrix(P), np.asarray(q, float), A, b, sp.csc_matrix(C), l, u)


def _solve(qp: QProblem, **kw):
    return solve_banded(qp.P, qp.q, qp.C, qp.l, qp.u, **kw)


def _random_qp(
    seed: int, n: int = 80, m: int = 240, kind: str = "pd", two_sided: float = 0.3, eq: float = 0
):
    """A banded QP feasible by construction: local rows through a random point ``xf`` with
    non-negative slacks (a third of them zero, so rows are active at the optimum); a fraction
    ``eq`` of the rows are equalities ``l = u = C xf``."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(2.0, 3.0, n)
    o = rng.uniform(-0.5, 0.5, n - 1)
    if kind == "psd":  # some variables without curvature, no coupling
        d[rng.random(n) < 0.3] = 0.0
        o[:] = 0.0
    elif kind == "lp":
        d[:] = 0.0
        o[:] = 0.0
    P = sp.diags([o, d, o], [-1, 0, 1])
    q = 10.0 * rng.normal(size=n)
    j0 = rng.integers(0, n - 3, m)
    rows = np.repeat(np.arange(m), 3)
    cols = (j0[:, None] + np.arange(3)).ravel()
    keep = rng.random(3 * m) < 0.8
    keep[::3] = True  # no empty rows
    C = sp.csr_matrix((rng.normal(size=keep.sum()), (rows[keep], cols[keep])), shape=(m, n))
    xf = rng.normal(size=n)
    Cx = C @ xf
    slack = rng.exponential(1.0, m) * (rng.random(m) > 0.3)
    l = np.full(m, -np.inf)  # noqa: E741
    u = Cx + slack
    two = rng.random(m) < two_sided
    l[two] = Cx[two] - rng.exponential(1.0, two.sum()) * (rng.random(two.sum()) > 0.3)
    low = ~two & (rng.random(m) < 0.3)  # some rows bounded from below only
    l[low], u[low] = Cx[low] - slack[low], np.inf
    e = rng.random(m) < eq
    l[e] = u[e] = Cx[e]
    if kind != "pd":  # a box keeps the flat directions bounded
        C = sp.vstack([C, sp.eye(n)])
        l, u = np.r_[l, xf - 5.0], np.r_[u, xf + 5.0]  # noqa: E741
    return _qp(P, q, C, l, u)


def _assert_matches_clarabel(qp: QProblem, x_tol: float | None):
    ok, x, it, status = _solve(qp)
    assert ok and status == "solved", status
    okc, xc, _, stc = clarabel_solve(qp)
    assert okc, stc
    fc = qp.objective(xc)
    assert abs(qp.objective(x) - fc) <= 1e-7 * max(1.0, abs(fc))
    assert max(qp.residuals(x)) <= TOL
    if x_tol is not None:
        assert np.max(np.abs(x - xc)) <= x_tol
    return x, it


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("kind", ["pd", "psd", "lp"])
def test_random_banded_qps_match_clarabel(seed, kind):
    qp = _random_qp(seed, n=60 + 20 * seed, m=180 + 60 * seed, kind=kind)
    # strictly convex: the minimiser is unique and must agree; otherwise only the objective
    _assert_matches_clarabel(qp, 1e-5 if kind == "pd" else None)


def test_band_map_assembles_the_normal_matrix():
    qp = _random_qp(3, n=40, m=120)
    G, _, _, _ = _one_sided(sp.csr_matrix(qp.C, copy=True), qp.l, qp.u, TOL)
    G.sort_indices()
    n, k = qp.n, 2  # rows span at most 3 neighbouring columns
    w = np.random.default_rng(0).uniform(0.1, 10.0, G.shape[0])
    band = (_band_map(G, n, k).T @ w).reshape(k + 1, n, order="F")
    dense = (G.T @ sp.diags(w) @ G).toarray()
    for d in range(k + 1):  # lower band storage: band[d, j] = A[j + d, j]
        np.testing.assert_allclose(band[d, : n - d], np.diagonal(dense, -d), atol=1e-12)


def test_two_sided_rows_active_at_either_side():
    """Separable: ``x = clip(-q / d, l, u)`` with two-sided rows ``l <= x_i <= u``, the free
    minimiser alternately below and above its box (plus loose coupling rows)."""
    n = 40
    rng = np.random.default_rng(2)
    d = rng.uniform(1.0, 3.0, n)
    free = np.where(np.arange(n) % 2 == 0, -2.0, 2.0) + rng.normal(0, 0.1, n)
    free[::5] = 0.0  # some inside their box
    l, u = -np.ones(n), np.ones(n)  # noqa: E741
    B = sp.diags([np.ones(n), -np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    C = sp.vstack([sp.eye(n), B])
    qp = _qp(
        sp.diags(d), -d * free, C, np.r_[l, -np.full(n - 1, 5.0)], np.r_[u, np.full(n - 1, 5.0)]
    )
    x, _ = _assert_matches_clarabel(qp, 1e-6)
    np.testing.assert_allclose(x, np.clip(free, l, u), atol=1e-7)


def test_equality_like_rows_and_dropped_rows():
    """``l == u`` rows, rows infinite on both sides and empty rows are handled."""
    qp = _random_qp(4, n=60, m=180, eq=0.05)
    assert np.sum(qp.l == qp.u) >= 5
    C = qp.C.tocsr()
    m = C.shape[0]
    l, u = qp.l.copy(), qp.u.copy()  # noqa: E741
    free = np.arange(5, m, 23)
    l[free], u[free] = -np.inf, np.inf
    C = sp.vstack([C, sp.csr_matrix((1, qp.n))])  # an empty row with 0 in [-1, 1]
    qp = _qp(qp.P, qp.q, C, np.r_[l, -1.0], np.r_[u, 1.0])
    _assert_matches_clarabel(qp, 1e-5)


def test_original_variable_order_is_returned():
    qp = _random_qp(5, n=70, m=200)
    perm = np.random.default_rng(1).permutation(qp.n)
    shuffled = _qp(qp.P[perm][:, perm], qp.q[perm], qp.C[:, perm], qp.l, qp.u)
    ok, x, _, _ = _solve(qp)
    ok2, x2, _, _ = _solve(shuffled)
    assert ok and ok2
    np.testing.assert_allclose(x2, x[perm], atol=1e-6)


# --- real PWB problems ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def corridor():
    w = world_from_dict(corridor_world(70))
    dec = decompose(w, "merged", w.clearance)
    cells, _ = graph_route(
        dec, w.start.xy, w.goal.xy, dec.locate(w.start.xy), dec.locate(w.goal.xy)
    )
    return w, make_corridor(dec, cells)


def _pwb(w, cor, per_cell, **kw):
    return build_pwb(cor, w.start.xy, w.goal.xy, w.lam, per_cell, w.start.yaw, w.goal.yaw, **kw)


def test_pwb_problem_matches_clarabel(corridor):
    w, cor = corridor
    qp = _pwb(w, cor, 2).qp
    assert qp.n > 300 and qp.n_in > 1000
    _, it = _assert_matches_clarabel(qp, 1e-4)  # the path is nearly flat along some directions
    assert it <= 30


def test_curvature_variant_matches_clarabel(corridor):
    """The curvature variant appends per-segment variables at the end of the vector (an arrow
    in the natural order); the reverse Cuthill-McKee order keeps the band narrow. Its linear
    form (the norm bound as 8-gon rows; the banded method takes no cones)."""
    w, cor = corridor
    plain = _pwb(w, cor, 2)
    ok, x, _, _ = _solve(plain.qp)
    assert ok
    D, ell0 = chord_terms(plain.control_points(x), w.robot.kappa_max)
    curv = {"dir": D, "ell0": ell0, "kappa": w.robot.kappa_max, "penalty": 1e3, "sides": 8}
    qp = _pwb(w, cor, 2, curvature=curv).qp
    assert qp.n_cones == 0
    assert _solve(qp, max_bandwidth=12)[3] == "solved"
    _assert_matches_clarabel(qp, None)


def test_infeasible_pwb_problem_is_not_solved(corridor):
    """One segment per cell cannot follow both headings here (Clarabel: PrimalInfeasible)."""
    w, cor = corridor
    qp = _pwb(w, cor, 1).qp
    assert not clarabel_solve(qp)[0]
    ok, x, _, status = _solve(qp)
    assert not ok and x is None and status != "solved"


# --- honest failures -----------------------------------------------------------------------


def test_bandwidth_above_the_limit_is_refused():
    qp = _random_qp(0, n=100, m=200)
    C = sp.vstack([qp.C, sp.csr_matrix(np.ones((1, qp.n)))])  # one row over every variable
    ok, x, it, status = solve_banded(qp.P, qp.q, C, np.r_[qp.l, -1e3], np.r_[qp.u, 1e3])
    assert (ok, x, it, status) == (False, None, 0, "bandwidth")
    assert solve_banded(qp.P, qp.q, C, np.r_[qp.l, -1e3], np.r_[qp.u, 1e3], max_bandwidth=100)[0]


@pytest.mark.parametrize("gap", [1e-6, 1e-3, 1.0])
@pytest.mark.parametrize("kind", ["pd", "lp"])
def test_infeasible_problems_are_never_solved(gap, kind):
    """A row copied with its bound moved past the other side: no point satisfies both."""
    qp = _random_qp(7, n=120, m=360, kind=kind)
    i = int(np.flatnonzero(np.isfinite(qp.u))[0])
    C = sp.vstack([qp.C, qp.C.tocsr()[i]])
    l, u = np.r_[qp.l, qp.u[i] + gap], np.r_[qp.u, np.inf]  # noqa: E741
    ok, x, it, status = solve_banded(qp.P, qp.q, C, l, u)
    assert not ok and x is None and status != "solved"
    assert it < 60  # recognised (certificate or stalled primal residual) well before max_iter


def test_trivially_infeasible_bounds():
    P, q, C = sp.eye(3), np.zeros(3), sp.eye(3)
    assert solve_banded(P, q, C, [0, 2, 0], [1, 1, 1])[3] == "infeasible?"  # l > u
    E = sp.csr_matrix((1, 3))
    assert solve_banded(P, q, E, [1.0], [2.0])[3] == "infeasible?"  # 0 in [1, 2]


@pytest.mark.parametrize(
    "P, q, C, l, u",
    [
        # P = 0, q pushes x0 to -inf, only x1 is constrained
        (np.zeros((4, 4)), [1.0, 0, 0, 0], np.eye(4)[1:2], [0.0], [1.0]),
        # P = 0, x0 bounded only from above, q pulls it down
        (np.zeros((4, 4)), [1.0, 0, 0, 0], np.eye(4)[:1], [-np.inf], [0.0]),
        # flat in x0 and x1, q descends along x0 + x1 while only x0 - x1 is bounded
        (np.diag([0, 0, 1.0, 1]), [-1.0, -1, 0, 0], [[1.0, -1, 0, 0]], [-1.0], [1.0]),
    ],
)
def test_unbounded_below_is_not_solved(P, q, C, l, u):  # noqa: E741
    ok, x, _, status = solve_banded(
        sp.csc_matrix(P), np.array(q), sp.csc_matrix(np.array(C)), np.array(l), np.array(u)
    )
    assert not ok and x is None and status == "unbounded?"


def test_unconstrained_problems():
    none, e = sp.csr_matrix((0, 2)), np.zeros(0)
    ok, x, _, _ = solve_banded(sp.diags([2.0, 4.0]), np.array([2.0, -4.0]), none, e, e)
    assert ok
    np.testing.assert_allclose(x, [-1.0, 1.0])
    singular = solve_banded(sp.diags([0.0, 1.0]), np.array([1.0, 0.0]), none, e, e)
    assert not singular[0] and singular[3] == "unbounded?"


def test_non_finite_data_is_refused():
    P, C = sp.eye(2), sp.eye(2)
    assert solve_banded(P, np.array([np.nan, 0.0]), C, -np.ones(2), np.ones(2))[3] == "numerical"
    assert solve_banded(P, np.zeros(2), C, [np.nan, 0.0], np.ones(2))[3] == "numerical"
