"""Small planar-geometry helpers shared by the world model and the decompositions.

Polygons are ``(K, 2)`` float arrays of vertices in counter-clockwise order, without a
repeated closing vertex.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

__all__ = [
    "orient_ccw",
    "signed_area",
    "is_convex",
    "halfspaces",
    "clip_convex",
    "polygons_of",
    "convex_pieces",
    "merge_convex",
    "triangulate",
    "inflate_convex",
    "inflate_convex_many",
    "inflated_polygons",
    "convex_pieces_many",
    "ccw_order",
    "meets_another",
    "halfspaces_many",
]

_EPS = 1e-9


def _next(v: np.ndarray) -> np.ndarray:
    """Vertices shifted by one (``v[k + 1]``, cyclic); cheaper than ``np.roll``."""
    return np.concatenate([v[1:], v[:1]])


def signed_area(vertices: np.ndarray) -> float:
    """Signed area [m^2] of a polygon (positive when counter-clockwise)."""
    v = np.asarray(vertices, dtype=float)
    w = _next(v)
    return 0.5 * float(np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))


def orient_ccw(vertices: np.ndarray) -> np.ndarray:
    """Return ``vertices`` in counter-clockwise order (a copy, float64)."""
    v = np.asarray(vertices, dtype=float)
    return v[::-1].copy() if signed_area(v) < 0 else v.copy()


def is_convex(vertices: np.ndarray, tol: float = 1e-9) -> bool:
    """True when the counter-clockwise polygon has no reflex vertex (collinear allowed)."""
    v = np.asarray(vertices, dtype=float)
    e = _next(v) - v
    en = _next(e)
    cross = e[:, 0] * en[:, 1] - e[:, 1] * en[:, 0]
    scale = np.linalg.norm(e, axis=1) * np.linalg.norm(en, axis=1)
    return bool(np.all(cross >= -tol * np.maximum(scale, 1e-300)))


def halfspaces(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H-representation ``H x <= b`` of a convex CCW polygon, one unit-normal row per edge.

    Zero-length edges give a zero row with ``b = 0`` (never active), so that row ``k``
    always corresponds to the edge from vertex ``k`` to vertex ``k + 1``.
    """
    v = np.asarray(vertices, dtype=float)
    return _edge_rows(v, _next(v) - v)


