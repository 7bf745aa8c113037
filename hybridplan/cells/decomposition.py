"""Convex cell decomposition of free space and its adjacency graph.

Two kinds: ``"triangular"`` (constrained Delaunay triangles, the paper's) and ``"merged"``
(Hertel-Mehlhorn: neighbouring triangles joined while the union stays convex, fewer and fatter
cells). Either kind can decompose the exact free space (``clearance=0``) or the free space
eroded by a clearance r, computed conservatively so that every point of every cell keeps at
least r from every obstacle and from the boundary.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from ..errors import DecompositionError
from ..geometry import halfspaces_many, inflated_polygons, meets_another, polygons_of, triangulate
from ..world.model import World
from .merge import edge_neighbors, merge_convex

__all__ = ["Cell", "Decomposition", "decompose", "KINDS", "eroded_free_space"]

KINDS = ("triangular", "merged")


@dataclass(frozen=True, eq=False)
class Cell:
    """A convex cell ``{x : H x <= b}``.

    Attributes
    ----------
    index : int
        Position in :attr:`Decomposition.cells`.
    vertices : numpy.ndarray
        ``(K, 2)`` CCW vertices [m]; edge ``k`` runs from vertex ``k`` to ``k + 1``.
    H, b : numpy.ndarray
        ``(K, 2)`` unit outward normals and ``(K,)`` offsets [m], row ``k`` for edge ``k``.
    neighbors : tuple of int
        Per edge, the index of the cell across it, or -1 for an obstacle or boundary edge.
    """

    index: int
    vertices: np.ndarray
    H: np.ndarray
    b: np.ndarray
    neighbors: tuple[int, ...]

    def edge(self, k: int) -> np.ndarray:
        """End points ``(2, 2)`` of edge ``k``."""
        return np.array([self.vertices[k], self.vertices[(k + 1) % len(self.vertices)]])

    def edge_to(self, j: int) -> int:
        """Index of the edge shared with cell ``j`` (the longest, if several)."""
        ks = [k for k, n in enumerate(self.neighbors) if n == j]
        if not ks:
            raise KeyError(f"cell {self.index} is not adjacent to cell {j}")
        if len(ks) == 1:  # the usual case: no lengths to compare
            return ks[0]
        return max(ks, key=lambda k: float(np.linalg.norm(np.diff(self.edge(k), axis=0))))

    @cached_property
    def area(self) -> float:
        """Area [m^2]."""
        return float(Polygon(self.vertices).area)

    @cached_property
    def centroid(self) -> np.ndarray:
        """Centroid ``(2,)`` [m] (read-only, computed once)."""
        c = Polygon(self.vertices).centroid
        out = np.array([c.x, c.y])
        out.flags.writeable = False  # cached: shared by every caller
        return out

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> bool:
        """True when ``p`` satisfies ``H p <= b + tol``."""
        return bool(np.all(self.H @ np.asarray(p, dtype=float) <= self.b + tol))


@dataclass(frozen=True, eq=False)
class Decomposition:
    """An exact convex partition of a free-space region, with adjacency.

    Attributes
    ----------
    cells : tuple of Cell
    kind : str
        ``"triangular"`` or ``"merged"``.
    clearance : float
        Erosion radius r [m] of the decomposed region (0: the exact free space).
    region : shapely geometry
        The region that the cells partition.
    """

    cells: tuple[Cell, ...]
    kind: str
    clearance: float
    region: object

    @cached_property
    def adjacency(self) -> list[tuple[int, int]]:
        """Pairs ``(i, j)``, ``i < j``, of cells sharing an edge."""
        pairs = {
            (min(c.index, n), max(c.index, n)) for c in self.cells for n in c.neighbors if n >= 0
        }
        return sorted(pairs)

    @cached_property
    def neighbour_lists(self) -> list[list[int]]:
        """Per cell, the cells adjacent to it (in the order of :attr:`adjacency`)."""
        nbrs: list[list[int]] = [[] for _ in self.cells]
        for i, j in self.adjacency:
            nbrs[i].append(j)
            nbrs[j].append(i)
        return nbrs

    @cached_property
    def components(self) -> np.ndarray:
        """Connected-component label of each cell in the adjacency graph (read-only)."""
        import scipy.sparse as sp
        from scipy.sparse.csgraph import connected_components

        n = len(self.cells)
        if not self.adjacency:
            label = np.arange(n)
        else:
            a = np.array(self.adjacency)
            g = sp.coo_matrix((np.ones(len(a)), (a[:, 0], a[:, 1])), shape=(n, n))
            label = connected_components(g, directed=False)[1]
        label.flags.writeable = False
        return label

    def shared_edge(self, i: int, j: int) -> np.ndarray:
        """The segment ``(2, 2)`` shared by cells ``i`` and ``j``."""
        return self.cells[i].edge(self.cells[i].edge_to(j))

    @cached_property
    def _stack(self):
        H = np.concatenate([c.H for c in self.cells])
        b = np.concatenate([c.b for c in self.cells])
        starts = np.cumsum([0] + [len(c.b) for c in self.cells[:-1]])
        return H, b, starts

    def slack(self, p: np.ndarray) -> np.ndarray:
        """Per cell, ``max(H p - b)`` [m]: <= 0 inside, the violation outside."""
        H, b, starts = self._stack
        return np.maximum.reduceat(H @ np.asarray(p, dtype=float) - b, starts)

    def locate(self, p: np.ndarray, tol: float = 1e-7) -> int | None:
        """Index of the cell holding ``p`` (the most interior one), or None."""
        s = self.slack(p)
        i = int(np.argmin(s))
        return i if s[i] <= tol else None

    def to_dict(self) -> dict:
        """``{"cells", "adjacency", "kind", "clearance"}``, JSON-ready."""
        return {
            "cells": [c.vertices.tolist() for c in self.cells],
            "adjacency": [list(p) for p in self.adjacency],
            "kind": self.kind,
            "clearance": self.clearance,
        }


def _tangent_patch(world: World, p: np.ndarray, r: float):
    """A convex region around ``p`` whose points all keep >= r from obstacles and bounds.

    Used when ``p`` (a start or goal, validated at exactly >= r) falls in the small bulge by
    which the conservative erosion over-approximates the true r-offset.
    """
    xmin, ymin, xmax, ymax = world.bounds
    h = 2.0 * r + 1e-3
    rows = [
        (np.array([1.0, 0.0]), min(xmax - r, p[0] + h)),
        (np.array([-1.0, 0.0]), -max(xmin + r, p[0] - h)),
        (np.array([0.0, 1.0]), min(ymax - r, p[1] + h)),
        (np.array([0.0, -1.0]), -max(ymin + r, p[1] - h)),
    ]
    for o in world.obstacles:
        poly = Polygon(o)
        d = poly.distance(_pt(p))
        if d > 3 * r + 2 * h:
            continue
        q = _nearest_on(poly, p)
        n = p - q
        nn = np.linalg.norm(n)
        if nn < 1e-12:
            continue
        n /= nn
        rows.append((-n, -(float(n @ q) + r)))
    H = np.array([row[0] for row in rows])
    b = np.array([row[1] for row in rows])
    from ..geometry import clip_convex

    big = np.array(
        [[p[0] - h, p[1] - h], [p[0] + h, p[1] - h], [p[0] + h, p[1] + h], [p[0] - h, p[1] + h]]
    )
    v = clip_convex(big, H, b)
    return Polygon(v) if len(v) else Polygon()


def _pt(p):
    from shapely.geometry import Point

    return Point(float(p[0]), float(p[1]))


def _nearest_on(poly: Polygon, p: np.ndarray) -> np.ndarray:
    from shapely.ops import nearest_points

    q = nearest_points(poly, _pt(p))[0]
    return np.array([q.x, q.y])


def eroded_free_space(world: World, r: float, sides: int = 12):
    """Free space whose every point keeps >= r from obstacles and bounds (conservative).

    Obstacles are inflated by the circumscribed ``sides``-gon of the disc (not by chords of
    arcs, which would cut into the margin); the bounds are shrunk exactly. The start and goal,
    validated at >= r, are always covered.
    """
    if r <= 0:
        return world.free_space
    region = eroded_map_space(world, r, sides)
    patches = []
    for pose in _uncovered_poses(world, region):
        patch = _tangent_patch(world, pose.xy, r)
        if not patch.is_empty:
            patches.append(patch)
    if patches:
        region = unary_union([region, *patches])
    return region


def eroded_map_space(world: World, r: float, sides: int = 12):
    """The conservative free space of :func:`eroded_free_space` without the patches about
    the poses: it depends on the map and ``r`` only, and is computed once per map
    (:meth:`~hybridplan.world.model.World.memo`)."""

    def make():
        xmin, ymin, xmax, ymax = world.bounds
        if xmax - xmin <= 2 * r or ymax - ymin <= 2 * r:
            return Polygon()
        inner = box(xmin + r, ymin + r, xmax - r, ymax - r)
        if not world.obstacles:
            return inner
        grown = inflated_polygons(list(world.obstacles), r, sides)
        return inner.difference(union_of_overlapping(grown))

    return world.memo(("eroded", float(r), int(sides)), make)


#: Below this many polygons :func:`union_of_overlapping` is ``shapely.union_all`` itself (as
#: fast there), so that the regions and cells of small worlds are the ones they always were.
UNITE_ALL_BELOW = 256


def union_of_overlapping(polys: np.ndarray):
    """The union of the shapely polygons ``polys`` as one (multi)polygon: only those that meet
    another one are united (shapely), the others are disjoint from all and kept as they are
    (``shapely.union_all`` of all below :data:`UNITE_ALL_BELOW` polygons).

    The same point set as ``shapely.union_all(polys)``; the rings come in another order (and
    where united, with other roundings of their crossings). A map's inflated obstacles are
    mostly apart: of a 1024 x 1024 street map's 1359, 134 meet another, and the eroded free
    space (union and difference) took 24 ms instead of 123."""
    if len(polys) == 0:
        return Polygon()
    if len(polys) < UNITE_ALL_BELOW:
        return shapely.union_all(polys)
    meets = meets_another(polys)
    united = polygons_of(shapely.union_all(polys[meets])) if meets.any() else []
    return shapely.multipolygons([*polys[~meets], *united])


def _uncovered_poses(world: World, region) -> list:
    """The start and goal poses that ``region`` does not cover (to within 1e-9 m)."""
    return [
        pose
        for pose in (world.start, world.goal)
        if region.is_empty or region.distance(_pt(pose.xy)) > 1e-9
    ]


def _build_cells(polys: list[np.ndarray]) -> tuple[Cell, ...]:
    """The cells of the CCW polygons ``polys``: their halfspaces and, per edge, the cell across
    it (the last one holding the reversed edge, end points compared as nanometre keys)."""
    sizes = np.fromiter(map(len, polys), dtype=np.int64, count=len(polys))
    v = np.concatenate(polys) if polys else np.zeros((0, 2))
    Hall, ball = halfspaces_many(v, sizes)  # as geometry.halfspaces, row by row the same
    nb = edge_neighbors(v, sizes).tolist()
    ends = np.cumsum(sizes).tolist()
    return tuple(
        Cell(
            index=i,
            vertices=p,
            H=Hall[e - k : e],
            b=ball[e - k : e],
            neighbors=tuple(nb[e - k : e]),
        )
        for i, (p, e, k) in enumerate(zip(polys, ends, sizes.tolist(), strict=True))
    )


def without_slivers(tris: list[np.ndarray]) -> list[np.ndarray]:
    """The triangles whose three corners are three distinct nanometre keys (as the cells'
    vertices and neighbours are compared, :mod:`~hybridplan.cells.merge`).

    Where GEOS gives one corner of the region as two floats a few 1e-14 m apart, a
    triangle can span them: of zero area once its corners are taken as keys, it would be a
    cell through one vertex twice, and it would leave the merge to its slow list form."""
    if not tris:
        return tris
    k = np.rint(np.asarray(tris) * 1e9).astype(np.int64)
    same = lambda i, j: (k[:, i] == k[:, j]).all(axis=1)  # noqa: E731
    sliver = same(0, 1) | same(1, 2) | same(0, 2)
    if not sliver.any():
        return tris
    return [t for t, s in zip(tris, sliver.tolist(), strict=True) if not s]


#: Free-space polygons with more vertices than this are triangulated in strips (see
#: :func:`hybridplan.geometry.triangulate`): the constrained Delaunay triangulation's cost grows
#: about quadratically with the vertices of one polygon.
TILE_VERTICES = 2000


def decompose(world: World, kind: str = "merged", clearance: float = 0.0) -> Decomposition:
    """Decompose the free space of ``world`` (eroded by ``clearance`` [m]) into convex cells.

    Parameters
    ----------
    world : World
    kind : {"triangular", "merged"}
        Constrained Delaunay triangles, or triangles merged into larger convex cells.
    clearance : float
        Erosion radius r [m]; 0 decomposes the exact free space.

    Returns
    -------
    Decomposition
        The cells and their adjacency. Without a start or goal to patch in, the same object
        is returned for the same map, kind and clearance (made once per map).

    Raises
    ------
    DecompositionError
        For an unknown kind, or when the (eroded) free space is empty.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> dec = hp.decompose(world, "merged", world.clearance)
    >>> dec.kind, len(dec.cells), len(dec.adjacency)
    ('merged', 76, 83)
    """
    if kind not in KINDS:
        raise DecompositionError(f"unknown decomposition kind {kind!r}; valid: {', '.join(KINDS)}")
    if clearance <= 0 or not _uncovered_poses(world, eroded_map_space(world, clearance)):
        # no patch about a pose: the cells depend on the map only, made once per map
        key = ("decomposition", kind, float(clearance))
        return world.memo(key, lambda: _decompose_region(world, kind, clearance))
    return _decompose_region(world, kind, clearance)


def _decompose_region(world: World, kind: str, clearance: float) -> Decomposition:
    """:func:`decompose` without the per-map store."""
    region = eroded_free_space(world, clearance) if clearance > 0 else world.free_space
    if region.is_empty or region.area <= 0:
        raise DecompositionError(
            f"no free space is left after keeping {clearance:.3f} m from obstacles and bounds"
        )
    tris = without_slivers(triangulate(region, TILE_VERTICES))
    if not tris:
        raise DecompositionError("triangulation of free space produced no cells")
    polys = merge_convex(tris) if kind == "merged" else tris
    return Decomposition(cells=_build_cells(polys), kind=kind, clearance=clearance, region=region)
