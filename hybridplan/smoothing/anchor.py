"""A curvature-feasible PWB path fitted to a gear segment of a bounded-curvature route, and
convex safe regions that contain it: a feasible point of the curvature restriction.

The PWB curve of :mod:`.pwb` is a uniform quadratic B-spline of the control polygon
``start, Q_0, ..., Q_{S-1}, end``. The anchor takes the ``Q_k`` on the route itself, at the
midpoints of a grid of arc lengths: ``rho * ARC_STEP`` apart where the route turns (and for
:data:`ZONE` steps around it), up to :data:`LINE_STEP` on its straight stretches, with
``Q_0`` and ``Q_{S-1}`` on the end tangents. On an arc of radius ``rho`` with control points
``theta`` apart the segments are symmetric and peak at curvature
``1 / (rho cos^2(theta / 2))`` (0.97 / rho for ``theta`` = 0.35 rad); on straight stretches
three aligned control points give a straight segment whatever their spacing. The curve lies
in the hull of the chords, at most ``rho theta^2 / 8`` (8 mm for rho = 0.55 m) inside the
route's turns.

Consecutive segments are grouped into runs; each run's region is the set of points that
keep ``r`` from every obstacle *through a hyperplane that separates the obstacle from the
run's control points* (the nearest points of the two convex sets give it exactly), cut by
a box about the run and the bounds shrunk by ``r``. The run's control points and both end
joints lie in it, so the anchor satisfies every row of the PWB problem built on these
regions, and every point of every region keeps ``r``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Polygon, box

from ..geometry import clip_convex, halfspaces
from ..world.model import World
from .corridor import Corridor

__all__ = ["Anchor", "fit_anchor", "anchor_regions", "ARC_STEP", "LINE_STEP"]

#: Angle [rad] between control points on the route's arcs (step ``rho * ARC_STEP`` [m]).
ARC_STEP = 0.35
#: Longest step [m] between control points on straight stretches.
LINE_STEP = 1.0
#: Arc-step multiples around each turn that keep the arc spacing.
ZONE = 2.0
#: Largest number of segments and arc length [m] of one region's run.
RUN_SEGMENTS = 12
RUN_LENGTH = 3.0


@dataclass(frozen=True, eq=False)
class Anchor:
    """The anchor of one gear segment.

    Attributes
    ----------
    control_points : numpy.ndarray
        ``(S, 3, 2)`` [m]: C1 by construction (each joint the midpoint of its neighbours).
    start_yaw, goal_yaw : float
        Directions [rad] of the first and last legs (the tangent, i.e. the heading times the
        direction of travel).
    leg_min : float
        The shorter of the first and last legs [m].
    """

    control_points: np.ndarray
    start_yaw: float
    goal_yaw: float
    leg_min: float


def _grid(s: np.ndarray, turning: np.ndarray, arc: float) -> np.ndarray:
    """Break points in ``[0, s[-1]]``: ``arc`` apart in the zones around turning samples,
    up to :data:`LINE_STEP` elsewhere."""
    L = float(s[-1])
    zones: list[list[float]] = []
    pad = ZONE * arc
    for j in np.flatnonzero(turning):
        a, b = max(0.0, s[j] - pad), min(L, s[j + 1] + pad)
        if zones and a <= zones[-1][1]:
            zones[-1][1] = max(zones[-1][1], b)
        else:
            zones.append([a, b])
    edges = [0.0]
    for a, b in zones:
        if a > edges[-1]:
            n = max(1, int(np.ceil((a - edges[-1]) / LINE_STEP)))
            edges.extend(np.linspace(edges[-1], a, n + 1)[1:].tolist())
        n = max(1, int(np.ceil((b - edges[-1]) / arc)))
        edges.extend(np.linspace(edges[-1], b, n + 1)[1:].tolist())
    if L > edges[-1] + 1e-12:
        n = max(1, int(np.ceil((L - edges[-1]) / LINE_STEP)))
        edges.extend(np.linspace(edges[-1], L, n + 1)[1:].tolist())
    g = np.asarray(edges)
    if len(g) == 2:  # two segments at least: one per heading
        g = np.array([0.0, 0.5 * L, L])
    return g


def fit_anchor(states: np.ndarray, direction: int, rho: float) -> Anchor:
    """Fit the anchor to a gear segment's dense poses ``(N, 3)`` driven in ``direction``.

    Parameters
    ----------
    states : numpy.ndarray
        Poses ``(x [m], y [m], yaw [rad])`` along the segment, a few centimetres apart.
    direction : int
        +1 forward, -1 reverse: the tangent is ``direction * (cos yaw, sin yaw)``.
    rho : float
        Turning radius [m] of the route's arcs.
    """
    X = np.asarray(states, dtype=float)[:, :2]
    yaw = np.asarray(states, dtype=float)[:, 2]
    ds = np.linalg.norm(np.diff(X, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    dpsi = np.abs(np.remainder(np.diff(yaw) + np.pi, 2 * np.pi) - np.pi)
    turning = dpsi > 1e-6 + 0.25 * ds / rho
    g = _grid(s, turning, ARC_STEP * rho)
    yu = np.unwrap(yaw)
    C = np.column_stack([np.interp(g, s, X[:, 0]), np.interp(g, s, X[:, 1])])
    psi = np.interp(g, s, yu)
    T = direction * np.column_stack([np.cos(psi), np.sin(psi)])  # tangents at the grid
    Q = _tangent_points(C, T, np.diff(g))
    P = _polygon(X[0], Q, X[-1])
    return Anchor(
        control_points=P,
        start_yaw=float(np.arctan2(T[0, 1], T[0, 0])),
        goal_yaw=float(np.arctan2(T[-1, 1], T[-1, 0])),
        leg_min=float(min(np.linalg.norm(Q[0] - X[0]), np.linalg.norm(Q[-1] - X[-1]))),
    )


def _tangent_points(C: np.ndarray, T: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Where the tangent lines at consecutive grid points ``C`` (tangents ``T``) meet.

    Every segment then turns by exactly the route's heading change over its grid interval,
    and on an arc of radius rho the legs are rho tan(theta / 2) on both sides of a joint, so
    the joints lie on the route. Where the tangents are (nearly) parallel, the point halfway
    along the first tangent."""
    a, b = T[:-1], T[1:]
    rhs = C[1:] - C[:-1]
    det = a[:, 0] * (-b[:, 1]) - a[:, 1] * (-b[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        h1 = (rhs[:, 0] * (-b[:, 1]) - rhs[:, 1] * (-b[:, 0])) / det
        h2 = (a[:, 0] * rhs[:, 1] - a[:, 1] * rhs[:, 0]) / det
    ok = (np.abs(det) > 1e-3) & (h1 > 0.05 * step) & (h2 > 0.05 * step) & (h1 < step) & (h2 < step)
    h = np.where(ok, h1, 0.5 * np.einsum("ij,ij->i", rhs, a))
    Q = C[:-1] + h[:, None] * a
    if not ok[-1]:  # the last point on the end tangent, so that the end heading holds
        Q[-1] = C[-1] - 0.5 * float(rhs[-1] @ b[-1]) * b[-1]
    return Q


def _polygon(start: np.ndarray, Q: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``(S, 3, 2)`` control points of the uniform quadratic B-spline of ``start, Q, end``."""
    P = np.empty((len(Q), 3, 2))
    P[:, 1] = Q
    P[0, 0], P[-1, 2] = start, end
    mid = 0.5 * (Q[:-1] + Q[1:])
    P[1:, 0] = mid
    P[:-1, 2] = mid
    return P


def _keeps(world: World, pts: np.ndarray, r: float) -> bool:
    """True when the convex hull of ``pts`` keeps ``r`` [m] from the obstacles and bounds."""
    xmin, ymin, xmax, ymax = world.bounds
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if lo[0] < xmin + r or lo[1] < ymin + r or hi[0] > xmax - r or hi[1] > ymax - r:
        return False
    if not world.obstacles:
        return True
    return bool(shapely.distance(MultiPoint(pts).convex_hull, world.obstacle_region) >= r)


def _region(world: World, pts: np.ndarray, r: float, pad: float, tree):
    """``(H, b)`` of a convex region holding the hull of ``pts`` whose points keep ``r``."""
    xmin, ymin, xmax, ymax = world.bounds
    lo = np.maximum(pts.min(axis=0) - pad, [xmin + r, ymin + r])
    hi = np.minimum(pts.max(axis=0) + pad, [xmax - r, ymax - r])
    rect = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    if tree is not None:
        near = tree.query(box(lo[0] - r, lo[1] - r, hi[0] + r, hi[1] + r))
        if len(near):
            hull = MultiPoint(pts).convex_hull
            sl = shapely.get_coordinates(
                shapely.shortest_line(hull, tree.geometries.take(near))
            ).reshape(-1, 2, 2)
            d = sl[:, 0] - sl[:, 1]
            n = d / np.linalg.norm(d, axis=1)[:, None]
            rect = clip_convex(rect, -n, -(np.einsum("ij,ij->i", n, sl[:, 1]) + r))
    H, b = halfspaces(rect)
    keep = np.any(H != 0, axis=1)
    return H[keep], b[keep]


def anchor_regions(
    world: World, P: np.ndarray, r: float, pad: float = 1.0
) -> tuple[Corridor, np.ndarray] | tuple[None, int]:
    """Group the anchor's segments into runs and build a safe region around each.

    Parameters
    ----------
    world : World
    P : numpy.ndarray
        ``(S, 3, 2)`` anchor control points.
    r : float
        Clearance [m] every point of every region keeps.
    pad : float
        How far [m] a region may reach beyond its run's control points.

    Returns
    -------
    (Corridor, numpy.ndarray)
        The regions and the number of segments of each run; or ``(None, i)`` when segment
        ``i``'s own control points come closer than ``r`` to an obstacle.
    """
    S = len(P)
    seglen = np.linalg.norm(P[:, 1] - P[:, 0], axis=1) + np.linalg.norm(P[:, 2] - P[:, 1], axis=1)
    tree = shapely.STRtree([Polygon(o) for o in world.obstacles]) if world.obstacles else None
    runs: list[int] = []
    H, b, guide = [], [], []
    i = 0
    while i < S:
        if not _keeps(world, P[i], r):
            return None, i
        j = i + 1  # the run is segments i .. j - 1
        while (
            j < S
            and j - i < RUN_SEGMENTS
            and seglen[i : j + 1].sum() <= RUN_LENGTH
            and _keeps(world, np.vstack([P[i, 0], P[i : j + 1, 1], P[j, 2]]), r)
        ):
            j += 1
        pts = np.vstack([P[i, 0], P[i:j, 1], P[j - 1, 2]])
        Hk, bk = _region(world, pts, r, pad, tree)
        H.append(Hk)
        b.append(bk)
        guide.append(np.array([P[i, 1], P[j - 1, 1]]))
        runs.append(j - i)
        i = j
    ends = np.cumsum(runs)[:-1]
    portals = tuple(np.array([P[k, 0], P[k, 0]]) for k in ends)
    corridor = Corridor(
        tuple(range(len(runs))), tuple(H), tuple(b), tuple(b), portals, tuple(guide)
    )
    return corridor, np.asarray(runs, dtype=int)
