"""A small QP layer: problem/solution values and a trusted ProxSuite solve.

Problems are ``min 1/2 x^T P x + q^T x  s.t.  A x = b,  l <= C x <= u`` with sparse matrices
(named as in the maths). ProxSuite's verdict is never trusted alone: a solution is accepted
only when its residuals are checked here, and an infeasible verdict is confirmed by an LP
(HiGHS) before it is reported. When ProxSuite fails on a problem the LP shows feasible, the
interior-point solver Clarabel is tried. Small problems are solved on a growing working set of
rows (:func:`_screened`); large ones by the banded interior-point method of :mod:`.banded`,
whose cost is linear in the length of the corridor.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import SmoothingError

__all__ = [
    "QProblem",
    "QSolution",
    "solve_qp",
    "lp_feasible",
    "DENSE_MAX_VARIABLES",
    "PROXSUITE_MAX_VARIABLES",
]

#: Up to this many variables a *full* solve uses the dense ProxSuite backend. Measured on the
#: PWB QPs of the bundled worlds with all their rows (48 to 72 variables, 195 to 334 rows, 2
#: cores, one thread): sparse 1.4 to 3.0 ms against dense 1.9 to 4.0 ms, so "auto" picks sparse
#: for full solves; the screened solve (a few dozen rows, see :func:`_screened`) is dense.
DENSE_MAX_VARIABLES = 0

#: Above this many variables "auto" solves with Clarabel first. Measured on the cell-corridor
#: PWB QPs (scripts/bench.py): at 410 variables ProxSuite sparse took 531 ms against Clarabel's
#: 6.4 ms, at 4130 variables 7.1 s against 71 ms, and at 41 000 ProxSuite did not finish in
#: 120 s (Clarabel 0.84 s); on large feasible problems ProxSuite also answered
#: PRIMAL_INFEASIBLE. Below it (the region corridors: 38 to 72 variables) the screened
#: ProxSuite solve takes 0.4 to 0.9 ms.
PROXSUITE_MAX_VARIABLES = 200

#: From this many variables "auto" solves with the banded interior-point method of
#: :mod:`.banded` first (Clarabel as the fallback). Measured on the cell-corridor PWB QPs (2
#: segments per cell, best of 7): 410 variables 4.8 ms against Clarabel's 5.5 ms, 4178: 19 ms
#: against 63 ms, 42 002: 0.24 s against 1.04 s; on the bundled worlds' curvature QPs (78 to
#: 146 variables) Clarabel is faster (2.7 to 4.5 ms against 4.5 to 5.4 ms).
BANDED_MIN_VARIABLES = 400


@dataclass(frozen=True, eq=False)
class QProblem:
    """``min 1/2 x'Px + q'x`` s.t. ``A x = b`` and ``l <= C x <= u``.

    ``P`` and ``C`` are sparse CSC matrices, or dense arrays for small problems (the dense
    ProxSuite backend takes them as they are); ``A`` is sparse. Optionally, second-order cones
    ``K x + k``: every consecutive triple ``(t, v1, v2)`` of its rows has ``|(v1, v2)| <= t``
    (only Clarabel takes them)."""

    P: sp.csc_matrix | np.ndarray
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    C: sp.csc_matrix | np.ndarray
    l: np.ndarray  # noqa: E741
    u: np.ndarray
    K: sp.csr_matrix | None = None
    k: np.ndarray | None = None
    build_time: float = 0.0

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return self.P.shape[0]

    @property
    def n_eq(self) -> int:
        """Number of equality rows."""
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        """Number of inequality rows."""
        return self.C.shape[0]

    @property
    def n_cones(self) -> int:
        """Number of second-order cones (of dimension 3)."""
        return 0 if self.K is None else self.K.shape[0] // 3

    def sizes(self) -> dict[str, int]:
        """``n_variables``, ``n_constraints``, ``n_equalities``, ``n_inequalities`` (and
        ``n_cones`` when there are cones)."""
        out = {
            "n_variables": self.n,
            "n_constraints": self.n_eq + self.n_in + self.n_cones,
            "n_equalities": self.n_eq,
            "n_inequalities": self.n_in,
        }
        if self.n_cones:
            out["n_cones"] = self.n_cones
        return out

    def residuals(self, x: np.ndarray) -> tuple[float, float]:
        """Largest equality and inequality violations at ``x`` (the cones count as
        inequalities: ``|v| - t``)."""
        req = float(np.max(np.abs(self.A @ x - self.b))) if self.n_eq else 0.0
        Cx = self.C @ x
        rin = float(np.max(np.maximum(Cx - self.u, self.l - Cx), initial=0.0)) if self.n_in else 0.0
        if self.n_cones:
            tv = (self.K @ x + self.k).reshape(-1, 3)
            rin = max(rin, float(np.max(np.hypot(tv[:, 1], tv[:, 2]) - tv[:, 0], initial=0.0)))
        return req, rin

    def objective(self, x: np.ndarray) -> float:
        """Value of ``1/2 x'Px + q'x``."""
        return float(0.5 * x @ (self.P @ x) + self.q @ x)


@dataclass(frozen=True, eq=False)
class QSolution:
    """Outcome of :func:`solve_qp`.

    Attributes
    ----------
    found : bool
        True when ``x`` is a verified optimum (residuals within tolerance).
    status : str
        ``"solved"``, ``"infeasible"`` (confirmed by the LP) or ``"failed"``.
    solver : str
        The backend that produced ``x`` (``"proxsuite-screened"``, ``"proxsuite-dense"``,
        ``"proxsuite-sparse"``, ``"clarabel"``, ``"banded"``).
    solve_time : float
        Wall time of the solve [s].
    """

    found: bool
    status: str
    x: np.ndarray | None
    solver: str
    solve_time: float
    iterations: int = 0
    info: dict = field(default_factory=dict)


def _proxsuite(prob: QProblem, eps: float, x0: np.ndarray | None, dense: bool):
    import proxsuite

    n, n_eq, n_in = prob.n, prob.n_eq, prob.n_in
    if dense:
        qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        args = [_dense(prob.P), prob.q]
        A = _dense(prob.A) if n_eq else None
        C = _dense(prob.C) if n_in else None
    else:
        qp = proxsuite.proxqp.sparse.QP(n, n_eq, n_in)
        args = [sp.csc_matrix(prob.P), prob.q]
        A = sp.csc_matrix(prob.A) if n_eq else None
        C = sp.csc_matrix(prob.C) if n_in else None
    qp.settings.eps_abs = eps
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 4_000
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


#: Rounds of the screened solve before it gives way to the full problem.
SCREEN_MAX_ROUNDS = 8

#: The screened solve runs only while its working set has at most this many rows: ProxSuite
#: dense without a preconditioner slows down past that (measured on the paper's cell
#: corridors: 430 working rows took 35 ms against 21 ms for the full sparse solve).
SCREEN_MAX_ROWS = 160


def _dense(M) -> np.ndarray:
    return M.toarray() if sp.issparse(M) else np.asarray(M, dtype=float)


def _screened(
    prob: QProblem,
    eps: float,
    x0: np.ndarray | None,
    working: np.ndarray,
    tol: float,
    solver: str = "proxsuite",
):
    """Solve ``prob`` on a working set of rows that grows until no other row is violated.

    Each round is a ProxSuite dense solve (no preconditioner, warm-started from the last round)
    of the rows in the set, or with ``solver="clarabel"`` a Clarabel solve of them and of all
    the cones; then the rows the answer violates by more than ``tol / 10`` join it.
    A point that is optimal for a subset of the rows and satisfies all of them is optimal for
    the whole problem, so the answer is the same as the full solve's; it is only faster, since
    a PWB optimum touches a few percent of its rows. Returns ``(status, x, iterations,
    rounds, rows)`` with status ``"solved"``, ``"infeasible"`` (a subset is: so is the whole)
    or ``"failed"`` (the caller then solves the full problem).
    """
    if solver == "clarabel":
        return _screened_clarabel(prob, working, tol)
    import proxsuite

    Pd, Cd = _dense(prob.P), _dense(prob.C)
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
        qp.settings.max_iter = 4_000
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


def _screened_clarabel(prob: QProblem, working: np.ndarray, tol: float):
    """:func:`_screened` with Clarabel rounds (every cone in each; no row limit). Measured on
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
        ok, x, it, st = _clarabel(sub)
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


