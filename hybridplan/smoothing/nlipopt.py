"""The nonlinear baselines solved with IPOPT through CasADi (exact sparse first and second
derivatives of :mod:`.nlobjective`).

* PWL-NL: the portal parameters ``l`` in [0, 1] as variables, the polyline length as objective.
* PWB-NL: the PWB QP's variables ``x``; the objective is the paper's, each segment's term a
  CasADi function built once per ``(lam, K^2)`` and mapped over the segments (so building a
  problem only assembles the linear maps). The QP's linear rows are kept as they are, plus two
  per segment that keep its legs from shrinking to nothing: ``e . a >= delta |c|`` and
  ``e . b >= delta |c|``, with ``e`` and ``|c|`` the warm start's chord direction and length
  and ``delta =`` :data:`LEG_FRACTION`. Without them the objective lets a straight segment
  shrink a leg towards zero, where its curvature is 0/0, and no minimum is reached; with them
  the hodograph ``2 (a + t d)`` is at least ``2 delta |c|`` long everywhere (its projection on
  ``e`` is), so the peak curvature is finite and smooth wherever the minimum of ``|a + t d|``
  does not change between an end and the inside of [0, 1].

IPOPT is told not to relax the bounds (``bound_relax_factor = 0``), so that an iterate it
returns keeps the QP's rows; the caller checks them again.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import scipy.sparse as sp

from . import nlobjective as nlo
from .nlsolution import NLSolution

__all__ = [
    "available",
    "ipopt_pwl",
    "ipopt_pwb",
    "leg_rows",
    "IPOPT_OPTIONS",
    "PWB_MAX_ITER",
    "LEG_FRACTION",
]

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
#: Shortest leg of a PWB-NL segment along the warm start's chord, as a fraction of the chord.
LEG_FRACTION = 0.05
#: IPOPT's statuses that mean converged.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def available() -> bool:
    """Whether CasADi (with its IPOPT) imports."""
    try:
        import casadi
    except ImportError:
        return False
    return bool(casadi.has_nlpsol("ipopt"))


def _run(nlp: dict, x0, bounds: dict, max_iter: int, t0: float, expand: bool = False) -> NLSolution:
    import casadi as ca

    opts = {**IPOPT_OPTIONS, "ipopt.max_iter": max_iter, **({"expand": True} if expand else {})}
    solver = ca.nlpsol("nl", "ipopt", nlp, opts)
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


def leg_rows(prob, P: np.ndarray, fraction: float) -> tuple[sp.csc_matrix, np.ndarray]:
    """Rows ``G x >= h`` of ``prob``'s vector ``x``: each segment's legs ``a = P1 - P0`` and
    ``b = P2 - P1`` at least ``fraction`` of the chord of ``P`` ``(S, 3, 2)`` long along it."""
    chord = P[:, 2] - P[:, 0]
    length = np.linalg.norm(chord, axis=1)
    e = chord / np.maximum(length, 1e-12)[:, None]
    T = sp.csr_matrix(prob.T)
    idx = 6 * np.arange(prob.n_segments)[:, None] + 2 * np.arange(3)[None, :]  # x of P0, P1, P2
    blocks, consts = [], []
    for j in (0, 1):  # leg a (P1 - P0), leg b (P2 - P1)
        hi, lo = idx[:, j + 1], idx[:, j]
        E = [sp.diags(e[:, k]) for k in (0, 1)]
        blocks.append(sum(E[k] @ (T[hi + k] - T[lo + k]) for k in (0, 1)))
        consts.append(sum(e[:, k] * (prob.t0[hi + k] - prob.t0[lo + k]) for k in (0, 1)))
    h = np.concatenate([fraction * length - c for c in consts])
    return sp.vstack(blocks).tocsc(), h


@functools.lru_cache(maxsize=8)
def segment_objective(lam: float, K2: float):
    """The paper's term of one segment as a CasADi function of its control points
    ``(x0, y0, x1, y1, x2, y2)`` (see :func:`.nlobjective.pwb_objective`)."""
    import casadi as ca

    P = ca.SX.sym("P", 6)
    pts = [(P[2 * j], P[2 * j + 1]) for j in range(3)]
    return ca.Function("segment", [P], [nlo.pwb_objective(ca, *pts, lam, K2)])


def ipopt_pwb(prob, x0: np.ndarray, lam: float, K2: float) -> NLSolution:
    """The paper's ideal PWB objective (``K2 = K^2``) under the rows of ``prob.qp`` and the
    legs' lower bounds (:func:`leg_rows` of ``x0``'s control points), from ``x0``."""
    import casadi as ca

    t0 = time.perf_counter()
    qp, n, S = prob.qp, prob.qp.n, prob.n_segments
    x = ca.MX.sym("x", n)
    p = ca.mtimes(ca.DM(sp.csc_matrix(prob.T)), x) + ca.DM(prob.t0)
    f = ca.sum2(segment_objective(lam, K2).map(S)(ca.reshape(p, 6, S)))
    G, h = leg_rows(prob, prob.control_points(x0), LEG_FRACTION)
    rows = [ca.mtimes(ca.DM(sp.csc_matrix(qp.C)), x), ca.mtimes(ca.DM(G), x)]
    lbg, ubg = [qp.l, h], [qp.u, np.full(len(h), np.inf)]
    if qp.n_eq:
        rows.append(ca.mtimes(ca.DM(sp.csc_matrix(qp.A)), x))
        lbg.append(qp.b)
        ubg.append(qp.b)
    nlp = {"x": x, "f": f, "g": ca.densify(ca.vertcat(*rows))}
    bounds = {"lbg": np.concatenate(lbg), "ubg": np.concatenate(ubg)}
    return _run(nlp, x0, bounds, PWB_MAX_ITER, t0, expand=True)
