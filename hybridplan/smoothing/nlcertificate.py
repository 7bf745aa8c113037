"""PWB-NL with a smooth peak curvature: the minimum speed as a variable with a certificate.

The closed-form peak curvature of :mod:`.nlobjective` is ``kappa^2 = (a x b)^2 / (4 r^3)``
with ``r = min over t in [0, 1] of q(t) = |a + t d|^2`` (``a = P1 - P0``, ``d = P2 - 2 P1 +
P0``), a minimum that is only once differentiable where it moves between an end of [0, 1] and
the inside. Here each segment's ``r`` is a variable and ``q(t) - r >= 0`` on [0, 1] a
constraint: by the Markov-Lukacs theorem a quadratic ``p`` is non-negative on [0, 1] exactly
when ``p(t) = [1 t] M [1 t]' + c t (1 - t)`` with ``M`` positive semidefinite and ``c >= 0``.
Matching the coefficients of ``q(t) - r = (aa - r) + 2 ad t + dd t^2`` gives ``M = [[aa - r,
ad - c / 2], [ad - c / 2, dd + c]]``, so that with ``c`` a second variable per segment the
constraint is two smooth rows, ``det M >= 0`` and ``trace M >= 0`` (for a 2 x 2 matrix, its
semidefiniteness; ``m11 >= 0`` instead of the trace would be parallel to ``det M``'s gradient
where the minimum is at ``t = 0``, and would be active there with it). The curvature term
decreases in ``r``, so at a solution ``r`` is the minimum wherever the segment bends, and the
objective is the paper's (where a segment is straight nothing depends on ``r``, and the
barrier keeps it below the minimum by about ``mu`` over the row's multiplier).

The rows of the closed-form solve are kept (the QP's and the legs', :func:`.nlipopt.pwb_rows`)
and ``r`` is bounded below by ``(delta L)^2`` (``delta`` = :data:`.nlipopt.LEG_FRACTION`,
``L`` the length of the warm start's chord; never above the warm start's own minimum): the
legs' rows imply it for the true minimum (``e . (a + t d) >= delta L`` along the chord
direction ``e``) wherever they hold at ``delta``, and without it a straight segment's ``r``,
on which nothing depends there, drifts towards 0 and its curvature's second derivatives
(``r^-3``) with it.
The start is the QP's optimum with ``r`` just below its minimum and the ``c`` that makes
``det M`` largest. Derivatives: CasADi's exact Hessian of the whole problem, built per
problem (SX).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from . import nlipopt as nli
from . import nlobjective as nlo
from .nlsolution import NLSolution

__all__ = ["certificate_start", "certificate_matrix", "ipopt_pwb_certificate", "START_SHRINK"]

#: The start's ``r`` is the warm start's minimum of ``|a + t d|^2`` times ``1 - START_SHRINK``.
START_SHRINK = 1e-6


def _legs(P: np.ndarray):
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]
    return a, b, b - a


def certificate_start(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(r, c)`` of control points ``P`` ``(S, 3, 2)``: ``r`` just below each segment's
    minimum of ``|a + t d|^2`` [m^2] and the ``c >= 0`` that maximises ``det M`` (``c = 2 (aa
    - r + ad)``, clipped at 0)."""
    a, b, d = _legs(P)
    r = (1.0 - START_SHRINK) * nlo.min_speed2(np, *[(v[:, 0], v[:, 1]) for v in (a, b, d)])
    aa, ad = (a * a).sum(1), (a * d).sum(1)
    return r, np.maximum(0.0, 2.0 * (aa - r + ad))


def certificate_matrix(P: np.ndarray, r: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The certificate's ``M`` ``(S, 2, 2)``: ``|a + t d|^2 - r = [1 t] M [1 t]' + c t (1 - t)``
    for every ``t``; ``r`` is a lower bound of the minimum over [0, 1] when ``M`` is
    semidefinite and ``c >= 0``."""
    a, _, d = _legs(P)
    aa, ad, dd = (a * a).sum(1), (a * d).sum(1), (d * d).sum(1)
    m12 = ad - 0.5 * c
    return np.stack([np.stack([aa - r, m12], -1), np.stack([m12, dd + c], -1)], -2)


def ipopt_pwb_certificate(prob, x0: np.ndarray, lam: float, K2: float) -> NLSolution:
    """The paper's ideal PWB objective (``K2 = K^2``) under :func:`.nlipopt.pwb_rows` with
    each segment's minimum speed as a variable and its certificate (see the module's
    docstring), from ``x0``; ``x`` is the QP's vector and ``extra`` the ``(r, c)`` of the
    segments, concatenated."""
    import casadi as ca

    t0 = time.perf_counter()
    n, S = prob.qp.n, prob.n_segments
    z = ca.SX.sym("z", n + 2 * S)
    x, r, c = z[:n], z[n : n + S], z[n + S :]
    p = ca.mtimes(ca.DM(sp.csc_matrix(prob.T)), x) + ca.DM(prob.t0)
    a, b, d = nlo.legs(*[(p[2 * j :: 6], p[2 * j + 1 :: 6]) for j in range(3)])
    f = ca.sum1(
        (1.0 - lam) * nlo.arc_length(ca, a, d) + nlo.curvature_term(ca, nlo.cross(a, b), r, lam, K2)
    )
    aa, ad, dd = nlo.dot(a, a), nlo.dot(a, d), nlo.dot(d, d)
    det = (aa - r) * (dd + c) - (ad - 0.5 * c) ** 2
    M, lo, hi = nli.pwb_rows(prob, x0)
    g = ca.vertcat(det, aa - r + dd + c, ca.mtimes(ca.DM(M), x))
    P0 = prob.control_points(x0)
    r0, c0 = certificate_start(P0)
    chord = np.linalg.norm(P0[:, 2] - P0[:, 0], axis=1)
    r_min = np.minimum((nli.LEG_FRACTION * chord) ** 2, r0)
    bounds = {
        "lbg": np.concatenate([np.zeros(2 * S), lo]),
        "ubg": np.concatenate([np.full(2 * S, np.inf), hi]),
        "lbx": np.concatenate([np.full(n, -np.inf), r_min, np.zeros(S)]),
    }

    def objective(v: np.ndarray) -> float:
        return nlo.pwb_objective_points(prob.control_points(v[:n]), lam, K2)

    nlp = {"x": z, "f": f, "g": ca.densify(g)}
    sol = nli.run_with_restart(nlp, np.concatenate([x0, r0, c0]), bounds, t0, objective)
    return replace(sol, x=sol.x[:n], extra=sol.x[n:])
