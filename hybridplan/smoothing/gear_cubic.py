"""Curvature-continuous gear segments: one degree-n (cubic) C2 chain per gear segment, in the
safe regions of the gear segment's anchor (:mod:`.gears`).

Within a gear segment the chain of :mod:`.cubic` (a clamped uniform B-spline, so every joint
is C2 by construction) is found by the convex-concave sequence of :mod:`.cubic_curvature` in
the anchor's regions, with the end tangents at the gear segment's headings, started from the
anchor raised to degree n with the anchor's segments per region (within the bound but only C1,
so the first programs carry slack). A uniform B-spline gives every segment one parameter
length, and its speed cannot follow the anchor's segment lengths where they change much
between runs (an arc cut at small angle steps after a line: 2 cm segments after 55 cm ones):
in a footprint's tight regions the chain then bent away from the anchor and kept slack on 5
of aisle worlds 0..8. So the chain's segments are also tried spread evenly by length over the
runs (:func:`even_segments`: about as many in all, each run's region and cone for its own,
started from the anchor's pieces as cubic Hermite segments), first with a footprint's cones
and after the anchor's counts in the disc's regions (:data:`ATTEMPTS`). The plain QP is not
solved first: gear segments turn at the limit, and its optimum exceeded the bound on 42 of
the 45 gear segments of the 19 gear routes of random-heading worlds 0..39; the sequence does
not need it. Unlike the quadratic smoothing there is no feasible start point: when no
iterate is within the bound, the caller keeps quadratic segments. Across a cusp nothing is
joined: the gear changes there, and so may the curvature.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..curves import BezierCurve, bezier_curvature_bound, quad_bezier_length
from .corridor import Corridor

__all__ = [
    "CubicGear",
    "cubic_gear_segment",
    "chain_objective",
    "elevate",
    "halve",
    "even_segments",
    "ATTEMPTS",
]

#: The chain's segments tried in order, in the disc's regions and in a footprint's (with
#: heading cones): None, the anchor's own runs; a number, :func:`even_segments` at that density
#: (2: more room to turn). Measured on the 84 gear segments of the gear routes of random-heading
#: worlds 0..39 (disc): the anchor's runs bound 84, even lengths 79 (82 with the second
#: density); on the 18 of aisle worlds 0..8 (footprint): the anchor's runs 11, even lengths
#: 17 (18 with the second density).
ATTEMPTS = {"disc": (None, 1.0, 2.0), "footprint": (1.0, 2.0, None)}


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
    runs : numpy.ndarray or None
        The chain's segments per region (:func:`even_segments`; None without a chain).
    """

    points: np.ndarray | None
    why: str = ""
    iterations: int = 0
    objective: float = float("nan")
    curvature_bound: float = float("inf")
    runs: np.ndarray | None = None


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
        The anchor's segments per region (its runs; the chain's own counts may differ,
        :func:`even_segments`).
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
        Most convex programs per attempt (:data:`ATTEMPTS`).

    Returns
    -------
    CubicGear
        Control points whose rigorous peak-curvature bound is within ``kappa``, or why there
        are none.
    """
    from .cubic_curvature import limit_curvature_cubic

    its = 0
    P_init = np.asarray(P_init, dtype=float)
    for density in ATTEMPTS["disc" if corridor.cones is None else "footprint"]:
        if density is None:
            P0, counts = elevate(P_init, degree), np.asarray(runs, dtype=int)
        else:
            P0, counts = even_segments(P_init, runs, degree, density)
        out = limit_curvature_cubic(
            corridor, ends, lam, counts, yaws, kappa, P0,
            iterations=iterations, heading_min=heading_min, smoothness=smoothness,
        )  # fmt: skip
        its += out.iterations
        if out.curve is not None:
            break
    if out.curve is None:
        where = "" if out.where is None else f" (slack left near {_xy(out.where)})"
        why = f"no degree-{degree} path within the curvature limit{where}"
        return CubicGear(None, why, its)
    P = out.curve.control_points
    bound = float(np.max(bezier_curvature_bound(P, 256)))
    return CubicGear(P, "", its, chain_objective(P, lam), bound, counts)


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


def halve(P: np.ndarray) -> np.ndarray:
    """Each Bezier segment of ``P`` ``(S, n + 1, 2)`` cut at its middle (de Casteljau):
    ``(2 S, n + 1, 2)``, the same curve."""
    left, right, Q = [P[:, 0]], [P[:, -1]], np.asarray(P, dtype=float)
    while Q.shape[1] > 1:
        Q = 0.5 * (Q[:, :-1] + Q[:, 1:])
        left.append(Q[:, 0])
        right.append(Q[:, -1])
    halves = np.stack([np.stack(left, 1), np.stack(right[::-1], 1)], 1)
    return halves.reshape(-1, *P.shape[1:])


def even_segments(
    P: np.ndarray, runs, degree: int = 3, density: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """The quadratic chain ``P`` ``(S, 3, 2)`` cut again into segments of about one length:
    ``max(1, round(L_k / h))`` in run ``k`` of length ``L_k`` [m] (``runs[k]`` segments of
    ``P``), ``h`` the mean segment length of ``P`` divided by ``density``, at equal arc
    lengths within each run.
    Each piece becomes the cubic Hermite segment of its end points and end tangents (raised
    to ``degree``): the C1 curve through the same joints with the same tangents, close to
    ``P`` where the pieces are short against the turning radius.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``(S', degree + 1, 2)`` control points [m] and the segments per run ``(K,)``."""
    runs = np.asarray(runs, dtype=int)
    L = quad_bezier_length(P)
    last = np.cumsum(runs)
    first = last - runs
    run_len = np.array([L[i:j].sum() for i, j in zip(first, last, strict=True)])
    counts = np.maximum(1, np.round(density * run_len / L.mean())).astype(int)
    curve = BezierCurve(P)
    pieces = []
    for i, j, c in zip(first, last, counts, strict=True):
        arc = np.concatenate([[0.0], np.cumsum(L[i:j])])
        u = i + np.interp(np.linspace(0.0, arc[-1], c + 1), arc, np.arange(j - i + 1.0))
        X, V = curve(u, 0), curve(u, 1)
        du = np.diff(u)[:, None] / 3.0
        pieces.append(np.stack([X[:-1], X[:-1] + du * V[:-1], X[1:] - du * V[1:], X[1:]], 1))
    return elevate(np.concatenate(pieces), degree), counts
