"""A small QP layer: a trusted solve of :class:`~.qproblem.QProblem` by ProxSuite and others.

Problems are ``min 1/2 x^T P x + q^T x  s.t.  A x = b,  l <= C x <= u`` with sparse matrices
(named as in the maths). ProxSuite's verdict is never trusted alone: a solution is accepted
only when its residuals are checked here, and an infeasible verdict is confirmed by an LP
(HiGHS) before it is reported. When ProxSuite fails on a problem the LP shows feasible, the
interior-point solver Clarabel is tried. Small problems are solved on a growing working set of
rows (:func:`~.backends.screened_solve`); large ones by the banded interior-point method of
:mod:`.banded`, whose cost is linear in the length of the corridor. The problem and solution
values live in :mod:`.qproblem`, the solver adapters in :mod:`.backends`.
"""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.sparse as sp

from ..errors import SmoothingError
from .backends import (
    SCREEN_MAX_ROWS,
    banded_solve,
    clarabel_solve,
    proxsuite_solve,
    screened_solve,
)
from .qproblem import QProblem, QSolution

__all__ = [
    "QProblem",
    "QSolution",
    "solve_qp",
    "lp_feasible",
    "DENSE_MAX_VARIABLES",
    "PROXSUITE_MAX_VARIABLES",
    "BANDED_MIN_VARIABLES",
]

#: Up to this many variables a *full* solve uses the dense ProxSuite backend. Measured on the
#: PWB QPs of the bundled worlds with all their rows (48 to 72 variables, 195 to 334 rows, 2
#: cores, one thread): sparse 1.4 to 3.0 ms against dense 1.9 to 4.0 ms, so "auto" picks sparse
#: for full solves; the screened solve (a few dozen rows, see
#: :func:`~.backends.screened_solve`) is dense.
DENSE_MAX_VARIABLES = 0

#: Above this many variables "auto" solves with Clarabel first. Measured on the cell-corridor
#: PWB QPs (scripts/bench/scaling.py): at 410 variables ProxSuite sparse took 531 ms against
#: Clarabel's 6.4 ms, at 4130 variables 7.1 s against 71 ms, and at 41 000 ProxSuite did not
#: finish in 120 s (Clarabel 0.84 s); on large feasible problems ProxSuite also answered
#: PRIMAL_INFEASIBLE. Below it (the region corridors: 38 to 72 variables) the screened
#: ProxSuite solve takes 0.4 to 0.9 ms.
PROXSUITE_MAX_VARIABLES = 200

#: From this many variables "auto" solves with the banded interior-point method of
#: :mod:`.banded` first (Clarabel as the fallback). Measured on the cell-corridor PWB QPs (2
#: segments per cell, best of 7): 410 variables 4.8 ms against Clarabel's 5.5 ms, 4178: 19 ms
#: against 63 ms, 42 002: 0.24 s against 1.04 s; on the bundled worlds' curvature QPs (78 to
#: 146 variables) Clarabel is faster (2.7 to 4.5 ms against 4.5 to 5.4 ms).
BANDED_MIN_VARIABLES = 400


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


def _infeasible(solver: str, t0: float, tried: dict) -> QSolution:
    """The "infeasible" outcome, proven by ``solver`` ("highs-lp" or "bounds")."""
    elapsed = time.perf_counter() - t0
    return QSolution(False, "infeasible", None, solver, elapsed, 0, {"tried": tried})


def _order(prob: QProblem, backend: str) -> list[str]:
    """The backends to try, in order (see :func:`solve_qp`)."""
    if prob.n_cones:  # only Clarabel takes second-order cones
        return ["clarabel"]
    prox = "dense" if prob.n <= DENSE_MAX_VARIABLES else "sparse"
    if backend == "clarabel":
        return ["clarabel"]
    if backend == "banded":
        return ["banded", "clarabel"]
    if backend != "auto":  # an explicit ProxSuite backend, with Clarabel as the fallback
        return [backend, "clarabel"]
    if prob.n <= PROXSUITE_MAX_VARIABLES:
        return [prox, "clarabel"]
    if prob.n_eq:  # the banded method takes no equality rows
        return ["clarabel", prox]
    return ["clarabel", "banded"] if prob.n < BANDED_MIN_VARIABLES else ["banded", "clarabel"]


def solve_qp(
    prob: QProblem,
    eps: float = 1e-9,
    x0: np.ndarray | None = None,
    tol: float = 1e-7,
    backend: str = "auto",
    working: np.ndarray | None = None,
    refine: bool = True,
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
        on these rows, adding every violated row until none is (see
        :func:`~.backends.screened_solve`); the optimum is the full problem's. If that does
        not succeed, the full problem is solved.
    refine : bool
        Clarabel's iterative refinement in the screened rounds (False: without it); the full
        problem, solved when they do not succeed, keeps it.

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
        return _infeasible("bounds", t0, {"bounds": "l > u"})
    order = _order(prob, backend)
    confirmed_feasible = False
    screen = working is not None and prob.n_eq == 0
    if screen and order[0] == "clarabel" and (prob.n_cones or backend == "clarabel"):
        via = "clarabel"
    elif screen and order[0] in ("dense", "sparse") and len(working) <= SCREEN_MAX_ROWS:
        via = "proxsuite"
    else:
        via = None
    if via is not None:
        st, x, it, rounds, rows = screened_solve(prob, eps, x0, working, tol, via, refine)
        tried[f"{via}-screened"] = f"{st} ({rounds} rounds, {rows} of {prob.n_in} rows)"
        if st == "solved":
            x = _snap(x)
            if max(prob.residuals(x)) <= tol:
                info = {"tried": tried, "rounds": rounds, "working_rows": rows}
                return QSolution(
                    True, "solved", x, f"{via}-screened", time.perf_counter() - t0, it, info
                )
        elif st == "infeasible" and not lp_feasible(prob):
            return _infeasible("highs-lp", t0, tried)
        else:
            confirmed_feasible = st == "infeasible"  # the LP above found a point
    for k, which in enumerate(order):
        if k > 0 and not confirmed_feasible:  # the first backend failed: is there any point?
            if not lp_feasible(prob):
                return _infeasible("highs-lp", t0, tried)
            confirmed_feasible = True
        try:
            if which == "clarabel":
                ok, x, it, st = clarabel_solve(prob)
            elif which == "banded":
                ok, x, it, st = banded_solve(prob, tol)
            else:
                ok, x, it, st = proxsuite_solve(prob, eps, x0, dense=which == "dense")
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
        return _infeasible("highs-lp", t0, tried)
    return QSolution(False, "failed", None, "none", time.perf_counter() - t0, 0, {"tried": tried})
