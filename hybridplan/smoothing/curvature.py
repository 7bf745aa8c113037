"""Curvature the robot can drive: a short sequence of QPs whose every solution keeps
``kappa <= kappa_max`` on every segment.

For a quadratic Bezier segment with legs ``a = p d_i`` and ``b = q d_{i+1}`` along unit
directions at angle ``theta``, the hodograph ``(1 - t) a + t b`` has length at least
``min(p, q) cos(theta / 2)``, so

    kappa(t) = |a x b| / (2 |(1 - t) a + t b|^3) <= max(p, q) sin(theta) / (2 min(p, q)^2 cos^3(theta / 2)).

With the directions fixed, ``max(p, q) <= rho min(p, q)`` and ``min(p, q) >= l`` are linear,
and ``l = rho sin(theta) / (2 kappa_max cos^3(theta / 2))`` makes the bound ``<= kappa_max``:
a convex restriction (a QP) of the non-convex curvature constraint. The directions are then
re-estimated from the new joints and the QP solved again (sequential convex restriction);
every feasible iterate satisfies the bound, and the best one is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..curves import BezierCurve
from .corridor import Corridor
from .pwb import PWBProblem, build_pwb, solve_pwb
from .qp import QSolution

__all__ = ["CurvatureOutcome", "limit_curvature", "joint_directions"]


@dataclass(frozen=True, eq=False)
class CurvatureOutcome:
    """Result of :func:`limit_curvature`: the best feasible iterate (or None)."""

    curve: BezierCurve | None
    solution: QSolution | None
    problem: PWBProblem | None
    iterations: int
    feasible_iterations: int
    max_curvature: float


def _unit_rows(V: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(V, axis=1, keepdims=True)
    return np.where(n > 1e-12, V / np.maximum(n, 1e-300), 0.0)


def joint_directions(P: np.ndarray, start_yaw: float | None, goal_yaw: float | None) -> np.ndarray:
    """Tangent estimates ``(S + 1, 2)`` at the joints of control points ``P`` ``(S, 3, 2)``.

    Inner joints: the chord of the neighbouring joints (robust where the legs have collapsed);
    ends: the given heading, else the chord to the next joint.
    """
    J = np.vstack([P[:, 0], P[-1:, 2]])
    D = np.zeros_like(J)
    if len(J) > 2:
        D[1:-1] = _unit_rows(J[2:] - J[:-2])
    D[0] = _unit_rows((J[1] - J[0])[None])[0]
    D[-1] = _unit_rows((J[-1] - J[-2])[None])[0]
    if start_yaw is not None:
        D[0] = [np.cos(start_yaw), np.sin(start_yaw)]
    if goal_yaw is not None:
        D[-1] = [np.cos(goal_yaw), np.sin(goal_yaw)]
    return D


def _leg_bounds(D: np.ndarray, kappa: float, rho: float, cone: float):
    """Minimum leg lengths ``(S + 1,)`` and ratio bounds ``(S,)`` that guarantee
    ``kappa <= kappa`` for legs within ``cone`` of the directions ``D`` (see module doc)."""
    cosang = np.clip(np.einsum("ij,ij->i", D[:-1], D[1:]), -1.0, 1.0)
    theta = np.arccos(cosang) + 2.0 * cone  # worst angle between the two legs
    theta = np.minimum(theta, np.pi - 1e-3)
    with np.errstate(divide="ignore"):
        ell = (rho / np.cos(cone)) * np.sin(np.minimum(theta, np.pi / 2)) / (
            2.0 * kappa * np.cos(theta / 2) ** 3
        )
    S = len(ell)
    lmin = np.zeros(S + 1)
    lmin[:-1] = np.maximum(lmin[:-1], ell)  # leg leaving joint i belongs to segment i
    lmin[1:] = np.maximum(lmin[1:], ell)  # the leg entering joint i+1 has the same length (C1)
    return lmin, np.full(S, rho)


def _tangents(P: np.ndarray) -> np.ndarray:
    """Actual unit tangents at the joints of ``P`` (zero where a leg has collapsed)."""
    legs = np.vstack([P[:, 1] - P[:, 0], P[-1:, 2] - P[-1:, 1]])
    return _unit_rows(legs)


def _ccp_terms(P: np.ndarray, D: np.ndarray, kappa: float, cone: float):
    """Per segment ``c`` with ``kappa(t) <= kappa`` whenever ``max(p,q) <= c min(p,q)^2``,
    and the tangent points ``(p0, q0)`` taken from the current legs ``P``."""
    legs = np.vstack([P[:, 1] - P[:, 0], P[-1:, 2] - P[-1:, 1]])
    t = np.maximum(np.einsum("ij,ij->i", legs, D), 0.0)  # tangential leg lengths
    p, q = t[:-1], t[1:]
    cosang = np.clip(np.einsum("ij,ij->i", D[:-1], D[1:]), -1.0, 1.0)
    theta = np.minimum(np.arccos(cosang) + 2.0 * cone, np.pi - 1e-3)
    with np.errstate(divide="ignore"):
        c = 2.0 * kappa * np.cos(cone) * np.cos(theta / 2) ** 3 / np.sin(np.minimum(theta, np.pi / 2))
    c = np.where(np.arccos(cosang) < 1e-9, np.inf, c)
    with np.errstate(divide="ignore", invalid="ignore"):
        p0 = np.maximum.reduce([p, np.sqrt(q / c), np.full_like(p, 1e-3)])
        q0 = np.maximum.reduce([q, np.sqrt(p / c), np.full_like(q, 1e-3)])
    return c, np.nan_to_num(p0, nan=1e-3), np.nan_to_num(q0, nan=1e-3)


def limit_curvature(
    corridor: Corridor,
    start: np.ndarray,
    goal: np.ndarray,
    lam: float,
    per_cell,
    start_yaw: float | None,
    goal_yaw: float | None,
    kappa_max: float,
    P_init: np.ndarray,
    iterations: int = 8,
    cone: float = np.radians(10.0),
    penalty: float = 1e4,
    **solve_kw,
) -> CurvatureOutcome:
    """Sequential convex restriction: QPs whose solutions keep every segment's curvature
    ``<= kappa_max`` [1/m], started from the control points ``P_init`` (the plain QP's).

    Each iteration fixes a direction per joint (the tangents of the last solution; chords of
    the neighbouring joints where a leg has collapsed) and lets each leg turn by at most
    ``cone`` about it. With the legs' angle bounded by ``Theta = theta + 2 cone``, the curvature
    of a segment is at most ``sin(Theta) max(p, q) / (2 cos(cone) cos^3(Theta / 2) min(p, q)^2)``
    (``p``, ``q``: tangential leg lengths), so ``max(p, q) <= c min(p, q)^2`` suffices. That set
    is not convex; its inner linearisation at the current lengths,
    ``q <= c (2 p0 p - p0^2)`` and ``p <= c (2 q0 q - q0^2)``, is (a convex-concave procedure):
    a feasible iterate stays feasible and the objective does not increase. Penalised slacks
    let the iteration start from an inadmissible guess; an iterate counts only when every
    slack is zero and its exact peak curvature (closed form) is within the limit.

    Returns the admissible iterate of lowest objective, or ``curve=None`` when none was found.
    """
    P = np.asarray(P_init, dtype=float)
    T = _tangents(P)
    legs0 = np.linalg.norm(np.vstack([P[:, 1] - P[:, 0], P[-1:, 2] - P[-1:, 1]]), axis=1)
    D = np.where((legs0 > 1e-6)[:, None], T, joint_directions(P, start_yaw, goal_yaw))
    best: tuple | None = None
    n_ok = 0
    it = 0
    scale = max(1.0, float(np.linalg.norm(np.asarray(goal) - np.asarray(start))))
    S = len(P)
    for it in range(1, iterations + 1):  # noqa: B007
        c, p0, q0 = _ccp_terms(P, D, kappa_max, cone)
        prob = build_pwb(corridor, start, goal, lam, per_cell, start_yaw, goal_yaw,
                         legs={"dir": D, "lmin": np.zeros(S + 1), "cone": cone,
                               "penalty": penalty * scale, "ccp": (c, p0, q0)})
        sol, curve = solve_pwb(prob, **solve_kw)
        if curve is None:
            break
        slack = sol.x[prob.qp.n - prob.n_slack :] if prob.n_slack else np.zeros(0)
        k = curve.max_curvature
        if (slack.size == 0 or slack.max() <= 1e-7) and k <= kappa_max * (1 + 1e-9):
            n_ok += 1
            obj = prob.qp.objective(sol.x)
            improved = best is None or obj < best[0] - 1e-4 * max(1.0, abs(best[0]))
            if best is None or obj < best[0]:
                best = (obj, curve, sol, prob)
            if not improved:
                break
        P = curve.control_points
        Tn = _tangents(P)
        D = np.where(np.any(Tn != 0, axis=1, keepdims=True), Tn, D)
        if start_yaw is not None:
            D[0] = [np.cos(start_yaw), np.sin(start_yaw)]
        if goal_yaw is not None:
            D[-1] = [np.cos(goal_yaw), np.sin(goal_yaw)]
    if best is None:
        return CurvatureOutcome(None, None, None, it, 0, float("inf"))
    _, curve, sol, prob = best
    return CurvatureOutcome(curve, sol, prob, it, n_ok, curve.max_curvature)
