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


def _leg_bounds(D: np.ndarray, kappa: float, rho: float) -> tuple[np.ndarray, np.ndarray]:
    cosang = np.clip(np.einsum("ij,ij->i", D[:-1], D[1:]), -1.0, 1.0)
    theta = np.arccos(cosang)
    with np.errstate(divide="ignore"):
        ell = rho * np.sin(theta) / (2.0 * kappa * np.cos(theta / 2) ** 3)
    ell = np.where(theta < 1e-9, 0.0, ell)
    S = len(ell)
    lmin = np.zeros(S + 1)
    lmin[:-1] = np.maximum(lmin[:-1], ell)  # leg leaving joint i belongs to segment i
    lmin[1:] = np.maximum(lmin[1:], ell)  # and enters segment i+1's joint (C1: same length)
    ratio = np.where(theta < 1e-9, 0.0, rho)
    return lmin, ratio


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
    iterations: int = 6,
    rho: float = 2.0,
    **solve_kw,
) -> CurvatureOutcome:
    """Sequential convex restriction: QPs whose solutions keep every segment's curvature
    ``<= kappa_max`` [1/m], started from the control points ``P_init`` (e.g. the plain QP's).

    Returns the feasible iterate of lowest objective, or ``curve=None`` when none was feasible.
    """
    P = np.asarray(P_init, dtype=float)
    best: tuple | None = None
    n_feasible = 0
    x0 = None
    it = 0
    for it in range(1, iterations + 1):  # noqa: B007
        D = joint_directions(P, start_yaw, goal_yaw)
        if np.any(np.all(D == 0, axis=1)):
            break
        lmin, ratio = _leg_bounds(D, kappa_max, rho)
        prob = build_pwb(corridor, start, goal, lam, per_cell, start_yaw, goal_yaw,
                         legs={"dir": D, "lmin": lmin, "ratio": ratio})
        sol, curve = solve_pwb(prob, x0=None, **solve_kw)
        if curve is None:
            if best is None and it >= 2:
                break
            # infeasible with these directions: smooth them a little and retry
            P = _relax(P)
            continue
        n_feasible += 1
        obj = prob.qp.objective(sol.x)
        if best is None or obj < best[0] - 1e-9:
            best = (obj, curve, sol, prob)
        elif best is not None and abs(obj - best[0]) <= 1e-6 * max(1.0, abs(best[0])):
            break
        P = curve.control_points
        x0 = sol.x
    del x0
    if best is None:
        return CurvatureOutcome(None, None, None, it, 0, float("inf"))
    _, curve, sol, prob = best
    return CurvatureOutcome(curve, sol, prob, it, n_feasible, curve.max_curvature)


def _relax(P: np.ndarray) -> np.ndarray:
    """Smooth the joints of ``P`` (a moving average) to get gentler direction estimates."""
    J = np.vstack([P[:, 0], P[-1:, 2]])
    if len(J) > 2:
        J[1:-1] = 0.25 * J[:-2] + 0.5 * J[1:-1] + 0.25 * J[2:]
    Q = 0.5 * (J[:-1] + J[1:])
    return np.stack([J[:-1], Q, J[1:]], axis=1)
