"""The nonlinear baselines solved with scipy's SLSQP (the PWL gradient analytic, the PWB one
by finite differences): the fallback when CasADi is not installed, and the reference that
IPOPT is compared with."""

from __future__ import annotations

import time

import numpy as np

from . import nlobjective as nlo
from .nlsolution import NLSolution

__all__ = ["slsqp_pwl", "slsqp_pwb", "PWB_MAX_ITER"]

#: Iteration limit of PWB-NL with SLSQP.
PWB_MAX_ITER = 100


def _solution(res, t0: float) -> NLSolution:
    return NLSolution(
        x=np.asarray(res.x, dtype=float),
        status=str(res.message),
        converged=bool(res.success),
        solver="scipy-slsqp",
        iterations=int(res.nit),
        solve_time=time.perf_counter() - t0,
    )


def slsqp_pwl(start, goal, A: np.ndarray, D: np.ndarray, l0: np.ndarray) -> NLSolution:
    """Shortest polyline ``start, A_k + l_k D_k, goal`` over ``l`` in [0, 1]^K."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()

    def pts(lv):
        return np.vstack([start, A + lv[:, None] * D, goal])

    def f(lv):
        P = pts(lv)
        return nlo.polyline_length(np, P[:, 0], P[:, 1])

    def g(lv):
        seg = np.diff(pts(lv), axis=0)
        u = seg / np.sqrt((seg**2).sum(axis=1) + nlo.LENGTH_EPS)[:, None]
        # d/dl_j: point j+1 moves by D_j; it ends piece j and starts piece j+1
        return np.einsum("ij,ij->i", u[:-1] - u[1:], D)

    res = minimize(
        f,
        l0,
        jac=g,
        bounds=[(0.0, 1.0)] * len(A),
        method="SLSQP",
        options={"maxiter": 300, "ftol": 1e-12},
    )
    return _solution(res, t0)


def slsqp_pwb(prob, x0: np.ndarray, lam: float, K2: float) -> NLSolution:
    """The paper's ideal PWB objective under the rows of ``prob.qp``, from ``x0``."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    qp = prob.qp

    def f(x):
        return nlo.pwb_objective_points(prob.control_points(x), lam, K2)

    A = qp.A.toarray()
    C = qp.C.toarray() if hasattr(qp.C, "toarray") else np.asarray(qp.C)
    fin_u, fin_l = np.isfinite(qp.u), np.isfinite(qp.l)
    G = np.vstack([-C[fin_u], C[fin_l]])  # G x + h >= 0
    h = np.concatenate([qp.u[fin_u], -qp.l[fin_l]])
    cons = [{"type": "ineq", "fun": lambda x: G @ x + h, "jac": lambda x: G}]
    if qp.n_eq:
        cons.append({"type": "eq", "fun": lambda x: A @ x - qp.b, "jac": lambda x: A})
    res = minimize(
        f, x0, method="SLSQP", constraints=cons, options={"maxiter": PWB_MAX_ITER, "ftol": 1e-9}
    )
    return _solution(res, t0)
