"""Curvature-continuous gear segments: one degree-n (cubic) C2 chain per gear segment, in the
safe regions of the gear segment's anchor (:mod:`.gears`).

Within a gear segment the chain of :mod:`.cubic` (a clamped uniform B-spline, so every joint
is C2 by construction) is found by the convex-concave sequence of :mod:`.cubic_curvature` in
the anchor's regions, with the segment counts of the anchor's runs and the end tangents at
the gear segment's headings, started from the anchor raised to degree n (the same curve,
within the bound but only C1, so the first programs carry slack). The plain QP is not solved
first: gear segments turn at the limit, and its optimum exceeded the bound on 42 of the 45
gear segments of the 19 gear routes of random-heading worlds 0..39; the sequence does not
need it. Unlike the
quadratic smoothing there is no feasible start point: when no iterate is within the bound,
the caller keeps quadratic segments. Across a cusp nothing is joined: the gear changes
there, and so may the curvature.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..curves import bezier_curvature_bound
from .corridor import Corridor

__all__ = ["CubicGear", "cubic_gear_segment", "chain_objective", "elevate"]


class CubicGear(NamedTuple):
    """The C2 chain of one gear segment (:func:`cubic_gear_segment`).

    Attributes
    ----------
    points : numpy.ndarray or None
        ``(S, n + 1, 2)`` control points [m], None when no chain within the bound was found.
    why : str
        Why there is no chain (empty with one).
    iterations : int
        Convex programs solved.
    objective : float
        :func:`chain_objective` of the chain [m^2].
    curvature_bound : float
        Rigorous bound [1/m] of the chain's peak curvature (inf without one).
    """

    points: np.ndarray | None
    why: str = ""
    iterations: int = 0
    objective: float = float("nan")
    curvature_bound: float = float("inf")


def cubic_gear_segment(
    corridor: Corridor,
    runs: np.ndarray,
    ends: tuple[np.ndarray, np.ndarray],
    yaws: tuple[float, float],
    lam: float,
    kappa: float,
    heading_min: float,
    smoothness: float,
    P_init: np.ndarray,
    degree: int = 3,
    iterations: int = 8,
) -> CubicGear:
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
    P_init : numpy.ndarray
        ``(S, 3, 2)`` quadratic control points to start from (the anchor).
    degree : int
        Degree of the segments (3: cubic).
    iterations : int
        Most convex programs.

    Returns
    -------
    CubicGear
        Control points whose rigorous peak-curvature bound is within ``kappa``, or why there
        are none.
    """
    from .cubic_curvature import limit_curvature_cubic

    P0 = elevate(np.asarray(P_init, dtype=float), degree)
    out = limit_curvature_cubic(
        corridor, ends, lam, runs, yaws, kappa, P0,
        iterations=iterations, heading_min=heading_min, smoothness=smoothness,
    )  # fmt: skip
    if out.curve is None:
        where = "" if out.where is None else f" (slack left near {_xy(out.where)})"
        why = f"no degree-{degree} path within the curvature limit{where}"
        return CubicGear(None, why, out.iterations)
    P = out.curve.control_points
    bound = float(np.max(bezier_curvature_bound(P, 256)))
    return CubicGear(P, "", out.iterations, chain_objective(P, lam), bound)


def _xy(p) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f}) m"


def chain_objective(P: np.ndarray, lam: float) -> float:
    """The paper's objective generalised to degree n (:mod:`.cubic`, without the smoothness
    term): ``sum (n / 2) sum_k |P(k+1) - Pk|^2 + lam |Pn - P0|^2`` [m^2]."""
    P = np.asarray(P, dtype=float)
    n = P.shape[1] - 1
    legs = np.diff(P, axis=1)
    chord = P[:, -1] - P[:, 0]
    return float(0.5 * n * (legs * legs).sum() + lam * (chord * chord).sum())


def elevate(P: np.ndarray, degree: int) -> np.ndarray:
    """Bezier segments ``(S, n + 1, 2)`` raised to ``degree`` (the same curves)."""
    for n in range(P.shape[1] - 1, degree):  # from degree n to n + 1
        k = np.arange(1, n + 1)[None, :, None] / (n + 1)
        inner = k * P[:, :-1][:, :n] + (1 - k) * P[:, 1:][:, :n]
        P = np.concatenate([P[:, :1], inner, P[:, -1:]], axis=1)
    return P
