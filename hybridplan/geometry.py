"""Small planar-geometry helpers shared by the world model and the decompositions.

Polygons are ``(K, 2)`` float arrays of vertices in counter-clockwise order, without a
repeated closing vertex.
"""

from __future__ import annotations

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
]

_EPS = 1e-9


def signed_area(vertices: np.ndarray) -> float:
    """Signed area [m^2] of a polygon (positive when counter-clockwise)."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def orient_ccw(vertices: np.ndarray) -> np.ndarray:
    """Return ``vertices`` in counter-clockwise order (a copy, float64)."""
    v = np.asarray(vertices, dtype=float)
    return v[::-1].copy() if signed_area(v) < 0 else v.copy()


def is_convex(vertices: np.ndarray, tol: float = 1e-9) -> bool:
    """True when the counter-clockwise polygon has no reflex vertex (collinear allowed)."""
    v = np.asarray(vertices, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    scale = np.linalg.norm(e, axis=1) * np.linalg.norm(np.roll(e, -1, axis=0), axis=1)
    return bool(np.all(cross >= -tol * np.maximum(scale, 1e-300)))


def halfspaces(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H-representation ``H x <= b`` of a convex CCW polygon, one unit-normal row per edge.

    Zero-length edges give a zero row with ``b = 0`` (never active), so that row ``k``
    always corresponds to the edge from vertex ``k`` to vertex ``k + 1``.
    """
    v = np.asarray(vertices, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    n = np.column_stack([e[:, 1], -e[:, 0]])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > _EPS
    H = np.zeros_like(n)
    H[ok] = n[ok] / norm[ok, None]
    b = np.einsum("ij,ij->i", H, v)
    return H, b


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


def triangulate(geom) -> list[np.ndarray]:
    """Constrained Delaunay triangles of a polygonal region, each CCW ``(3, 2)``."""
    tris = []
    for poly in polygons_of(geom):
        for t in shapely.constrained_delaunay_triangles(poly).geoms:
            v = np.asarray(t.exterior.coords)[:-1]
            if len(v) == 3 and abs(signed_area(v)) > 1e-14:
                tris.append(orient_ccw(v))
    return tris


def _key(p: np.ndarray, scale: float = 1e9) -> tuple[int, int]:
    return (int(round(p[0] * scale)), int(round(p[1] * scale)))


def merge_convex(polys: list[np.ndarray]) -> list[np.ndarray]:
    """Hertel-Mehlhorn merge: join neighbours across shared edges while the union stays convex.

    The input polygons must form a conforming partition (neighbours share whole edges with
    identical end points, as a constrained Delaunay triangulation does). Vertices are kept,
    including collinear ones, so that the result is still conforming.
    """
    cells: dict[int, list[tuple[int, int]]] = {}
    coords: dict[tuple[int, int], np.ndarray] = {}
    for i, p in enumerate(polys):
        ks = []
        for q in p:
            k = _key(q)
            coords.setdefault(k, np.asarray(q, dtype=float))
            ks.append(k)
        cells[i] = ks
    edge_owner: dict[tuple, int] = {}
    for i, ks in cells.items():
        for a, b in zip(ks, ks[1:] + ks[:1], strict=True):
            edge_owner[(a, b)] = i

    def arr(ks: list) -> np.ndarray:
        return np.array([coords[k] for k in ks])

    # Process longest shared edges first: removing long diagonals gives fatter cells.
    shared = []
    for (a, b), i in edge_owner.items():
        j = edge_owner.get((b, a))
        if j is not None and i < j:
            shared.append((float(np.linalg.norm(coords[a] - coords[b])), a, b))
    shared.sort(reverse=True)
    for _, a, b in shared:
        i = edge_owner.get((a, b))
        j = edge_owner.get((b, a))
        if i is None or j is None or i == j:
            continue
        A, B = cells[i], cells[j]
        ia = A.index(a)
        A_rot = A[ia + 1 :] + A[: ia + 1]  # ... ends with a; starts after a, i.e. at b
        jb = B.index(b)
        B_rot = B[jb + 1 :] + B[: jb + 1]  # ends with b, starts at a
        merged = A_rot + B_rot[1:-1]  # b ... a, then B's vertices strictly between a and b
        if not is_convex(arr(merged)):
            continue
        cells[i] = merged
        del cells[j]
        for x, y in zip(merged, merged[1:] + merged[:1], strict=True):
            edge_owner[(x, y)] = i
        edge_owner.pop((a, b), None)
        edge_owner.pop((b, a), None)
    return [arr(ks) for ks in cells.values()]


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
