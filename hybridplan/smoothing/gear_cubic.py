"""Curvature-continuous gear segments: one degree-n (cubic) C2 chain per gear segment, in the
safe regions of the gear segment's anchor (:mod:`.gears`).

Within a gear segment the cubic chain of :mod:`.cubic` (a clamped uniform B-spline, so every
joint is C2 by construction) is solved in the anchor's regions with the segment counts of the
anchor's runs, the end tangents at the gear segment's headings; a plain QP first, then, when
its rigorous curvature bound exceeds the limit, the convex-concave sequence of
:mod:`.cubic_curvature` from that optimum. Unlike the quadratic smoothing there is no
feasible start point: when neither gives a path within the bound, the caller keeps the
quadratic segments (``None`` here). Across a cusp nothing is joined: the gear changes there,
and so may the curvature.
"""

from __future__ import annotations

import numpy as np

from .corridor import Corridor

__all__ = ["cubic_gear_segment"]


def cubic_gear_segment(
    corridor: Corridor,
    runs: np.ndarray,
    ends: tuple[np.ndarray, np.ndarray],
    yaws: tuple[float, float],
    lam: float,
    kappa: float,
    heading_min: float,
    smoothness: float,
    P_init: np.ndarray | None = None,
    degree: int = 3,
    iterations: int = 8,
) -> tuple[np.ndarray | None, str]:
    """The degree-``degree`` C2 chain of one gear segment within the curvature bound.

    Parameters
    ----------
    corridor : Corridor
        The anchor's safe regions (:func:`~.anchor.anchor_regions`).
    runs : numpy.ndarray
        Segments per region (the anchor's runs).
    ends : (numpy.ndarray, numpy.ndarray)
        Start and end point [m] of the gear segment.
    yaws : (float, float)
        Directions [rad] of the first and last legs (heading times the direction of travel).
    lam, smoothness : float
        Weights of the objective (:func:`~.cubic.build_cubic`).
    kappa : float
        Curvature bound [1/m].
    heading_min : float
        Shortest first and last leg [m].
    P_init : numpy.ndarray, optional
        ``(S, 3, 2)`` quadratic control points (the anchor, or the quadratic path) that the
        plain QP starts from (fitted by least squares).
    degree : int
        Degree of the segments (3: cubic).
    iterations : int
        Most convex programs of the curvature restriction.

    Returns
    -------
    (numpy.ndarray or None, str)
        ``(S, degree + 1, 2)`` control points whose rigorous peak-curvature bound is within
        ``kappa``, and ``"plain"`` or ``"bounded"``; or ``(None, why)``.
    """
    from .cubic import build_cubic, curvature_bound_ok, solve_cubic
    from .cubic_curvature import limit_curvature_cubic

    guess = None if P_init is None else _elevate(np.asarray(P_init, dtype=float), degree)
    prob = build_cubic(
        corridor, ends[0], ends[1], lam, runs, *yaws,
        heading_min=heading_min, smoothness=smoothness, guess_points=guess, degree=degree,
    )  # fmt: skip
    sol, curve = solve_cubic(prob)
    if curve is None:
        return None, f"the degree-{degree} QP is {sol.status} in the gear segment's regions"
    if curvature_bound_ok(curve, kappa):
        return curve.control_points, "plain"
    out = limit_curvature_cubic(
        corridor, ends, lam, runs, yaws, kappa, curve.control_points,
        iterations=iterations, heading_min=heading_min, smoothness=smoothness,
    )  # fmt: skip
    if out.curve is None:
        where = "" if out.where is None else f" (slack left near ({out.where[0]:.2f}, "
        where += "" if out.where is None else f"{out.where[1]:.2f}) m)"
        return None, f"no degree-{degree} path within the curvature limit{where}"
    return out.curve.control_points, "bounded"


def _elevate(P: np.ndarray, degree: int) -> np.ndarray:
    """Quadratic segments ``(S, 3, 2)`` raised to ``degree`` (the same curves)."""
    for n in range(P.shape[1] - 1, degree):  # from degree n to n + 1
        k = np.arange(1, n + 1)[None, :, None] / (n + 1)
        inner = k * P[:, :-1][:, :n] + (1 - k) * P[:, 1:][:, :n]
        P = np.concatenate([P[:, :1], inner, P[:, -1:]], axis=1)
    return P
