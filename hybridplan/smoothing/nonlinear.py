"""Nonlinear baselines of the paper's tables, solved with scipy's SLSQP.

* **PWL-NL**: the polyline through one point per shared edge minimising the Euclidean
  length (not squared), same edge parametrisation as the PWL QP, warm-started from it.
* **PWB-NL**: the paper's ideal objective ``sum (1 - lam) L_i + lam kappa_max_i^2``
  (``lam = 10/11``) under the PWB QP's constraints, warm-started from the QP optimum. Arc length
  and peak curvature of each quadratic segment use their closed forms. As the paper makes
  "minor adjustments for numerical stability", the squared peak curvature is replaced by
  ``K^2 log(1 + kappa^2 / K^2)`` with ``K = 10 * kappa_ref``: equal to ``kappa^2`` for moderate
  curvature, but finite with a non-zero gradient at the QP's cusps (where kappa ~ 1e20).

A nonlinear solution is accepted only if it satisfies the linear constraints to 1e-8;
otherwise the warm start is kept and the metrics say so.
"""

from __future__ import annotations

import time

import numpy as np

from ..curves import BezierCurve, Polyline, quad_bezier_length, quad_bezier_max_curvature
from .corridor import Corridor
from .pwb import PWBProblem

__all__ = ["solve_pwl_nl", "solve_pwb_nl"]


def solve_pwl_nl(
    corridor: Corridor, start: np.ndarray, goal: np.ndarray, warm: Polyline, maxiter: int = 300
) -> tuple[Polyline, dict]:
    """Shortest polyline through the corridor's portals (SLSQP, analytic gradient)."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    E = np.array(corridor.portals, dtype=float).reshape(-1, 2, 2)
    A, D = E[:, 0], E[:, 1] - E[:, 0]
    l0 = np.array(
        [np.dot(x - a, d) / np.dot(d, d) for x, a, d in zip(warm.points[1:-1], A, D, strict=True)]
    )

    def pts(lv):
        return np.vstack([start, A + lv[:, None] * D, goal])

    def f(lv):
        seg = np.diff(pts(lv), axis=0)
        return float(np.sqrt((seg**2).sum(axis=1) + 1e-16).sum())

    def g(lv):
        seg = np.diff(pts(lv), axis=0)
        u = seg / np.sqrt((seg**2).sum(axis=1) + 1e-16)[:, None]
        # d/dl_j: point j+1 moves by D_j; it ends piece j and starts piece j+1
        return np.einsum("ij,ij->i", u[:-1] - u[1:], D)

    res = minimize(
        f,
        np.clip(l0, 0, 1),
        jac=g,
        bounds=[(0.0, 1.0)] * len(A),
        method="SLSQP",
        options={"maxiter": maxiter, "ftol": 1e-12},
    )
    lv = np.clip(res.x, 0.0, 1.0)
    info = {
        "nl_solver": "scipy-slsqp",
        "nl_status": str(res.message),
        "nl_iterations": int(res.nit),
        "nl_time": time.perf_counter() - t0,
        "nl_objective": f(lv),
    }
    return Polyline(pts(lv)), info


def solve_pwb_nl(
    prob: PWBProblem,
    warm: BezierCurve,
    lam: float = 10.0 / 11.0,
    kappa_ref: float = 2.0,
    maxiter: int = 100,
) -> tuple[BezierCurve, dict]:
    """The paper's ideal PWB objective under the QP's constraints (SLSQP, numeric gradient)."""
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    qp = prob.qp
    K2 = (10.0 * kappa_ref) ** 2

    def f(x):
        P = prob.control_points(x)
        L = quad_bezier_length(P)
        k = quad_bezier_max_curvature(P)
        k = np.where(np.isfinite(k), k, 1e30)
        return float(np.sum((1 - lam) * L + lam * K2 * np.log1p(k**2 / K2)))

    A = qp.A.toarray()
    C = qp.C.toarray() if hasattr(qp.C, "toarray") else np.asarray(qp.C)
    fin_u, fin_l = np.isfinite(qp.u), np.isfinite(qp.l)
    G = np.vstack([-C[fin_u], C[fin_l]])  # G x + h >= 0
    h = np.concatenate([qp.u[fin_u], -qp.l[fin_l]])
    cons = [{"type": "ineq", "fun": lambda x: G @ x + h, "jac": lambda x: G}]
    if qp.n_eq:
        cons.append({"type": "eq", "fun": lambda x: A @ x - qp.b, "jac": lambda x: A})
    x0 = prob.vector(warm.control_points)
    res = minimize(
        f, x0, method="SLSQP", constraints=cons, options={"maxiter": maxiter, "ftol": 1e-9}
    )
    eq, ineq = qp.residuals(res.x)
    ok = np.all(np.isfinite(res.x)) and max(eq, ineq) <= 1e-8 and f(res.x) <= f(x0)
    info = {
        "nl_solver": "scipy-slsqp",
        "nl_status": str(res.message),
        "nl_iterations": int(res.nit),
        "nl_time": time.perf_counter() - t0,
        "nl_objective": f(res.x if ok else x0),
        "nl_accepted": bool(ok),
    }
    return (BezierCurve(prob.control_points(res.x)) if ok else warm), info