def _banded(prob: QProblem, tol: float):
    from .banded import solve_banded

    return solve_banded(prob.P, prob.q, prob.C, prob.l, prob.u, tol=min(tol, 1e-9))


def _clarabel(prob: QProblem):
    import clarabel

    fin_u = np.isfinite(prob.u)
    fin_l = np.isfinite(prob.l)
    C = sp.csr_matrix(prob.C)
    blocks = [prob.A, C[fin_u], -C[fin_l]]
    rhs = [prob.b, prob.u[fin_u], -prob.l[fin_l]]
    if prob.n_cones:  # Clarabel's s = b - A x in the cone: A = -K, b = k
        blocks.append(-prob.K)
        rhs.append(prob.k)
    Aall = sp.vstack(blocks).tocsc()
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
    solver = clarabel.DefaultSolver(
        sp.triu(sp.csc_matrix(prob.P)).tocsc(), prob.q, Aall, ball, cones, s
    )
    sol = solver.solve()
    ok = str(sol.status) in ("Solved", "AlmostSolved", "SolverStatus.Solved")
    return ok, np.array(sol.x) if ok else None, int(sol.iterations), str(sol.status)


def lp_feasible(prob: QProblem, tol: float = 1e-9) -> bool:
    """True when the linear constraints of ``prob`` admit a point (LP with HiGHS, zero
    objective). Cones are left out: False then still proves the problem infeasible."""
    from scipy.optimize import linprog

    fin_u, fin_l = np.isfinite(prob.u), np.isfinite(prob.l)
    C = sp.csr_matrix(prob.C)
    A_ub = sp.vstack([C[fin_u], -C[fin_l]]).tocsr()
    b_ub = np.concatenate([prob.u[fin_u], -prob.l[fin_l]]) + tol
    res = linprog(
        np.zeros(prob.n),
        A_ub=A_ub if A_ub.shape[0] else None,
        b_ub=b_ub if A_ub.shape[0] else None,
        A_eq=prob.A if prob.n_eq else None,
        b_eq=prob.b if prob.n_eq else None,
        bounds=[(None, None)] * prob.n,
        method="highs",
    )
    return res.status == 0


