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


def _clearance_ok(world: World, lines, r: float) -> np.ndarray:
    xmin, ymin, xmax, ymax = world.bounds
    inner = box(xmin + r - _TOL, ymin + r - _TOL, xmax - r + _TOL, ymax - r + _TOL)
    ok = shapely.covers(inner, lines)
    if world.obstacles:
        ok &= shapely.distance(lines, world.obstacle_region) >= r - _TOL
    return ok


def shortcut(world: World, points: np.ndarray, r: float, extra: float = 0.0) -> np.ndarray:
    """Greedy shortcuts of a polyline that keep clearance ``r`` [m] (exact, shapely).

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
        cand = np.arange(n - 1, i, -1)
        lines = shapely.linestrings(np.stack([np.broadcast_to(P[i], (len(cand), 2)), P[cand]], 1))
        need = r + np.minimum(extra, 0.5 * np.maximum(np.minimum(c[i], c[cand]) - r, 0.0))
        ok = _clearance_ok(world, lines, r)
        if extra > 0 and world.obstacles:
            ok &= shapely.distance(lines, world.obstacle_region) >= need - _TOL
        ok[-1] = True  # the next point of the input
        j = int(cand[np.argmax(ok)]) if ok.any() else i + 1
        keep.append(j)
        i = j
    return P[keep]


def _body_offsets(body_cone, n: np.ndarray) -> np.ndarray:
    """Offset [m] of a face with inward unit normals ``n`` ``(N, 2)``: the margin plus the
    support of the footprint over the cone in ``-n`` (:mod:`.body`)."""
    from .body import cone_support

    body, phi, alpha = body_cone
    return body.margin + cone_support(body.footprint, -n, phi, alpha)


def safe_region(world: World, seg: np.ndarray, r: float, pad: float, tree=None, body_cone=None):
    """Convex region ``(H, b, vertices)`` around the segment ``seg`` ``(2, 2)``, every point of
    which keeps >= ``r`` from the obstacles and the bounds (see the module doc).

    With ``body_cone = (body, phi, alpha)`` every face is offset instead by the margin plus
    the support of the footprint over the heading cone ``[phi - alpha, phi + alpha]``: the
    body at every point of the region with a heading in the cone keeps the margin (``r`` is
    then only the reference point's clearance the route keeps)."""
    xmin, ymin, xmax, ymax = world.bounds
    if body_cone is None:
        off_lo, off_hi = np.array([r, r]), np.array([r, r])
        reach = r
    else:
        off_lo = _body_offsets(body_cone, np.eye(2))
        off_hi = _body_offsets(body_cone, -np.eye(2))
        reach = body_cone[0].margin + body_cone[0].circumradius
    lo = np.maximum(seg.min(axis=0) - pad, [xmin + off_lo[0], ymin + off_lo[1]])
    hi = np.minimum(seg.max(axis=0) + pad, [xmax - off_hi[0], ymax - off_hi[1]])
    if body_cone is not None and np.any(hi <= lo):
        return None
    rect = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    rows_H, rows_b = [], []
    if world.obstacles:
        if tree is None:
            tree = shapely.STRtree([Polygon(o) for o in world.obstacles])
        near = tree.query(box(lo[0] - reach, lo[1] - reach, hi[0] + reach, hi[1] + reach))
        if len(near):
            line = LineString(seg)
            polys = tree.geometries.take(near)
            sl = shapely.get_coordinates(shapely.shortest_line(line, polys)).reshape(-1, 2, 2)
            d = sl[:, 0] - sl[:, 1]
            dist = np.linalg.norm(d, axis=1)
            if np.any(dist < r - 1e-7) or np.any(dist < 1e-12):
                return None
            n = d / dist[:, None]
            off = r if body_cone is None else _body_offsets(body_cone, n)
            rows_H.append(-n)
            rows_b.append(-(np.einsum("ij,ij->i", n, sl[:, 1]) + off))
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


def _body_region(world: World, seg, r: float, pad: float, tree, body, cone):
    """The region of a piece for the body, and the cone it keeps (None: the disc): the widest
    cone of :func:`~hybridplan.smoothing.body.cone_tries` whose region holds the piece, else
    the narrowest one's region."""
    from .body import cone_tries

    reg = None
    for phi, alpha in cone_tries(cone):
        reg = safe_region(world, seg, r, pad, tree, (body, phi, alpha))
        if reg is not None and np.all(reg[0] @ seg.T <= reg[1][:, None] + 1e-9):
            break
    return reg, (None if cone is None else (phi, alpha))


def _split_ends(pieces: list, end: float, first_heading: bool, last_heading: bool) -> list:
    """Each route piece longer than three ``end`` lengths [m] split into an end piece of that
    length at each end and the middle (heading pieces are kept whole)."""
    out = []
    for k, seg in enumerate(pieces):
        a, c = seg
        length = float(np.linalg.norm(c - a))
        keep = (k == 0 and first_heading) or (k == len(pieces) - 1 and last_heading)
        if keep or end <= 0 or length <= 3.0 * end:
            out.append(seg)
            continue
        u = (c - a) / length
        p, q = a + end * u, c - end * u
        out += [np.array([a, p]), np.array([p, q]), np.array([q, c])]
    return out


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
    world: World,
    points: np.ndarray,
    r: float,
    heading_length: float = 0.0,
    extra: float = 0.0,
    body=None,
) -> tuple[Corridor, np.ndarray] | None:
    """Safe convex regions along a route polyline that keeps clearance ``r``.

    With ``heading_length`` > 0, a start (goal) yaw adds a region around a straight piece of up
    to that length along the heading, so that the first (last) leg can follow it.

    With ``body`` (a :class:`~hybridplan.smoothing.body.Body`; ``r`` its reference point's
    clearance) each piece gets a heading cone (:func:`~hybridplan.smoothing.body.piece_cones`)
    and its region keeps the footprint over that cone; a piece whose cone would be too wide
    keeps the disc of the circumradius (``Corridor.cones`` is None there).

    Returns the corridor (one region per straight piece), the end points of the pieces and
    which pieces follow a heading, or None when a region cannot be built (a piece touching an
    obstacle: no direction separates them), in which case the caller keeps the cell corridor.
    """
    from .body import piece_cones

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
    if body is not None:  # the turns happen in short end pieces; the middles keep narrow cones
        pieces = _split_ends(pieces, heading_length, hs is not None, hg is not None)
    cones = piece_cones(pieces) if body is not None else [None] * len(pieces)
    for k, seg in enumerate(pieces):
        a, c = seg
        pad = max(2.0 * r, 0.5 * float(np.linalg.norm(c - a)), 1.0)
        if body is None:
            reg = safe_region(world, seg, r, pad, tree)
        else:
            reg, cones[k] = _body_region(world, seg, r, pad, tree, body, cones[k])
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
    cor = Corridor(ids, tuple(H), tuple(b), tuple(b), portals, tuple(pieces))
    if body is not None:
        cor = Corridor(ids, tuple(H), tuple(b), tuple(b), portals, tuple(pieces), tuple(cones))
    return cor, ends, heading
