"""Curvature the robot can drive on a curvature-continuous (degree-n, C^(n-1)) PWB path: a
short sequence of convex programs, as :mod:`.curvature` does for quadratic segments.

For a degree-n segment with legs ``L_k = P(k+1) - Pk`` (``k = 0 .. n - 1``) and second
differences ``M_j = L(j+1) - L_j`` the derivatives are Bezier curves of their own,
``B'(t) = n sum_k b_k^(n-1)(t) L_k`` and ``B''(t) = n (n - 1) sum_j b_j^(n-2)(t) M_j``. If a
unit direction ``d`` has ``d . L_k >= l > 0`` for every leg, then ``|B'(t)| >= n l`` (the
Bernstein weights sum to one), and ``|B''(t)| <= n (n - 1) max_j |M_j|`` (convex hull), so

    kappa(t) <= |B''| / |B'|^2 <= (n - 1) / n * max_j |M_j| / l^2.

Hence ``|M_j| <= n / (n - 1) kappa_max l^2`` for every ``j`` is sufficient (for ``n = 2`` it
is the quadratic restriction's ``|b - a| <= 2 kappa l^2``). With ``d`` fixed (the unit chord
``Pn - P0`` of the previous iterate) and ``l^2`` replaced by its tangent ``2 l0 l - l0^2``,
each iteration is a second-order-cone program (Clarabel) with the plain problem's region rows,
its C2 joints built in, and penalised slacks. An iterate is accepted when a rigorous bound of
its peak curvature (Bernstein bounds of ``B' x B''`` and ``|B'|^2`` on sub-intervals,
:func:`~hybridplan.curves.bezier_curvature_bound`) is within the limit: zero slack implies it,
and the bound also accepts the many iterates whose slack only the conservative condition
keeps positive (measured on the bundled worlds: narrow_passage's path is bounded only so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curves import BezierCurve
from .corridor import Corridor
from .cubic import CubicProblem, build_cubic, curvature_bound_ok, solve_cubic
from .curvature import PENALTY

__all__ = [
    "CubicCurvatureOutcome",
    "limit_curvature_cubic",
    "cubic_chord_terms",
    "SCREEN",
    "EXACT_SLACK",
]

#: Each program is solved first on the safe-region rows within this distance [m] of the last
#: iterate (twice that for a joint's rows) and every other row, adding the rows its answer
#: violates (:func:`~hybridplan.smoothing.backends.screened_clarabel_solve`: the optimum of
#: the whole program, else the whole program is solved). Measured on the 12 programs of
#: narrow_passage, office, parking and random-heading worlds 0, 4 and 7: one round each
#: with 153 to 205 of 402 to 641 rows, 36 % less Clarabel time than the whole programs.
SCREEN = 0.25
#: Largest slack [m] of an iterate that meets its program's sufficient condition (as for
#: the quadratic restriction's admissible iterates).
EXACT_SLACK = 1e-7


@dataclass(frozen=True, eq=False)
class CubicCurvatureOutcome:
    """Result of :func:`limit_curvature_cubic`: the best admissible iterate (or None)."""

    curve: BezierCurve | None
    problem: CubicProblem | None
    iterations: int
    where: tuple[float, float] | None = None


def cubic_chord_terms(P: np.ndarray, kappa: float, D_prev: np.ndarray | None = None):
    """Directions ``(S, 2)`` (unit chords ``Pn - P0``) and linearisation lengths ``(S,)``:
    the current smallest ``d . leg`` where positive, else the length that would make the
    current second differences admissible."""
    n = P.shape[1] - 1
    legs = np.diff(P, axis=1)
    ch = P[:, -1] - P[:, 0]
    nrm = np.linalg.norm(ch, axis=1, keepdims=True)
    D = np.where(nrm > 1e-9, ch / np.maximum(nrm, 1e-300), 0.0)
    if D_prev is not None:
        D = np.where(nrm > 1e-9, D, D_prev)
    ell = np.einsum("skd,sd->sk", legs, D).min(axis=1)
    m = np.linalg.norm(np.diff(legs, axis=1), axis=2).max(axis=1)
    need = np.sqrt(m * (n - 1) / (n * kappa))
    ell0 = np.where(ell > 1e-6, ell, np.maximum(need, 1e-3))
    return D, ell0


def limit_curvature_cubic(
    corridor: Corridor,
    ends: tuple[np.ndarray, np.ndarray],
    lam: float,
    per_cell,
    yaws: tuple[float | None, float | None],
    kappa_max: float,
    P_init: np.ndarray,
    iterations: int = 12,
    heading_min: float = 0.0,
    smoothness: float = 0.0,
    kept: dict | None = None,
    stop_exact: bool = False,
    longer_than: float | None = None,
) -> CubicCurvatureOutcome:
    """Convex-concave sequence bounding the curvature of every degree-n segment by
    ``kappa_max`` [1/m], started from the control points ``P_init`` (the plain optimum).
    ``ends`` is ``(start, goal)`` [m]. Returns the admissible iterate of lowest objective,
    or ``curve=None`` when none was found within ``iterations``. ``kept`` is where the
    programs' shared parts are kept (:func:`~.cubic.build_cubic`; the same corridor's plain
    problem may have left them there). With ``stop_exact`` the sequence also ends at an
    admissible iterate without slack (:data:`EXACT_SLACK`): one that meets its program's
    sufficient condition, not only the bound; with ``longer_than`` [m], at an admissible
    iterate longer than that (the caller tries another start then)."""
    start, goal = ends
    P = np.asarray(P_init, dtype=float)
    D = None
    best = None
    worst = None
    history: list[float] = []
    scale = max(1.0, float(np.linalg.norm(np.asarray(goal) - np.asarray(start))))
    it = 0
    kept = {} if kept is None else kept  # the parts every iteration shares: assembled once
    for it in range(1, iterations + 1):  # noqa: B007
        D, ell0 = cubic_chord_terms(P, kappa_max, D)
        prob = build_cubic(
            corridor, start, goal, lam, per_cell, *yaws,
            heading_min=heading_min, smoothness=smoothness,
            curvature={"dir": D, "ell0": ell0, "kappa": kappa_max, "penalty": PENALTY * scale},
            guess_points=P, screen=SCREEN, degree=P.shape[1] - 1, kept=kept,
        )  # fmt: skip
        sol, curve = solve_cubic(prob, backend="clarabel", refine=False)
        if curve is None:
            break
        slack = sol.x[prob.qp.n - prob.n_slack :]
        worst = curve.control_points[int(np.argmax(slack)), 1] if slack.size else None
        history.append(float(slack.sum()))
        if curvature_bound_ok(curve, kappa_max):
            # the path's own objective (the slacks' penalty left out)
            obj = prob.qp.objective(sol.x) - float(prob.qp.q[prob.qp.n - prob.n_slack :] @ slack)
            improved = best is None or obj < best[0] - 1e-4 * max(1.0, abs(best[0]))
            if best is None or obj < best[0]:
                best = (obj, curve, prob)
            if not improved or (stop_exact and slack.max(initial=0.0) <= EXACT_SLACK):
                break
            if longer_than is not None and curve.length > longer_than:
                break
        elif len(history) > 3 and history[-1] > 0.98 * history[-3]:
            # the slack has stopped shrinking: no (other) admissible path in reach
            break
        P = curve.control_points
    if best is None:
        where = None if worst is None else (float(worst[0]), float(worst[1]))
        return CubicCurvatureOutcome(None, None, it, where)
    return CubicCurvatureOutcome(best[1], best[2], it)
