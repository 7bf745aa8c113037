"""Nonlinear baselines of the paper's tables: PWL-NL and PWB-NL.

* **PWL-NL**: the polyline through one point per shared edge minimising the Euclidean
  length (not squared), same edge parametrisation as the PWL QP, warm-started from it.
* **PWB-NL**: the paper's ideal objective ``sum (1 - lam) L_i + lam kappa_max_i^2``
  (``lam = 10/11``) under the PWB QP's constraints, warm-started from the QP's path. As the
  paper makes "minor adjustments for numerical stability", the squared peak curvature is
  replaced by ``K^2 log(1 + kappa^2 / K^2)`` with ``K = 10 * kappa_ref`` (see
  :mod:`.nlobjective`). With IPOPT each segment's legs are also kept at least 3% of the warm
  start's chord long along that chord (:func:`.nlipopt.leg_rows`): without this the objective
  has no minimum (a straight segment's leg shrinks towards a 0/0 curvature). SLSQP solves
  the problem without these rows.
  IPOPT's peak curvature is the closed form of :mod:`.nlobjective` (the default) or, with
  ``peak="certificate"``, the minimum speed as a variable with a Markov-Lukacs certificate
  (:mod:`.nlcertificate`: smooth and exact, lower local minima, more iterations).

Solvers (``nl_solver``): ``ipopt`` (IPOPT through CasADi, exact sparse derivatives:
:mod:`.nlipopt`; the default) or ``slsqp`` (scipy: :mod:`.nlslsqp`). Without CasADi,
``ipopt`` falls back to SLSQP and the result's ``nl_note`` says so.

A nonlinear solution is accepted only if it satisfies the QP's rows to 1e-8 and its
objective is no worse than the warm start's; otherwise the warm start is kept and the
metrics say so (``nl_accepted``). ``nl_status`` is the solver's own status, ``nl_converged``
whether it reports convergence to its tolerance, ``nl_restarts`` how often IPOPT was started
again from its last iterate (:data:`.nlipopt.RESTART_ON`).
"""

from __future__ import annotations

import time

import numpy as np

from ..curves import BezierCurve, Polyline
from ..options import NL_SOLVERS
from . import nlobjective as nlo
from .corridor import Corridor
from .nlsolution import NLSolution
from .pwb import PWBProblem

__all__ = [
    "solve_pwl_nl",
    "solve_pwb_nl",
    "NL_SOLVERS",
    "PWB_PEAKS",
    "resolve_solver",
    "FEASIBILITY_TOL",
]

#: Largest violation of the QP's rows [m] of an accepted nonlinear solution.
FEASIBILITY_TOL = 1e-8
#: Formulations of the peak curvature of PWB-NL with IPOPT: the minimum speed in closed form
#: (:mod:`.nlipopt`, the default) or as a variable with a certificate (:mod:`.nlcertificate`).
PWB_PEAKS = ("closed-form", "certificate")


def resolve_solver(name: str = "ipopt") -> tuple[str, str | None]:
    """The solver that runs for ``name`` and a note when it is not the one asked for."""
    from .nlipopt import available

    if name not in NL_SOLVERS:
        from ..errors import SmoothingError

        raise SmoothingError(f"unknown nonlinear solver {name!r}; valid: {', '.join(NL_SOLVERS)}")
    if name == "ipopt" and not available():
        return "slsqp", "casadi is not installed (pip install 'hybridplan[nl]'): solved with SLSQP"
    return name, None


def _info(sol: NLSolution, note: str | None, t0: float, objective: float) -> dict:
    info = {
        "nl_solver": sol.solver,
        "nl_status": sol.status,
        "nl_converged": sol.converged,
        "nl_iterations": sol.iterations,
        "nl_time": time.perf_counter() - t0,
        "nl_build_time": sol.build_time,
        "nl_objective": objective,
        "nl_restarts": sol.restarts,
    }
    if note:
        info["nl_note"] = note
    return info


def solve_pwl_nl(
    corridor: Corridor, start: np.ndarray, goal: np.ndarray, warm: Polyline, solver: str = "ipopt"
) -> tuple[Polyline, dict]:
    """Shortest polyline through the corridor's portals, from the PWL QP's ``warm``."""
    from .nlipopt import ipopt_pwl
    from .nlslsqp import slsqp_pwl

    t0 = time.perf_counter()
    name, note = resolve_solver(solver)
    E = np.array(corridor.portals, dtype=float).reshape(-1, 2, 2)
    A, D = E[:, 0], E[:, 1] - E[:, 0]
    l0 = np.clip(
        np.einsum("ij,ij->i", warm.points[1:-1] - A, D) / np.einsum("ij,ij->i", D, D), 0, 1
    )
    sol = (ipopt_pwl if name == "ipopt" else slsqp_pwl)(start, goal, A, D, l0)
    lv = np.clip(sol.x, 0.0, 1.0)
    P = np.vstack([start, A + lv[:, None] * D, goal])
    return Polyline(P), _info(sol, note, t0, nlo.polyline_length(np, P[:, 0], P[:, 1]))


def solve_pwb_nl(
    prob: PWBProblem,
    warm: BezierCurve,
    lam: float = 10.0 / 11.0,
    kappa_ref: float = 2.0,
    solver: str = "ipopt",
    peak: str = "closed-form",
) -> tuple[BezierCurve, dict]:
    """The paper's ideal PWB objective under the QP's constraints, from the QP's ``warm``;
    ``peak`` (one of :data:`PWB_PEAKS`) chooses IPOPT's formulation of the peak curvature
    (SLSQP has the closed form only)."""
    from .nlcertificate import ipopt_pwb_certificate
    from .nlipopt import ipopt_pwb
    from .nlslsqp import slsqp_pwb

    t0 = time.perf_counter()
    if peak not in PWB_PEAKS:
        from ..errors import SmoothingError

        raise SmoothingError(f"unknown peak formulation {peak!r}; valid: {', '.join(PWB_PEAKS)}")
    name, note = resolve_solver(solver)
    K2 = nlo.curvature_scale(kappa_ref)
    x0 = prob.vector(warm.control_points)
    ipopt = ipopt_pwb_certificate if peak == "certificate" else ipopt_pwb
    sol = (ipopt if name == "ipopt" else slsqp_pwb)(prob, x0, lam, K2)
    eq, ineq = prob.qp.residuals(sol.x) if np.all(np.isfinite(sol.x)) else (np.inf, np.inf)
    f0 = nlo.pwb_objective_points(prob.control_points(x0), lam, K2)
    f1 = nlo.pwb_objective_points(prob.control_points(sol.x), lam, K2) if eq < np.inf else np.inf
    ok = max(eq, ineq) <= FEASIBILITY_TOL and f1 <= f0
    info = _info(sol, note, t0, f1 if ok else f0)
    viol = max(eq, ineq)
    info.update(
        nl_accepted=bool(ok),
        nl_warm_objective=f0,
        nl_violation=float(viol) if np.isfinite(viol) else None,
    )
    return (BezierCurve(prob.control_points(sol.x)) if ok else warm), info