def _edge_rows(v: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals of the edges ``e`` starting at the vertices ``v`` (CCW), and
    their offsets; a zero-length edge gives a zero row with ``b = 0``."""
    n = np.column_stack([e[:, 1], -e[:, 0]])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > _EPS
    H = np.zeros_like(n)
    H[ok] = n[ok] / norm[ok, None]
    return H, np.einsum("ij,ij->i", H, v)


def halfspaces_many(vertices: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`halfspaces` of many polygons at once: ``vertices`` stacks them, ``sizes`` gives
    their vertex counts; returns the stacked ``H`` and ``b`` (split them at ``cumsum(sizes)``)."""
    v = np.asarray(vertices, dtype=float)
    sizes = np.asarray(sizes, dtype=int)
    first = np.repeat(np.cumsum(sizes) - sizes, sizes)
    idx = np.arange(len(v))
    nxt = np.where(idx + 1 - first < np.repeat(sizes, sizes), idx + 1, first)
    return _edge_rows(v, v[nxt] - v)


def clip_convex(vertices: np.ndarray, H: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersect a convex polygon with the half-planes ``H x <= b`` (Sutherland-Hodgman).

    Returns the (possibly empty, shape ``(0, 2)``) clipped polygon.
    """
    poly = np.asarray(vertices, dtype=float)
    for h, c in zip(H, b, strict=True):
        if not np.any(h):
            continue
        if len(poly) == 0:
            break
        s = poly @ h - c
        inside = s <= 1e-12
        if inside.all():
            continue
        out = []
        k = len(poly)
        for i in range(k):
            j = (i + 1) % k
            if inside[i]:
                out.append(poly[i])
            if inside[i] != inside[j]:
                t = s[i] / (s[i] - s[j])
                out.append(poly[i] + t * (poly[j] - poly[i]))
        poly = np.array(out, dtype=float).reshape(-1, 2)
    if len(poly) < 3 or abs(signed_area(poly)) < 1e-14:
        return np.zeros((0, 2))
    return poly


def polygons_of(geom) -> list[Polygon]:
    """The non-empty polygons of a shapely geometry (Polygon, MultiPolygon or collection)."""
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if not g.is_empty]
    out: list[Polygon] = []
    for g in getattr(geom, "geoms", []):
        out.extend(polygons_of(g))
    return out


def _cuts_agree(pieces: list, cuts: list[float], axis: int) -> bool:
    """True when, for every cut ``k``, strips ``k`` and ``k + 1`` have the same vertices on
    it (coordinate ``axis`` equal to the cut; no vertex of the cut polygon is there)."""
    xy, which = shapely.get_coordinates(np.array(pieces, dtype=object), return_index=True)
    c = np.asarray(cuts)
    k = np.minimum(np.searchsorted(c, xy[:, axis]), len(c) - 1)
    on = c[k] == xy[:, axis]
    k, which, other = k[on], which[on], xy[on, 1 - axis]
    left, right = which == k, which == k + 1
    if not np.all(left | right):
        return False
    side = lambda m: np.unique(np.column_stack([k[m], other[m]]), axis=0)  # noqa: E731
    return bool(np.array_equal(side(left), side(right)))


def _strips(poly: Polygon, max_vertices: int) -> list[Polygon]:
    """``poly`` cut into strips across its longer side, each with about ``max_vertices / 2``
    of its vertices (``[poly]`` when it has at most ``max_vertices``).

    Neighbouring strips share their cut line, so the pieces of both sides have the same
    vertices on it and their triangulations conform.
    """
    n = int(shapely.get_num_coordinates(poly))
    if n <= max_vertices:
        return [poly]
    x0, y0, x1, y1 = poly.bounds
    axis = 0 if x1 - x0 >= y1 - y0 else 1
    c = np.sort(shapely.get_coordinates(poly)[:, axis])
    k = math.ceil(2 * n / max_vertices)
    cuts = []
    for j in (np.arange(1, k) * n) // k:
        a, b = c[j - 1], c[j]
        nxt = c[c > a]
        if b == a and len(nxt):  # cut between two distinct coordinates, never through a vertex
            b = nxt[0]
        if b > a and (not cuts or 0.5 * (a + b) > cuts[-1]):
            cuts.append(0.5 * (a + b))
    lo, hi = (x0, x1) if axis == 0 else (y0, y1)
    ends = [lo - 1.0, *cuts, hi + 1.0]
    o0, o1 = (y0, y1) if axis == 0 else (x0, x1)
    rects = [
        (a, o0 - 1.0, b, o1 + 1.0) if axis == 0 else (o0 - 1.0, a, o1 + 1.0, b)
        for a, b in zip(ends[:-1], ends[1:], strict=True)
    ]
    # GEOS's rectangle clip (several times faster than the overlay) is not promised valid,
    # and computes a crossing of a cut from either end of the edge: when a strip is not
    # valid, or the two sides of a cut do not have the same vertices on it, all the strips
    # are cut by the overlay instead
    pieces = [shapely.clip_by_rect(poly, *r) for r in rects]
    if not (
        shapely.is_valid(np.array(pieces, dtype=object)).all()
        and _cuts_agree(pieces, ends[1:-1], axis)
    ):
        pieces = shapely.intersection(poly, [shapely.box(*r) for r in rects])
    out: list[Polygon] = []
    for piece in pieces:
        out.extend(polygons_of(piece))
    return out


def triangulate(geom, max_vertices: int | None = None) -> list[np.ndarray]:
    """Constrained Delaunay triangles of a polygonal region, each CCW ``(3, 2)``.

    With ``max_vertices``, a polygon with more vertices is first cut into strips of about
    half that many (:func:`_strips`): the triangulation's cost grows faster than its size
    (ear clipping), so long corridors and large maps are triangulated strip by strip.
    """
    tris = []
    polys = polygons_of(geom)
    if max_vertices is not None:
        polys = [q for p in polys for q in _strips(p, max_vertices)]
    for poly in polys:
        parts = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
        if len(parts) == 0:
            continue
        T = shapely.get_coordinates(parts).reshape(-1, 4, 2)[:, :3]
        a, b, c = T[:, 0], T[:, 1], T[:, 2]
        area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (
            c[:, 0] - a[:, 0]
        )
        T = np.where((area2 < 0)[:, None, None], T[:, ::-1], T)
        tris.extend(T[np.abs(area2) > 2e-14])
    return tris


def merge_convex(polys: list[np.ndarray]) -> list[np.ndarray]:
    """Hertel-Mehlhorn merge of a conforming partition into convex polygons; see
    :func:`hybridplan.cells.merge.merge_convex`."""
    from .cells.merge import merge_convex as merge

    return merge(polys)


def convex_pieces(poly: Polygon) -> list[np.ndarray]:
    """Split a simple polygon (holes allowed) into convex CCW pieces."""
    v = orient_ccw(np.asarray(poly.exterior.coords)[:-1])
    if not poly.interiors and is_convex(v):
        return [v]
    return merge_convex(triangulate(poly))


def inflate_convex(vertices: np.ndarray, r: float, sides: int = 12) -> np.ndarray:
    """A convex polygon that *contains* the Minkowski sum of ``vertices`` with a disc of radius r.

    The disc is replaced by the regular ``sides``-gon circumscribed about it (apothem ``r``),
    so the result is conservative: every point outside it is at distance >= r from the polygon.
    """
    if r <= 0:
        return orient_ccw(vertices)
    ang = (np.arange(sides) + 0.5) * (2 * np.pi / sides)
    R = r / np.cos(np.pi / sides)
    disc = R * np.column_stack([np.cos(ang), np.sin(ang)])
    pts = (np.asarray(vertices)[:, None, :] + disc[None, :, :]).reshape(-1, 2)
    hull = shapely.MultiPoint(pts).convex_hull
    return orient_ccw(np.asarray(hull.exterior.coords)[:-1])


def inflate_convex_many(polys: list[np.ndarray], r: float, sides: int = 12) -> list[np.ndarray]:
    """:func:`inflate_convex` of many polygons at once (one vectorised convex-hull call; the
    same vertices in the same order)."""
    if not polys or r <= 0:
        return [inflate_convex(v, r, sides) for v in polys]
    xy, sizes = _inflated_rings(polys, r, sides)
    return np.split(xy, np.cumsum(sizes)[:-1])


def inflated_polygons(polys: list[np.ndarray], r: float, sides: int = 12) -> np.ndarray:
    """Shapely polygons of :func:`inflate_convex_many` (``r > 0``), built in one call: the same
    geometries as ``Polygon(v)`` of each of its arrays."""
    if len(polys) == 0:
        return np.zeros(0, dtype=object)
    xy, sizes = _inflated_rings(polys, r, sides)
    return shapely.polygons(
        shapely.linearrings(xy, indices=np.repeat(np.arange(len(sizes)), sizes))
    )


def _inflated_rings(polys: list[np.ndarray], r: float, sides: int) -> tuple[np.ndarray, np.ndarray]:
    """The vertices of every inflated polygon stacked, CCW, and their counts.

    The hull of each polygon's points is taken as the hull of a line string through them
    (GEOS hulls the coordinates, the same as of a multi-point, without making a point geometry
    for each); each ring is turned as :func:`orient_ccw` turns it."""
    ang = (np.arange(sides) + 0.5) * (2 * np.pi / sides)
    R = r / np.cos(np.pi / sides)
    disc = R * np.column_stack([np.cos(ang), np.sin(ang)])
    sizes = np.fromiter(map(len, polys), dtype=np.int64, count=len(polys))
    pts = (np.concatenate(polys)[:, None, :] + disc[None, :, :]).reshape(-1, 2)
    owner = np.repeat(np.arange(len(polys)), sizes * sides)
    hulls = shapely.convex_hull(shapely.linestrings(pts, indices=owner))
    xy, idx = shapely.get_coordinates(hulls, return_index=True)
    last = np.r_[idx[1:] != idx[:-1], True]  # drop each ring's closing vertex
    xy, idx = xy[~last], idx[~last]
    counts = np.bincount(idx, minlength=len(polys))
    return xy[ccw_order(xy, counts)], counts


def ccw_order(xy: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """The rows of stacked rings ``xy`` (``sizes`` vertices each, no closing vertex) that put
    every ring in the order :func:`orient_ccw` gives it: reversed where its signed area is
    negative.

    The areas are summed for all rings at once; where a sum is within its rounding error of
    0 the ring's sign is taken from :func:`signed_area` itself, so that every ring is turned
    exactly as :func:`orient_ccw` turns it."""
    n = len(xy)
    sizes = np.asarray(sizes, dtype=np.int64)
    first = np.cumsum(sizes) - sizes
    start = np.repeat(first, sizes)
    idx = np.arange(n)
    nxt = np.where(idx + 1 - start < np.repeat(sizes, sizes), idx + 1, start)
    terms = xy[:, 0] * xy[nxt, 1] - xy[nxt, 0] * xy[:, 1]
    nonempty = sizes > 0
    area2 = np.zeros(len(sizes))
    scale = np.zeros(len(sizes))
    area2[nonempty] = np.add.reduceat(terms, first[nonempty])
    scale[nonempty] = np.add.reduceat(np.abs(terms), first[nonempty])
    flip = area2 < 0
    unsure = np.flatnonzero(np.abs(area2) <= 1e-8 * scale)
    for k in unsure.tolist():
        flip[k] = signed_area(xy[first[k] : first[k] + sizes[k]]) < 0
    rev = np.repeat(flip, sizes)
    # a reversed ring: row start + size - 1 - (i - start)
    end = np.repeat(first + sizes - 1, sizes)
    return np.where(rev, end - (idx - start), idx)


def convex_pieces_many(polys: list[Polygon]) -> list[np.ndarray]:
    """``[piece for p in polys for piece in convex_pieces(p)]``: the polygons without holes
    that are convex are recognised for all at once (the same vertex arrays as
    :func:`convex_pieces` gives them); the others go through :func:`convex_pieces`."""
    if not polys:
        return []
    arr = np.array(polys, dtype=object)
    xy, idx = shapely.get_coordinates(shapely.get_exterior_ring(arr), return_index=True)
    last = np.r_[idx[1:] != idx[:-1], True]  # drop each ring's closing vertex
    xy, idx = xy[~last], idx[~last]
    sizes = np.bincount(idx, minlength=len(arr))
    v = xy[ccw_order(xy, sizes)]
    first = np.cumsum(sizes) - sizes
    start = np.repeat(first, sizes)
    i = np.arange(len(v))
    nxt = np.where(i + 1 - start < np.repeat(sizes, sizes), i + 1, start)
    e = v[nxt] - v  # as is_convex, ring by ring
    en = e[nxt]
    cross = e[:, 0] * en[:, 1] - e[:, 1] * en[:, 0]
    scale = np.linalg.norm(e, axis=1) * np.linalg.norm(en, axis=1)
    reflex = cross < -_EPS * np.maximum(scale, 1e-300)
    has_reflex = np.bincount(idx[reflex], minlength=len(arr)) > 0
    plain = (shapely.get_num_interior_rings(arr) == 0) & ~has_reflex & (sizes > 0)
    ends = (first + sizes).tolist()
    out: list[np.ndarray] = []
    for k, ok in enumerate(plain.tolist()):
        if ok:
            out.append(v[first[k] : ends[k]].copy())
        else:
            out.extend(convex_pieces(polys[k]))
    return out


def meets_another(geoms: np.ndarray) -> np.ndarray:
    """Per geometry of ``geoms``, whether it intersects another one of them.

    The pairs whose envelopes meet (one ``STRtree`` query) are tested once each, the first of
    each pair prepared: the same answers as a query with ``predicate="intersects"``, which
    prepares every geometry in turn and tests each pair both ways (a map's border wall, whose
    envelope holds every other obstacle, made that 18 ms of a 1024 x 1024 street map's load;
    this takes 1.6)."""
    geoms = np.asarray(geoms, dtype=object)
    out = np.zeros(len(geoms), dtype=bool)
    if len(geoms) < 2:
        return out
    a, b = shapely.STRtree(geoms).query(geoms)
    first = a < b
    a, b = a[first], b[first]
    if len(a) == 0:
        return out
    shapely.prepare(geoms[np.unique(a)])
    hit = shapely.intersects(geoms[a], geoms[b])
    out[a[hit]] = True
    out[b[hit]] = True
    return out