def _snap(x: np.ndarray) -> np.ndarray:
    """Round to 1e-10: the solvers' last-ulp noise differs between runs; the snapped solution is
    reproducible (same input, same bytes) and still checked against the residual tolerance."""
    return np.round(x, 10)


def _set_threads() -> None:
    # Small QPs run several times faster on one thread than on two competing ones.
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def solve_qp(
    prob: QProblem,
    eps: float = 1e-9,
    x0: np.ndarray | None = None,
    tol: float = 1e-7,
    backend: str = "auto",
    working: np.ndarray | None = None,
) -> QSolution:
    """Solve ``prob`` and verify the answer (residuals checked here, never the solver's word).

    Parameters
    ----------
    prob : QProblem
    eps : float
        ProxSuite ``eps_abs`` (its default 1e-5 is lax).
    x0 : numpy.ndarray, optional
        Warm start (ProxSuite).
    tol : float
        Largest residual accepted in the independent check.
    backend : {"auto", "dense", "sparse", "clarabel", "banded"}
        "auto": ProxSuite (sparse, see :data:`DENSE_MAX_VARIABLES`) up to
        :data:`PROXSUITE_MAX_VARIABLES` variables with Clarabel as fallback; above, Clarabel
        then the banded interior-point method (:mod:`.banded`), or the banded method first
        from :data:`BANDED_MIN_VARIABLES` variables; "dense"/"sparse": that ProxSuite backend,
        Clarabel as fallback; "clarabel": only it; "banded": it, then Clarabel.
    working : numpy.ndarray, optional
        Row indices likely to be active (e.g. those near a guess). With ProxSuite ("auto" up
        to :data:`PROXSUITE_MAX_VARIABLES` variables, or "dense"), the problem is first solved
        on these rows, adding every violated row until none is (see :func:`_screened`); the
        optimum is the full problem's. If that does not succeed, the full problem is solved.

    Returns
    -------
    QSolution
        ``found`` only for a verified optimum; ``status "infeasible"`` only when an LP (HiGHS)
        confirms that no point satisfies the constraints (or a bound has ``l > u``).
    """
    _set_threads()
    t0 = time.perf_counter()
    tried: dict[str, str] = {}
    if backend not in ("auto", "dense", "sparse", "clarabel", "banded"):
        raise SmoothingError(
            f"unknown QP backend {backend!r}; valid: auto, dense, sparse, clarabel, banded"
        )
    if prob.n_in and np.any(prob.l > prob.u + tol):  # trivially infeasible rows
        return QSolution(
            False,
            "infeasible",
            None,
            "bounds",
            time.perf_counter() - t0,
            0,
            {"tried": {"bounds": "l > u"}},
        )
    prox = "dense" if prob.n <= DENSE_MAX_VARIABLES else "sparse"
    if backend == "auto":
        if prob.n <= PROXSUITE_MAX_VARIABLES:
            order = [prox, "clarabel"]
        elif prob.n < BANDED_MIN_VARIABLES or prob.n_eq:
            order = ["clarabel", "banded"] if not prob.n_eq else ["clarabel", prox]
        else:
            order = ["banded", "clarabel"]
    elif backend == "clarabel":
        order = ["clarabel"]
    elif backend == "banded":
        order = ["banded", "clarabel"]
    else:  # an explicit ProxSuite backend, with Clarabel as the fallback
        order = [backend, "clarabel"]
    confirmed_feasible = False
    if prob.n_cones:  # only Clarabel takes second-order cones
        order = ["clarabel"]
    screen = working is not None and prob.n_eq == 0
    if screen and order[0] == "clarabel" and (prob.n_cones or backend == "clarabel"):
        via = "clarabel"
    elif screen and order[0] in ("dense", "sparse") and len(working) <= SCREEN_MAX_ROWS:
        via = "proxsuite"
    else:
        via = None
    if via is not None:
        st, x, it, rounds, rows = _screened(prob, eps, x0, working, tol, via)
        tried[f"{via}-screened"] = f"{st} ({rounds} rounds, {rows} of {prob.n_in} rows)"
        if st == "solved":
            x = _snap(x)
            if max(prob.residuals(x)) <= tol:
                info = {"tried": tried, "rounds": rounds, "working_rows": rows}
                return QSolution(
                    True, "solved", x, f"{via}-screened", time.perf_counter() - t0, it, info
                )
        elif st == "infeasible" and not lp_feasible(prob):
            return QSolution(
                False,
                "infeasible",
                None,
                "highs-lp",
                time.perf_counter() - t0,
                0,
                {"tried": tried},
            )
        else:
            confirmed_feasible = st == "infeasible"  # the LP above found a point
    for k, which in enumerate(order):
        if k > 0 and not confirmed_feasible:  # the first backend failed: is there any point?
            if not lp_feasible(prob):
                return QSolution(
                    False,
                    "infeasible",
                    None,
                    "highs-lp",
                    time.perf_counter() - t0,
                    0,
                    {"tried": tried},
                )
            confirmed_feasible = True
        try:
            if which == "clarabel":
                ok, x, it, st = _clarabel(prob)
            elif which == "banded":
                ok, x, it, st = _banded(prob, tol)
            else:
                ok, x, it, st = _proxsuite(prob, eps, x0, dense=which == "dense")
        except Exception as e:  # noqa: BLE001 - the backends raise plain RuntimeError/ValueError
            raise SmoothingError(f"{which} failed: {e}") from e
        name = which if which in ("clarabel", "banded") else f"proxsuite-{which}"
        tried[name] = st
        if x is not None:
            x = _snap(x)
        if ok and x is not None and np.all(np.isfinite(x)) and max(prob.residuals(x)) <= tol:
            return QSolution(
                True, "solved", x, name, time.perf_counter() - t0, it, {"tried": tried}
            )
    if not confirmed_feasible and not lp_feasible(prob):
        return QSolution(
            False, "infeasible", None, "highs-lp", time.perf_counter() - t0, 0, {"tried": tried}
        )
    return QSolution(False, "failed", None, "none", time.perf_counter() - t0, 0, {"tried": tried})
