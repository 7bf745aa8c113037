"""Overlapping convex safe regions along a route (a "safe corridor").

The cells of a partition are often thin (fans of triangles around the rounded corners of the
eroded obstacles), and one Bezier segment per thin cell can only turn by collapsing its legs.
Here the route through the cells is first straightened (greedy shortcuts that keep the
clearance), then every straight piece gets its own convex region:

    R_k = box_k  ∩  { x : n_O . x >= h_O(n_O) + r }  for every convex obstacle piece O near box_k

where ``n_O`` points from the nearest point of ``O`` to the piece of route, and ``h_O`` is the
support function of ``O``. Since ``O`` is convex and ``n_O . x - h_O(n_O)`` is at most the
distance from ``x`` to ``O``, every point of ``R_k`` keeps at least ``r`` from ``O``: the
guarantee is exact (no polygonised offset), and ``R_k`` contains its piece of route whenever
that piece keeps ``r``. Consecutive regions share the route vertex between them, so they
overlap, and a segment chain can turn inside the overlap.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box

from ..geometry import clip_convex, halfspaces
from ..world.model import World
from .corridor import Corridor

__all__ = ["shortcut", "safe_region", "region_corridor"]

_TOL = 1e-9


def _clearance_ok(world: World, lines, r: float, need=None, ends=None) -> np.ndarray:
    """Lines within the bounds shrunk by ``r`` [m] and at least ``need`` (default ``r``; a
    scalar or one per line, >= ``r``) from the obstacles, both up to 1e-9 m. With ``ends``
    ``(a, b)``, the lines' end points ``(K, 2)`` each, the obstacles are settled by
    :meth:`~hybridplan.world.model.World.segments_closer` (the same answers, most segments
    without a distance query on a map of many small obstacles)."""
    xmin, ymin, xmax, ymax = world.bounds
    inner = box(xmin + r - _TOL, ymin + r - _TOL, xmax - r + _TOL, ymax - r + _TOL)
    ok = shapely.covers(inner, lines)
    if world.obstacles and ok.any():
        thr = np.broadcast_to(np.asarray(r if need is None else need, float) - _TOL, ok.shape)
        if ends is None:
            ok[ok] = ~world.obstacle_closer(lines[ok], thr[ok])
        else:
            a, b = ends
            ok[ok] = ~world.segments_closer(a[ok], b[ok], thr[ok], lines[ok])
    return ok


#: Shortcut candidates tried at first from each route point; doubled while the farthest
#: admissible one lies in the far half of the window (so long straight runs still merge).
SHORTCUT_WINDOW = 64


def shortcut(world: World, points: np.ndarray, r: float, extra: float = 0.0) -> np.ndarray:
    """Greedy shortcuts of a polyline that keep clearance ``r`` [m] (exact, shapely).

    From each kept point the farthest admissible point is taken among the next
    :data:`SHORTCUT_WINDOW` points, the window doubled while that point lies in its far half
    (so the work per point is bounded on a winding route, not proportional to its length).

    With ``extra`` > 0 a shortcut between two points must also keep
    ``r + min(extra, (c - r) / 2)``, ``c`` the smaller clearance of its two end points, so that
    the straightened route stays away from the obstacles where there is room (consecutive
    points are always accepted: the input polyline keeps ``r``).
    """
    P = np.asarray(points, dtype=float)
    keep = [0]
    i = 0
    n = len(P)
    c = world.distance_to_obstacles(P) if extra > 0 else np.full(n, r)
    while i < n - 1:
        w = SHORTCUT_WINDOW
        while True:
            last = min(n - 1, i + w)
            j = _farthest_shortcut(world, P, c, i, last, r, extra)
            if last == n - 1 or j <= i + w // 2:
                break
            w *= 2
        keep.append(j)
        i = j
    return P[keep]


def _farthest_shortcut(world: World, P, c, i: int, last: int, r: float, extra: float) -> int:
    """The farthest point ``j`` in ``(i, last]`` whose chord from ``P[i]`` keeps the
    clearance (``i + 1`` always does)."""
    cand = np.arange(last, i, -1)
    need = None
    if extra > 0:  # need >= r: one test against need covers both
        need = r + np.minimum(extra, 0.5 * np.maximum(np.minimum(c[i], c[cand]) - r, 0.0))
    a = np.broadcast_to(P[i], (len(cand), 2))
    lines = shapely.linestrings(np.stack([a, P[cand]], 1))
    ok = _clearance_ok(world, lines, r, need, (a, P[cand]))
    ok[-1] = True  # the next point of the input
    return int(cand[np.argmax(ok)])


def safe_region(world: World, seg: np.ndarray, r: float, pad: float, tree=None):
    """Convex region ``(H, b, vertices)`` around the segment ``seg`` ``(2, 2)``, every point of
    which keeps >= ``r`` from the obstacles and the bounds (see the module doc)."""
    xmin, ymin, xmax, ymax = world.bounds
    lo = np.maximum(seg.min(axis=0) - pad, [xmin + r, ymin + r])
    hi = np.minimum(seg.max(axis=0) + pad, [xmax - r, ymax - r])
    rect = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    rows_H, rows_b = [], []
    if world.obstacles:
        if tree is None:
            tree = shapely.STRtree([Polygon(o) for o in world.obstacles])
        near = tree.query(box(lo[0] - r, lo[1] - r, hi[0] + r, hi[1] + r))
        if len(near):
            line = LineString(seg)
            polys = tree.geometries.take(near)
            sl = shapely.get_coordinates(shapely.shortest_line(line, polys)).reshape(-1, 2, 2)
            d = sl[:, 0] - sl[:, 1]
            dist = np.linalg.norm(d, axis=1)
            if np.any(dist < r - 1e-7) or np.any(dist < 1e-12):
                return None
            n = d / dist[:, None]
            rows_H.append(-n)
            rows_b.append(-(np.einsum("ij,ij->i", n, sl[:, 1]) + r))
    if rows_H:
        H = np.concatenate(rows_H)
        b = np.concatenate(rows_b)
        v = clip_convex(rect, H, b + 1e-12)
    else:
        v = rect
    if len(v) < 3:
        return None
    Hv, bv = halfspaces(v)
    keep = np.any(Hv != 0, axis=1)
    return Hv[keep], bv[keep], v


def _heading_piece(
    world: World, p: np.ndarray, yaw: float | None, sign: float, length: float, r: float
) -> np.ndarray | None:
    """The longest of a few straight pieces along the pose's heading that keeps ``r``."""
    if yaw is None or length <= 0:
        return None
    u = sign * np.array([np.cos(yaw), np.sin(yaw)])
    for f in (1.0, 0.5, 0.25, 0.1):
        seg = np.array([p, p + f * length * u])
        if _clearance_ok(world, shapely.linestrings(seg[None]), r)[0]:
            return seg
    return None


