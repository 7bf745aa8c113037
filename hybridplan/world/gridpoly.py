"""Conservative obstacle polygons of an occupancy grid.

:func:`grid_obstacles` turns the blocked pixels into a few convex pieces whose union contains
every blocked pixel square (never shaved off) and lies within ``max_growth`` pixels of them:

1. Blocked runs of each row, merged down the rows into rectangles while they stay equal
   (an exact cover), and their union (shapely): the exact pixel region P, in pixel units
   (x = column, y = rows from the bottom), so that every vertex is a lattice point.
2. Outward simplification of P's rings, in rounds, all rings at once (NumPy): with the
   obstacle on the left of every ring, a vertex ``a`` between ``p`` and ``b`` is removed only
   where the ring turns right or goes straight there (``a`` lies on the obstacle's side of the
   chord ``p -> b``), so the region only grows, by the triangle ``(p, a, b)``. Each edge
   carries a bound on how far its points are from P; removing ``a`` gives the chord the bound
   ``h + max(g_pa, g_ab)`` (``h`` the distance from ``a`` to the chord: every point of the
   triangle lies within ``h`` of the path ``p -> a -> b``), and a removal is done only while
   that bound is at most ``max_growth``. Each round removes the vertices whose bound is
   smaller than their neighbours' (never two neighbours), so a staircase of n steps
   collapses to its outer chord in about log2(n) rounds. Convex corners are never removed:
   specks stay.
3. The simplified rings become polygons (made valid and united with shapely); every
   rectangle of step 1 that the result does not cover (possible only where simplified rings
   of two obstacles cross) is added back, so containment holds whatever the geometry.
4. Clipped to the bounds and split into convex pieces (constrained Delaunay triangles merged
   while convex, :func:`hybridplan.geometry.convex_pieces`; the convex ones recognised for
   all at once, :func:`~hybridplan.geometry.convex_pieces_many`).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import box

from ..geometry import convex_pieces_many, meets_another, polygons_of
from .maps import OccupancyGrid

__all__ = ["grid_obstacles", "pixel_rectangles", "simplify_outward"]

_MAX_ROUNDS = 200


def pixel_rectangles(blocked: np.ndarray) -> np.ndarray:
    """An exact cover of the True pixels by disjoint rectangles.

    Returns
    -------
    numpy.ndarray
        ``(K, 4)`` integer ``[row0, row1, col0, col1]`` (rows ``row0 .. row1`` inclusive,
        columns ``col0 .. col1 - 1``).
    """
    B = np.asarray(blocked, dtype=bool)
    h, w = B.shape
    pad = np.zeros((h, w + 2), dtype=np.int8)
    pad[:, 1:-1] = B
    d = np.diff(pad, axis=1)
    rs, cs = np.nonzero(d == 1)
    _, ce = np.nonzero(d == -1)
    if len(rs) == 0:
        return np.zeros((0, 4), dtype=np.int64)
    order = np.lexsort((rs, ce, cs))
    rs, cs, ce = rs[order], cs[order], ce[order]
    new = np.ones(len(rs), dtype=bool)
    new[1:] = ~((cs[1:] == cs[:-1]) & (ce[1:] == ce[:-1]) & (rs[1:] == rs[:-1] + 1))
    first = np.nonzero(new)[0]
    r1 = np.maximum.reduceat(rs, first)
    return np.column_stack([rs[first], r1, cs[first], ce[first]]).astype(np.int64)


def _ring_arrays(region) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices ``(n, 2)`` of every ring of ``region`` (obstacle on the left), the ring of each
    vertex and, per ring, the polygon it belongs to (rings of a polygon: shell first)."""
    polys = np.array(polygons_of(shapely.orient_polygons(region)), dtype=object)
    if len(polys) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    rings, ring_poly = shapely.get_rings(polys, return_index=True)
    xy, vid = shapely.get_coordinates(rings, return_index=True)
    # drop each ring's closing vertex
    last = np.r_[vid[1:] != vid[:-1], True]
    keep = ~last
    return xy[keep], vid[keep], ring_poly


