"""Safe regions that know the heading: the robot's footprint, not its circumscribing disc.

A pose ``(x, theta)`` puts the footprint ``F`` (a convex polygon about the reference point)
at ``x + R(theta) F``. Each run of consecutive Bezier segments gets a *cone* of headings
``[phi - alpha, phi + alpha]`` (``alpha < pi / 2``) and a convex workspace region ``W`` that
keeps the margin from every obstacle and the bounds. The reference point's region is ``W``
with every face ``n . y <= c`` moved inward by the support of the footprint rotated over the
whole cone,

    n . x <= c - s(n),     s(n) = max over theta in the cone of h_{R(theta) F}(n),

exact and in closed form per vertex (:func:`cone_support`). Both legs of every segment are
kept in the cone (two linear rows per leg, :func:`cone_normals`): the tangent of a
quadratic Bezier, ``2 ((1 - t) a + t b)``, is a conic combination of its legs, so every
heading of the segment stays in the cone, and every point stays in the region (a convex
combination of the control points). Every pose of the curve then keeps the whole body inside
``W``: the guarantee is exact, not sampled. In reverse the body faces against the tangent, so
its cone is the tangent's turned by pi.

``W`` is built around the anchor (:mod:`.anchor`): it must hold the hull of the run's
control points plus the footprint swept over the cone (:func:`swept_polygon`, which holds
every rotated footprint), and is cut from each nearby obstacle by the hyperplane through the
two sets' nearest points, moved by the margin. The anchor therefore satisfies every row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..world.model import World
from .anchor import region_around, runs_corridor
from .corridor import Corridor

__all__ = [
    "Body",
    "body_of",
    "cone_support",
    "cone_normals",
    "swept_polygon",
    "body_regions",
    "CONE_MIN",
    "CONE_PADS",
]

#: Smallest half-angle [rad] of a cone (a positive one excludes the backward direction).
CONE_MIN = 1e-3
#: Half-angles [rad] added to a run's own spread of headings, widest first; the widest whose
#: swept body still keeps the margin is used (room for the curve to sway).
CONE_PADS = tuple(math.radians(a) for a in (4.0, 1.0, 0.0))
#: Largest half-angle [rad] of a run's cone; a run turning more is split.
CONE_MAX = math.radians(40.0)
#: Longest angle step [rad] of the swept polygon's rotations.
SWEEP_STEP = math.radians(3.0)
#: Largest number of segments and length [m] of one run.
RUN_SEGMENTS = 12
RUN_LENGTH = 3.0


@dataclass(frozen=True)
class Body:
    """A footprint and the margin its regions keep.

    Attributes
    ----------
    footprint : numpy.ndarray
        ``(K, 2)`` convex polygon [m] about the reference point (CCW).
    margin : float
        The safety margin [m] the body keeps from obstacles and bounds.
    circumradius : float
        Largest distance [m] of a footprint vertex from the reference point.
    inscribed : float
        Distance [m] from the reference point to the footprint's boundary: the reference
        point of every pose whose body keeps the margin keeps ``margin + inscribed``.
    """

    footprint: np.ndarray
    margin: float
    circumradius: float
    inscribed: float

    @property
    def point_clearance(self) -> float:
        """Clearance [m] of the reference point that every pose keeping the margin keeps."""
        return self.margin + self.inscribed


def body_of(world: World) -> Body | None:
    """The world's robot as a :class:`Body`, or None for a round robot (the disc is exact
    for it) or a footprint whose reference point is not strictly inside it."""
    F = world.robot.footprint
    if F is None:
        return None
    F = np.asarray(F, dtype=float)
    poly, origin = Polygon(F), shapely.Point(0.0, 0.0)
    if not poly.buffer(-1e-9).contains(origin):
        return None
    r_max = float(np.linalg.norm(F, axis=1).max())
    return Body(F, float(world.safety_margin), r_max, float(poly.exterior.distance(origin)))


def _in_arc(angle: np.ndarray, lo: float, width: float) -> np.ndarray:
    return np.remainder(angle - lo, 2 * math.pi) <= width


def cone_support(footprint: np.ndarray, u: np.ndarray, phi: float, alpha: float) -> np.ndarray:
    """``max over theta in [phi - alpha, phi + alpha] of h_{R(theta) F}(u)`` [m] for every
    row of ``u`` ``(N, 2)``, exact: per vertex ``f``, ``u . R(theta) f = |u| |f| cos(angle(u)
    - angle(f) - theta)`` peaks at ``|u| |f|`` where that angle is in the cone, else at the
    nearer end of the cone."""
    F = np.asarray(footprint, dtype=float)
    u = np.atleast_2d(np.asarray(u, dtype=float))
    r = np.linalg.norm(F, axis=1)
    af = np.arctan2(F[:, 1], F[:, 0])
    au = np.arctan2(u[:, 1], u[:, 0])
    nu = np.linalg.norm(u, axis=1)
    best = np.full(len(u), -np.inf)
    for k in range(len(F)):
        peak = _in_arc(au - af[k], phi - alpha, 2 * alpha)
        ends = np.maximum(np.cos(au - af[k] - (phi - alpha)), np.cos(au - af[k] - (phi + alpha)))
        best = np.maximum(best, nu * r[k] * np.where(peak, 1.0, ends))
    return best


def cone_normals(phi: float, alpha: float) -> np.ndarray:
    """``(2, 2)`` rows ``m`` with ``m . d >= 0`` for both iff the direction ``d`` lies in the
    cone ``[phi - alpha, phi + alpha]`` (``0 < alpha < pi / 2``)."""
    lo, hi = phi - alpha, phi + alpha
    return np.array([[-math.sin(lo), math.cos(lo)], [math.sin(hi), -math.cos(hi)]])


def swept_polygon(footprint: np.ndarray, phi: float, alpha: float) -> np.ndarray:
    """Vertices ``(M, 2)`` [m] of a convex polygon holding ``R(theta) F`` for every theta in
    the cone: each vertex's arc is covered by its points at steps of at most
    :data:`SWEEP_STEP` and the tangents' meeting points between them (radius ``|f| / cos(step
    / 2)``), so the hull of those points holds every arc, hence every rotated footprint."""
    F = np.asarray(footprint, dtype=float)
    m = max(1, math.ceil(2 * alpha / SWEEP_STEP))
    th = np.linspace(phi - alpha, phi + alpha, m + 1)
    half = alpha / m
    mids = 0.5 * (th[:-1] + th[1:])
    ang = np.concatenate([th, mids])
    scale = np.concatenate([np.ones(m + 1), np.full(m, 1.0 / math.cos(half))])
    c, s = np.cos(ang), np.sin(ang)
    x = scale[:, None] * (c[:, None] * F[None, :, 0] - s[:, None] * F[None, :, 1])
    y = scale[:, None] * (s[:, None] * F[None, :, 0] + c[:, None] * F[None, :, 1])
    return np.column_stack([x.ravel(), y.ravel()])


def _leg_angles(P: np.ndarray) -> np.ndarray:
    """Directions [rad] of both legs of every segment, unwrapped from the first."""
    legs = np.concatenate([P[:, 1] - P[:, 0], P[:, 2] - P[:, 1]])
    keep = np.linalg.norm(legs, axis=1) > 1e-12
    a = np.arctan2(legs[keep, 1], legs[keep, 0])
    return a[0] + np.remainder(a - a[0] + math.pi, 2 * math.pi) - math.pi


def _run_cone(P: np.ndarray, pad: float) -> tuple[float, float]:
    """Tangent cone ``(phi, alpha)`` of the segments ``P`` with ``pad`` [rad] each side."""
    a = _leg_angles(P)
    lo, hi = float(a.min()), float(a.max())
    return 0.5 * (lo + hi), max(CONE_MIN, 0.5 * (hi - lo) + pad)


def _sweep(pts: np.ndarray, body: Body, cone: tuple[float, float], direction: int):
    """The hull of ``pts`` plus the footprint swept over the tangent ``cone`` (the body's
    headings are the tangent's turned by pi in reverse), as a shapely polygon."""
    phi, alpha = cone
    B = swept_polygon(body.footprint, phi + (0.0 if direction > 0 else math.pi), alpha)
    # the hull of a line string through all the sums is the hull of the points (one geometry)
    return shapely.convex_hull(
        shapely.linestrings((pts[:, None, :] + B[None, :, :]).reshape(-1, 2))
    )


def _keeps(world: World, S, margin: float) -> bool:
    """True when the shapely polygon ``S`` keeps ``margin`` from obstacles and bounds."""
    xmin, ymin, xmax, ymax = world.bounds
    lo0, lo1, hi0, hi1 = S.bounds
    r = margin
    if lo0 < xmin + r or lo1 < ymin + r or hi0 > xmax - r or hi1 > ymax - r:
        return False
    if not world.obstacles:
        return True
    d = shapely.distance(S, world.obstacle_region)
    return bool(d >= margin and d > 1e-9)


def _region(world: World, S, body: Body, cone, direction: int, pad: float, tree):
    """``(H, b)`` of the reference point's region: the workspace region ``W`` around ``S``
    keeping the margin, each face moved in by the footprint's support over the cone."""
    H, b = region_around(world, S, body.margin, pad, tree)
    phi, alpha = cone
    heading = phi + (0.0 if direction > 0 else math.pi)
    return H, b - cone_support(body.footprint, H, heading, alpha)


def body_regions(
    world: World, P: np.ndarray, direction: int, body: Body, pad: float = 1.0
) -> tuple[Corridor, np.ndarray] | tuple[None, int]:
    """Group the anchor's segments into runs, each with a heading cone and a region whose
    every point, at every heading of the cone, keeps the body ``body.margin`` from the
    obstacles and the bounds.

    Parameters
    ----------
    world : World
    P : numpy.ndarray
        ``(S, 3, 2)`` anchor control points of one gear segment.
    direction : int
        +1 forward, -1 reverse.
    body : Body
    pad : float
        How far [m] a workspace region may reach beyond its run's swept body.

    Returns
    -------
    (Corridor, numpy.ndarray)
        The regions (with ``cones``: the tangent cone ``(phi, alpha)`` [rad] of each) and
        the number of segments of each run; or ``(None, i)`` when segment ``i``'s body,
        swept over its own headings, comes closer than the margin to an obstacle.
    """
    S = len(P)
    seglen = np.linalg.norm(P[:, 1] - P[:, 0], axis=1) + np.linalg.norm(P[:, 2] - P[:, 1], axis=1)
    tree = shapely.STRtree([Polygon(o) for o in world.obstacles]) if world.obstacles else None

    def pts_of(i: int, j: int) -> np.ndarray:
        return np.vstack([P[i, 0], P[i:j, 1], P[j - 1, 2]])

    def keeps(i: int, j: int, pad_: float) -> bool:
        sweep = _sweep(pts_of(i, j), body, _run_cone(P[i:j], pad_), direction)
        return _keeps(world, sweep, body.margin)

    runs: list[int] = []
    H, b, cones = [], [], []
    i = 0
    while i < S:
        if not keeps(i, i + 1, 0.0):
            return None, i
        j = i + 1  # the run is segments i .. j - 1
        while (
            j < S
            and j - i < RUN_SEGMENTS
            and seglen[i : j + 1].sum() <= RUN_LENGTH
            and _run_cone(P[i : j + 1], 0.0)[1] <= CONE_MAX
            and keeps(i, j + 1, 0.0)
        ):
            j += 1
        width = next((w for w in CONE_PADS if w == 0.0 or keeps(i, j, w)), 0.0)
        cone = _run_cone(P[i:j], width)
        Sj = _sweep(pts_of(i, j), body, cone, direction)
        Hk, bk = _region(world, Sj, body, cone, direction, pad, tree)
        H.append(Hk)
        b.append(bk)
        cones.append(cone)
        runs.append(j - i)
        i = j
    return runs_corridor(P, runs, H, b, cones), np.asarray(runs, dtype=int)
