"""The nonlinear baselines solved with IPOPT through CasADi (exact sparse first and second
derivatives of :mod:`.nlobjective`).

* PWL-NL: the portal parameters ``l`` in [0, 1] as variables, the polyline length as objective.
* PWB-NL: the PWB QP's variables ``x`` and two per segment: ``m``, a lower bound of
  ``|a + t d|^2`` on [0, 1], and ``r >= 0``, the multiplier of a certificate of that bound
  (``|a + t d|^2 - m = [1 t] Q [1 t]' + r t (1 - t)`` with ``Q`` positive semidefinite: a
  quadratic is non-negative on [0, 1] exactly when it has this form). The curvature term is
  decreasing in ``m``, so at a solution ``m`` is the minimum itself and the objective is the
  paper's: the peak over ``t`` becomes two smooth constraints per segment instead of a
  selection whose second derivatives jump. The QP's linear rows are kept as they are.

IPOPT is told not to relax the bounds (``bound_relax_factor = 0``), so that an iterate it
returns keeps the QP's rows; the caller checks them again.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from . import nlobjective as nlo
from .nlsolution import NLSolution

__all__ = ["available", "ipopt_pwl", "ipopt_pwb", "IPOPT_OPTIONS", "PWB_MAX_ITER"]

#: IPOPT settings of both baselines (quiet; bounds kept exactly; tolerance 1e-8).
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-8,
    "ipopt.bound_relax_factor": 0.0,
}
#: Iteration limit of PWB-NL.
PWB_MAX_ITER = 1000
#: Lower bound of PWB-NL's ``m`` [m^2].
M_MIN = 1e-12
#: IPOPT's statuses that mean converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def available() -> bool:
    """Whether CasADi (with its IPOPT) imports."""
    try:
        import casadi
    except ImportError:
        return False
    return bool(casadi.has_nlpsol("ipopt"))


def _run(nlp: dict, x0, bounds: dict, max_iter: int, t0: float) -> NLSolution:
    import casadi as ca

    solver = ca.nlpsol("nl", "ipopt", nlp, {**IPOPT_OPTIONS, "ipopt.max_iter": max_iter})
    t1 = time.perf_counter()
    out = solver(x0=x0, **bounds)
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    return NLSolution(
        x=np.asarray(out["x"], dtype=float).ravel(),
        status=status,
        converged=status in CONVERGED,
        solver="ipopt",
        iterations=int(stats.get("iter_count", 0)),
        build_time=t1 - t0,
        solve_time=time.perf_counter() - t1,
    )


def ipopt_pwl(start, goal, A: np.ndarray, D: np.ndarray, l0: np.ndarray) -> NLSolution:
    """Shortest polyline ``start, A_k + l_k D_k, goal`` over ``l`` in [0, 1]^K."""
    import casadi as ca

    t0 = time.perf_counter()
    lv = ca.SX.sym("l", len(A))
    x = ca.vertcat(start[0], A[:, 0] + lv * D[:, 0], goal[0])
    y = ca.vertcat(start[1], A[:, 1] + lv * D[:, 1], goal[1])
    nlp = {"x": lv, "f": nlo.polyline_length(ca, x, y)}
    return _run(nlp, l0, {"lbx": 0.0, "ubx": 1.0}, 3000, t0)


def certificate_start(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Feasible ``m`` (just below the minimum of ``|a + t d|^2``) and ``r`` of control points
    ``P`` ``(S, 3, 2)``: the start of PWB-NL's extra variables."""
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]
    d = b - a
    aa, ad, dd = (a * a).sum(1), (a * d).sum(1), (d * d).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.clip(np.where(dd > 0, -ad / dd, 0.0), 0.0, 1.0)
    v = a + ts[:, None] * d
    m = np.maximum((1.0 - 1e-6) * (v * v).sum(1), M_MIN)
    # the r that maximises the certificate's determinant (aa - m)(dd + r) - (ad - r / 2)^2
    return m, np.maximum(0.0, 2.0 * (aa - m + ad))


def ipopt_pwb(prob, x0: np.ndarray, lam: float, K2: float) -> NLSolution:
    """The paper's ideal PWB objective (``K2 = K^2``) under the rows of ``prob.qp``, from
    ``x0``; the solution's ``x`` is the QP's vector (the extra variables dropped)."""
    import casadi as ca

    t0 = time.perf_counter()
    qp, n, S = prob.qp, prob.qp.n, prob.n_segments
    z = ca.SX.sym("z", n + 2 * S)
    x, m, r = z[:n], z[n : n + S], z[n + S :]
    p = ca.mtimes(ca.DM(sp.csc_matrix(prob.T)), x) + ca.DM(prob.t0)
    a, b, d = nlo.legs(*[(p[2 * j :: 6], p[2 * j + 1 :: 6]) for j in range(3)])
    f = ca.sum1(
        (1.0 - lam) * nlo.arc_length(ca, a, d) + nlo.curvature_term(ca, nlo.cross(a, b), m, lam, K2)
    )
    aa_m = nlo.dot(a, a) - m
    det = aa_m * (nlo.dot(d, d) + r) - (nlo.dot(a, d) - 0.5 * r) ** 2
    rows = [ca.mtimes(ca.DM(sp.csc_matrix(qp.C)), x), aa_m, det]
    lbg = [qp.l, np.zeros(2 * S)]
    ubg = [qp.u, np.full(2 * S, np.inf)]
    if qp.n_eq:
        rows.append(ca.mtimes(ca.DM(sp.csc_matrix(qp.A)), x))
        lbg.append(qp.b)
        ubg.append(qp.b)
    nlp = {"x": z, "f": f, "g": ca.densify(ca.vertcat(*rows))}
    m0, r0 = certificate_start(prob.control_points(x0))
    bounds = {
        "lbg": np.concatenate(lbg),
        "ubg": np.concatenate(ubg),
        "lbx": np.concatenate([np.full(n, -np.inf), np.full(S, M_MIN), np.zeros(S)]),
    }
    sol = _run(nlp, np.concatenate([x0, m0, r0]), bounds, PWB_MAX_ITER, t0)
    return sol.with_x(sol.x[:n])
