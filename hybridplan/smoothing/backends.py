"""The QP solvers behind :func:`hybridplan.smoothing.qp.solve_qp`, one adapter each, and the
screened solve (a working set of rows that grows until no other row is violated).

Every adapter returns ``(ok, x, iterations, status)``; ``ok`` is the solver's word only:
:func:`~hybridplan.smoothing.qp.solve_qp` checks the residuals itself.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .qproblem import QProblem

__all__ = [
    "proxsuite_solve",
    "clarabel_solve",
    "clarabel_data",
    "banded_solve",
    "screened_solve",
    "as_dense",
    "SCREEN_MAX_ROUNDS",
    "SCREEN_MAX_ROWS",
]


def proxsuite_solve(prob: QProblem, eps: float, x0: np.ndarray | None, dense: bool):
    """ProxSuite (dense or sparse backend) on the whole problem at ``eps_abs``, warm-started at
    ``x0`` when given; returns ``(ok, x, iterations, status)``."""
    import proxsuite

    n, n_eq, n_in = prob.n, prob.n_eq, prob.n_in
    if dense:
        qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        args = [as_dense(prob.P), prob.q]
        A = as_dense(prob.A) if n_eq else None
        C = as_dense(prob.C) if n_in else None
    else:
        qp = proxsuite.proxqp.sparse.QP(n, n_eq, n_in)
        args = [sp.csc_matrix(prob.P), prob.q]
        A = sp.csc_matrix(prob.A) if n_eq else None
        C = sp.csc_matrix(prob.C) if n_in else None
    qp.settings.eps_abs = eps
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 4_000
    # inner iterations per outer one, as in the screened rounds (ProxSuite's default 1 500
    # lets a problem it cannot decide run for seconds; the 91 full solves of the 195 snapshot
    # cases take at most 20 inner iterations in all)
    qp.settings.max_iter_in = MAX_ITER_IN
    qp.settings.verbose = False
    if x0 is not None:
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
    qp.init(
        *args, A, prob.b if n_eq else None, C, prob.l if n_in else None, prob.u if n_in else None
    )
    if x0 is not None:
        qp.solve(x0, None, None)
    else:
        qp.solve()
    st = qp.results.info.status
    ok = st == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    return ok, np.array(qp.results.x), int(qp.results.info.iter), str(st).split(".")[-1]


#: ProxSuite's outer and inner iterations in one round of the screened solve. The screened
#: solves of the bundled worlds take 10 to 100 outer iterations; ProxSuite's defaults (1 500
#: inner per outer, here 4 000 outer) let a working set it does not recognise as infeasible
#: run for 18 s on a 30-variable QP of a random heading world, which the full solve and the
#: LP then settle in milliseconds. Past these limits the round counts as failed and the full
#: problem is solved.
SCREEN_MAX_ITER = 1_000
MAX_ITER_IN = 50

#: Rounds of the screened solve before it gives way to the full problem.
SCREEN_MAX_ROUNDS = 8

#: The screened solve runs only while its working set has at most this many rows: ProxSuite
#: dense without a preconditioner slows down past that (measured on the paper's cell
#: corridors: 430 working rows took 35 ms against 21 ms for the full sparse solve).
SCREEN_MAX_ROWS = 160


def as_dense(M) -> np.ndarray:
    """``M`` as a dense float array (a sparse matrix is expanded)."""
    return M.toarray() if sp.issparse(M) else np.asarray(M, dtype=float)


def screened_solve(
    prob: QProblem,
    eps: float,
    x0: np.ndarray | None,
    working: np.ndarray,
    tol: float,
    solver: str = "proxsuite",
    refine: bool = True,
):
    """Solve ``prob`` on a working set of rows that grows until no other row is violated.

    Each round is a ProxSuite dense solve (no preconditioner, warm-started from the last round)
    of the rows in the set, or with ``solver="clarabel"`` a Clarabel solve of them and of all
    the cones; then the rows the answer violates by more than ``tol / 10`` join it.
    A point that is optimal for a subset of the rows and satisfies all of them is optimal for
    the whole problem, so the answer is the same as the full solve's; it is only faster, since
    a PWB optimum touches a few percent of its rows. Returns ``(status, x, iterations,
    rounds, rows)`` with status ``"solved"``, ``"infeasible"`` (a subset is: so is the whole)
    or ``"failed"`` (the caller then solves the full problem). ``refine``: Clarabel's
    iterative refinement (:func:`clarabel_solve`).
    """
    if solver == "clarabel":
        return screened_clarabel_solve(prob, working, tol, refine)
    import proxsuite

    Pd, Cd = as_dense(prob.P), as_dense(prob.C)
    n, m = prob.n, prob.n_in
    inW = np.zeros(m, dtype=bool)
    inW[np.asarray(working, dtype=int)] = True
    x = x0
    iters = 0
    for rounds in range(1, SCREEN_MAX_ROUNDS + 1):
        W = np.flatnonzero(inW)
        qp = proxsuite.proxqp.dense.QP(n, 0, len(W))
        qp.settings.eps_abs = eps
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = SCREEN_MAX_ITER
        qp.settings.max_iter_in = MAX_ITER_IN
        qp.settings.verbose = False
        # measured on the bundled worlds: 1e-2 took 10 to 40 % fewer iterations than the default
        # 1e-1, and 1e-3 another 12 % fewer (90 against 103 in all)
        qp.settings.default_mu_in = 1e-3
        if x is not None:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
        k = len(W) > 0
        qp.init(
            Pd,
            prob.q,
            None,
            None,
            Cd[W] if k else None,
            prob.l[W] if k else None,
            prob.u[W] if k else None,
            compute_preconditioner=False,
        )
        qp.solve(x, None, None) if x is not None else qp.solve()
        iters += int(qp.results.info.iter)
        st = qp.results.info.status
        if st == proxsuite.proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE:
            return "infeasible", None, iters, rounds, len(W)
        if st != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            return "failed", None, iters, rounds, len(W)
        x = np.array(qp.results.x)
        if not np.all(np.isfinite(x)):
            return "failed", None, iters, rounds, len(W)
        Cx = Cd @ x
        new = (np.maximum(Cx - prob.u, prob.l - Cx) > 0.1 * tol) & ~inW
        if not new.any():
            return "solved", x, iters, rounds, len(W)
        inW |= new
        if inW.sum() > SCREEN_MAX_ROWS:
            return "failed", x, iters, rounds, int(inW.sum())
    return "failed", x, iters, SCREEN_MAX_ROUNDS, int(inW.sum())


def screened_clarabel_solve(prob: QProblem, working: np.ndarray, tol: float, refine: bool = True):
    """:func:`screened_solve` with Clarabel rounds (every cone in each; no row limit). Measured on
    the curvature programs of the bundled worlds, started from the previous iterate: one
    round with 45 to 50 % of the rows, 20 to 35 % faster than the full solve."""
    C = sp.csr_matrix(prob.C)
    inW = np.zeros(prob.n_in, dtype=bool)
    inW[np.asarray(working, dtype=int)] = True
    iters = 0
    for rounds in range(1, SCREEN_MAX_ROUNDS + 1):
        W = np.flatnonzero(inW)
        sub = QProblem(
            P=prob.P,
            q=prob.q,
            A=prob.A,
            b=prob.b,
            C=C[W],
            l=prob.l[W],
            u=prob.u[W],
            K=prob.K,
            k=prob.k,
        )
        ok, x, it, st = clarabel_solve(sub, refine)
        iters += it
        if not ok or x is None or not np.all(np.isfinite(x)):
            infeasible = "Infeasible" in st and "Dual" not in st
            return ("infeasible" if infeasible else "failed"), None, iters, rounds, len(W)
        Cx = C @ x
        new = (np.maximum(Cx - prob.u, prob.l - Cx) > 0.1 * tol) & ~inW
        if not new.any():
            return "solved", x, iters, rounds, len(W)
        inW |= new
    return "failed", None, iters, SCREEN_MAX_ROUNDS, int(inW.sum())


def banded_solve(prob: QProblem, tol: float):
    """The banded interior-point method of :mod:`.banded`; returns ``(ok, x, it, status)``."""
    from .banded import solve_banded

    return solve_banded(prob.P, prob.q, prob.C, prob.l, prob.u, tol=min(tol, 1e-9))


def _rows(M: sp.csr_matrix, rows: np.ndarray, sign: float):
    """``(data, indices, counts)`` of the rows ``rows`` of the canonical CSR matrix ``M``, the
    data times ``sign`` (what ``sign * M[rows]`` holds, in the same order)."""
    start, end = M.indptr[rows], M.indptr[rows + 1]
    counts = end - start
    pos = np.repeat(start - (np.cumsum(counts) - counts), counts) + np.arange(counts.sum())
    data = M.data[pos]
    return (data if sign > 0 else -data), M.indices[pos], counts


def clarabel_data(prob: QProblem):
    """Clarabel's ``(P, A)`` of ``prob``: the upper triangle of ``P`` and the rows ``[A; C_u;
    -C_l; -K]`` (``C_u``, ``C_l`` the rows of ``C`` with a finite upper, lower bound), both
    CSC. Assembled from the blocks' arrays; the same arrays as
    ``sp.triu(P).tocsc()`` and ``sp.vstack([A, C[fin_u], -C[fin_l], -K]).tocsc()`` (whose
    scipy calls cost as much as Clarabel's solve on the curvature programs), which are used
    when a block is not a canonical sparse matrix."""
    fin_u, fin_l = np.isfinite(prob.u), np.isfinite(prob.l)
    parts = [prob.A, prob.C] + ([prob.K] if prob.n_cones else [])
    if not all(sp.issparse(m) and m.has_canonical_format for m in parts) or not (
        sp.issparse(prob.P) and prob.P.format == "csc" and prob.P.has_canonical_format
    ):
        return _clarabel_data_reference(prob, fin_u, fin_l)
    P = prob.P
    n = P.shape[1]
    col = np.repeat(np.arange(n), np.diff(P.indptr))
    keep = P.indices <= col
    Pu = sp.csc_matrix(
        (
            P.data[keep],
            P.indices[keep],
            np.concatenate([[0], np.cumsum(np.bincount(col[keep], minlength=n))]),
        ),
        shape=P.shape,
    )
    blocks = [(sp.csr_matrix(prob.A), None, 1.0), (sp.csr_matrix(prob.C), fin_u, 1.0)]
    blocks.append((blocks[1][0], fin_l, -1.0))
    if prob.n_cones:  # Clarabel's s = b - A x in the cone: A = -K, b = k
        blocks.append((sp.csr_matrix(prob.K), None, -1.0))
    data, indices, counts = [], [], []
    for M, mask, sign in blocks:
        rows = np.arange(M.shape[0]) if mask is None else np.flatnonzero(mask)
        d, i, c = _rows(M, rows, sign)
        data.append(d)
        indices.append(i)
        counts.append(c)
    counts = np.concatenate(counts)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    A = sp.csr_matrix((np.concatenate(data), np.concatenate(indices), indptr), (len(counts), n))
    return Pu, A.tocsc()


def _clarabel_data_reference(prob: QProblem, fin_u: np.ndarray, fin_l: np.ndarray):
    """:func:`clarabel_data` by scipy's own calls (any block format)."""
    C = sp.csr_matrix(prob.C)
    blocks = [prob.A, C[fin_u], -C[fin_l]]
    if prob.n_cones:
        blocks.append(-prob.K)
    return sp.triu(sp.csc_matrix(prob.P)).tocsc(), sp.vstack(blocks).tocsc()


def clarabel_solve(prob: QProblem, refine: bool = True):
    """Clarabel on the whole problem (cones included), relative gap 1e-9, feasibility 1e-10;
    returns ``(ok, x, iterations, status)``. Without ``refine``, no iterative refinement of
    the linear systems' solutions (measured on the screened cubic curvature programs of
    narrow_passage, office, parking and random-heading worlds 0, 4 and 7: at most one
    iteration more, the same optima to 1e-9 relative, a third less time)."""
    import clarabel

    fin_u = np.isfinite(prob.u)
    fin_l = np.isfinite(prob.l)
    rhs = [prob.b, prob.u[fin_u], -prob.l[fin_l]]
    if prob.n_cones:  # Clarabel's s = b - A x in the cone: A = -K, b = k
        rhs.append(prob.k)
    Pu, Aall = clarabel_data(prob)
    ball = np.concatenate(rhs)
    cones = []
    if prob.n_eq:
        cones.append(clarabel.ZeroConeT(prob.n_eq))
    n_nn = int(fin_u.sum() + fin_l.sum())
    if n_nn:
        cones.append(clarabel.NonnegativeConeT(n_nn))
    cones += [clarabel.SecondOrderConeT(3)] * prob.n_cones
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.tol_gap_abs = s.tol_gap_rel = 1e-9  # a relative gap: the objective grows with the size
    s.tol_feas = 1e-10
    if not refine:
        s.iterative_refinement_enable = False
    solver = clarabel.DefaultSolver(Pu, prob.q, Aall, ball, cones, s)
    sol = solver.solve()
    ok = str(sol.status) in ("Solved", "AlmostSolved", "SolverStatus.Solved")
    return ok, np.array(sol.x) if ok else None, int(sol.iterations), str(sol.status)