def _ring_links(ring: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per vertex: the next and previous vertex of its ring, its ring's first index and size."""
    n = len(ring)
    idx = np.arange(n)
    start = np.r_[True, ring[1:] != ring[:-1]]
    end = np.r_[ring[1:] != ring[:-1], True]
    first = np.maximum.accumulate(np.where(start, idx, 0))
    last = np.minimum.accumulate(np.where(end, idx, n)[::-1])[::-1]
    return np.where(end, first, idx + 1), np.where(start, last, idx - 1), first, last - first + 1


def _chord_growth(xy0, first0, size0, o_p, o_b, p, b) -> np.ndarray:
    """Largest distance of the input vertices strictly between ``o_p`` and ``o_b`` (along
    their ring) from the line through ``p`` and ``b``: the growth of that chord (module doc)."""
    count = np.mod(o_b - o_p - 1, size0[o_p])
    out = np.zeros(len(o_p))
    has = count > 0
    if not has.any():
        return out
    cnt = count[has]
    rep = np.repeat(np.arange(len(cnt)), cnt)
    offs = np.arange(len(rep)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    f = first0[o_p[has]][rep]
    q = xy0[f + np.mod(o_p[has][rep] - f + 1 + offs, size0[o_p[has]][rep])]
    pp, d = p[has][rep], (b - p)[has][rep]
    L = np.hypot(d[:, 0], d[:, 1])
    dist = np.abs(d[:, 0] * (q[:, 1] - pp[:, 1]) - d[:, 1] * (q[:, 0] - pp[:, 0])) / L
    out[has] = np.maximum.reduceat(dist, np.cumsum(cnt) - cnt)
    return out


def simplify_outward(
    xy: np.ndarray, ring: np.ndarray, max_growth: float
) -> tuple[np.ndarray, np.ndarray]:
    """Remove ring vertices where the ring turns right or goes straight (obstacle on the left),
    while every point added stays within ``max_growth`` of the input (module doc, step 2).

    Parameters
    ----------
    xy : numpy.ndarray
        ``(n, 2)`` vertices, rings one after the other, no closing vertex.
    ring : numpy.ndarray
        ``(n,)`` ring index of each vertex (non-decreasing).
    max_growth : float
        Largest distance, in the units of ``xy``, of an added point from the input region.

    Returns
    -------
    xy, ring : numpy.ndarray
        The remaining vertices; rings left with fewer than 3 vertices are dropped (a hole that
        closes).
    """
    xy0 = np.asarray(xy, dtype=float)
    ring = np.asarray(ring)
    if len(xy0) == 0:
        return xy0, ring
    ring0 = ring
    _, _, first0, size0 = _ring_links(ring)
    o = np.arange(len(xy0))  # input index of each remaining vertex of the rings still worked on
    # a ring without a removal in a round is the same in the next one, and so is everything
    # decided about it: it is set aside (``done``) and the rounds go on with the others
    done = []
    for _ in range(_MAX_ROUNDS):
        xy = xy0[o]
        n = len(o)
        nxt, prv, _, size = _ring_links(ring)
        p, a, b = xy[prv], xy, xy[nxt]
        cross = (a[:, 0] - p[:, 0]) * (b[:, 1] - a[:, 1]) - (a[:, 1] - p[:, 1]) * (
            b[:, 0] - a[:, 0]
        )
        L = np.hypot(b[:, 0] - p[:, 0], b[:, 1] - p[:, 1])
        cand = np.nonzero((cross <= 0) & (size > 3) & (L > 0))[0]
        if len(cand) == 0:
            break
        cost = np.full(n, np.inf)
        cost[cand] = _chord_growth(xy0, first0, size0, o[prv[cand]], o[nxt[cand]], p[cand], b[cand])
        ok = cost <= max_growth
        if not ok.any():
            break
        key = np.where(ok, cost, np.inf)
        idx = np.arange(n)
        # a strict total order (cost, index): local minima are never neighbours
        lt_prev = (key < key[prv]) | ((key == key[prv]) & (idx < prv))
        lt_next = (key < key[nxt]) | ((key == key[nxt]) & (idx < nxt))
        rm = ok & lt_prev & lt_next
        if not rm.any():
            break
        # never below a triangle: in a ring that would, only its first removal is done
        k = np.nonzero(rm)[0]
        cnt = np.bincount(ring[k], minlength=int(ring.max()) + 1)[ring[k]]
        too_many = size[k] - cnt < 3
        if too_many.any():
            _, firsts = np.unique(ring[k], return_index=True)
            later = np.ones(len(k), dtype=bool)
            later[firsts] = False
            rm[k[too_many & later]] = False
        changed = np.zeros(int(ring.max()) + 1, dtype=bool)
        changed[ring[rm]] = True
        active = changed[ring]
        done.append(o[~active])
        o, ring = o[active & ~rm], ring[active & ~rm]
    o = np.sort(np.concatenate([*done, o]))
    return xy0[o], ring0[o]


def _polygons_from_rings(xy, ring, ring_poly) -> list:
    """Shapely polygons (made valid) from simplified rings; the holes of a polygon whose shell
    was dropped are dropped too (step 3 adds back what they covered)."""
    if len(xy) == 0:
        return []
    ids, inv = np.unique(ring, return_inverse=True)
    rings = shapely.linearrings(xy, indices=inv)
    is_shell = np.r_[True, ring_poly[1:] != ring_poly[:-1]][ids]
    rp = ring_poly[ids]
    kept = np.isin(rp, rp[is_shell])  # a shell, or a hole of a shell that is there
    if not kept.any():
        return []
    # each polygon's rings in order, its shell first: built in one call
    arr = shapely.polygons(rings[kept], indices=np.unique(rp[kept], return_inverse=True)[1])
    bad = ~shapely.is_valid(arr)
    if bad.any():
        arr[bad] = shapely.make_valid(arr[bad])
    return list(arr)


def _union_covering(parts: list, boxes: np.ndarray):
    """The union of ``parts`` and, per box, whether no single part covers it (step 3).

    Only the parts that meet another part are united; the others are disjoint and kept as
    they are. A box covered by one part is
    inside the union; the others are reported, to be added back."""
    if not parts:
        return shapely.Polygon(), np.ones(len(boxes), dtype=bool)
    arr = np.array(parts, dtype=object)
    meets = meets_another(arr)
    united = polygons_of(shapely.union_all(arr[meets])) if meets.any() else []
    grown = shapely.multipolygons([*arr[~meets], *united])
    missed = np.ones(len(boxes), dtype=bool)
    # one query (the parts prepared): a box is rarely well inside a part, most share its edges,
    # so that a first pass for the boxes properly inside saved nothing
    _, bi = shapely.STRtree(boxes).query(arr, predicate="covers")
    missed[bi] = False
    return grown, missed


def grid_obstacles(
    grid: OccupancyGrid,
    bounds: tuple[float, float, float, float] | None = None,
    max_growth: float = 1.5,
):
    """Convex obstacle pieces [m] whose union covers every blocked pixel square of ``grid``.

    Parameters
    ----------
    grid : OccupancyGrid
    bounds : tuple, optional
        ``(xmin, ymin, xmax, ymax)`` [m] to clip to (default: the grid's extent).
    max_growth : float
        Largest distance [pixels] of a point of the pieces from the blocked pixel squares
        (module doc); 0 keeps the exact pixel outlines.

    Returns
    -------
    pieces : list of numpy.ndarray
        Convex CCW ``(K, 2)`` arrays [m], with disjoint interiors.
    region : shapely geometry
        Their union [m] (clipped to the bounds).
    """
    h, w = grid.blocked.shape
    rects = pixel_rectangles(grid.blocked)
    bnd = box(*(grid.extent if bounds is None else bounds))
    if len(rects) == 0:
        return [], shapely.Polygon()
    # pixel units: x = column, y = rows from the bottom (lattice points, exact in floats)
    boxes = shapely.box(rects[:, 2], h - 1 - rects[:, 1], rects[:, 3], h - rects[:, 0])
    exact = shapely.union_all(boxes)
    if max_growth > 0:
        xy, ring, ring_poly = _ring_arrays(exact)
        xy, ring = simplify_outward(xy, ring, max_growth)
        parts = _polygons_from_rings(xy, ring, ring_poly)
        grown, missed = _union_covering(parts, boxes)
        if missed.any():
            grown = shapely.union_all([grown, *boxes[missed]])
    else:
        grown = exact
    res = grid.resolution
    x0, y0 = grid.origin
    metres = shapely.transform(
        grown, lambda c: np.column_stack([x0 + c[:, 0] * res, y0 + c[:, 1] * res])
    )
    region = metres.intersection(bnd) if not bnd.covers(metres) else metres
    polys = polygons_of(region)
    valid = shapely.is_valid(np.array(polys, dtype=object)).tolist() if polys else []
    flat = [
        q
        for poly, ok in zip(polys, valid, strict=True)
        for q in ([poly] if ok else polygons_of(shapely.set_precision(poly, 1e-9)))
    ]
    return convex_pieces_many(flat), region