def region_corridor(
    world: World, points: np.ndarray, r: float, heading_length: float = 0.0, extra: float = 0.0
) -> tuple[Corridor, np.ndarray] | None:
    """Safe convex regions along a route polyline that keeps clearance ``r``.

    With ``heading_length`` > 0, a start (goal) yaw adds a region around a straight piece of up
    to that length along the heading, so that the first (last) leg can follow it.

    Returns the corridor (one region per straight piece), the end points of the pieces and
    which pieces follow a heading, or None when a region cannot be built (a piece touching an
    obstacle: no direction separates them), in which case the caller keeps the cell corridor.
    """
    r = max(r, 1e-6)  # with no margin, keep a micrometre so that every normal is defined
    route = shortcut(world, points, r, extra)
    tree = shapely.STRtree([Polygon(o) for o in world.obstacles]) if world.obstacles else None
    H, b = [], []
    pieces = [np.array([a, c]) for a, c in zip(route[:-1], route[1:], strict=True)]
    # regions along the start/goal headings, so that the first/last leg can follow them
    hs = _heading_piece(world, route[0], world.start.yaw, 1.0, heading_length, r)
    hg = _heading_piece(world, route[-1], world.goal.yaw, -1.0, heading_length, r)
    if hs is not None:
        pieces.insert(0, hs)
    if hg is not None:
        pieces.append(hg[::-1])
    for seg in pieces:
        a, c = seg
        pad = max(2.0 * r, 0.5 * float(np.linalg.norm(c - a)), 1.0)
        reg = safe_region(world, seg, r, pad, tree)
        if reg is None:
            return None
        H.append(reg[0])
        b.append(reg[1])
    ids = tuple(range(len(H)))
    ends = np.array([seg[0] for seg in pieces] + [pieces[-1][1]])
    portals = tuple(np.array([p, p]) for p in ends[1:-1])
    heading = np.zeros(len(pieces), dtype=bool)
    heading[0] = hs is not None
    heading[-1] = heading[-1] or hg is not None
    return Corridor(ids, tuple(H), tuple(b), tuple(b), portals, tuple(pieces)), ends, heading
