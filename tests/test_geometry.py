"""The many-polygon forms of the geometry functions give what their one-polygon forms give, and
the strips of a large region are cut so that their triangulations conform.

``ccw_order``, ``convex_pieces_many`` and ``inflated_polygons`` are compared value for value
(vertex arrays, WKB) with ``orient_ccw``, ``convex_pieces`` and ``Polygon(inflate_convex(...))``
on map obstacles, random polygons and rings of area zero; the strips are checked for validity,
exact cover and the same vertices on both sides of every cut, and for the overlay fallback.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from hybridplan import geometry
from hybridplan.geometry import (
    ccw_order,
    convex_pieces,
    convex_pieces_many,
    inflate_convex,
    inflate_convex_many,
    inflated_polygons,
    orient_ccw,
    polygons_of,
)
from hybridplan.world.generators import random_world
from hybridplan.world.gridpoly import grid_obstacles
from hybridplan.world.mapgen import rooms_image, street_image
from hybridplan.world.maps import OccupancyGrid
from hybridplan.world.model import world_from_dict


def _map_obstacles(kind: str, n: int, seed: int):
    img = street_image(n, n, seed=seed) if kind == "street" else rooms_image(n, n, seed=seed)
    grid = OccupancyGrid(img != 254, 1.0 if kind == "street" else 0.1, (0.0, 0.0))
    return grid_obstacles(grid)


def _random_rings(seed: int, count: int = 60) -> list[np.ndarray]:
    """Star-shaped rings of 3 to 12 vertices, clockwise or counter-clockwise at random."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        k = int(rng.integers(3, 13))
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(0.2, 2.0, k)
        v = np.column_stack([r * np.cos(a), r * np.sin(a)]) + rng.uniform(-50, 50, 2)
        out.append(v[::-1] if rng.random() < 0.5 else v)
    return out


@pytest.mark.parametrize("seed", range(3))
def test_ccw_order_turns_every_ring_as_orient_ccw(seed):
    rings = _random_rings(seed)
    # rings of area zero (collinear, or a vertex repeated), where the sign is rounding
    rings += [np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), np.array([[3.0, 1.0]] * 3)]
    rings += [np.array([[0.1, 0.1], [0.7, 0.3], [1.3, 0.5], [0.4, 0.2]]) * 1e7]
    xy = np.concatenate(rings)
    sizes = np.array([len(r) for r in rings])
    got = np.split(xy[ccw_order(xy, sizes)], np.cumsum(sizes)[:-1])
    for r, g in zip(rings, got, strict=True):
        assert np.array_equal(g, orient_ccw(r))


@pytest.mark.parametrize(("kind", "seed"), [("street", 0), ("street", 3), ("rooms", 1)])
def test_convex_pieces_many_equals_convex_pieces_on_maps(kind, seed):
    _, region = _map_obstacles(kind, 256, seed)
    polys = polygons_of(region)
    want = [q for p in polys for q in convex_pieces(p)]
    got = convex_pieces_many(polys)
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert g.dtype == w.dtype and np.array_equal(g, w)


def test_convex_pieces_many_on_holes_and_non_convex_polygons():
    ring = Polygon([(0, 0), (6, 0), (6, 6), (0, 6)], [[(2, 2), (4, 2), (4, 4), (2, 4)]])
    ell = Polygon([(10, 0), (14, 0), (14, 1), (11, 1), (11, 4), (10, 4)])  # CCW, non-convex
    cw = Polygon([(20, 0), (20, 3), (23, 3), (23, 0)])  # clockwise square
    polys = [ring, ell, cw, *[Polygon(v) for v in _random_rings(7, 20)]]
    polys = [p if p.is_valid else shapely.make_valid(p) for p in polys]
    polys = [q for p in polys for q in polygons_of(p)]
    want = [q for p in polys for q in convex_pieces(p)]
    got = convex_pieces_many(polys)
    assert len(got) == len(want) and len(got) > len(polys)
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


@pytest.mark.parametrize("r", [1e-3, 0.3, 2.5])
def test_inflated_polygons_equal_the_one_by_one_hulls(r):
    pieces, _ = _map_obstacles("street", 200, 2)
    world = world_from_dict(random_world(4, n_obstacles=25))
    for polys in (pieces, list(world.obstacles)):
        want = [inflate_convex(v, r) for v in polys]
        many = inflate_convex_many(polys, r)
        assert all(np.array_equal(a, b) for a, b in zip(many, want, strict=True))
        geoms = inflated_polygons(polys, r)
        assert len(geoms) == len(want)
        assert all(
            shapely.to_wkb(g) == shapely.to_wkb(Polygon(w))
            for g, w in zip(geoms, want, strict=True)
        )


def _eroded_street(n: int = 384):
    """The largest polygon of a street map's free space eroded by 0.4 m (as the decomposition
    makes it), about 2000 vertices at ``n = 384``."""
    from hybridplan.cells.decomposition import union_of_overlapping

    pieces, _ = _map_obstacles("street", n, 5)
    inner = shapely.box(0.4, 0.4, n - 0.4, n - 0.4)
    region = inner.difference(union_of_overlapping(inflated_polygons(pieces, 0.4)))
    return max(polygons_of(region), key=lambda p: shapely.get_num_coordinates(p))


def _keys(p):
    return tuple(np.rint(np.asarray(p) * 1e9).astype(np.int64).tolist())


def test_strips_are_valid_cover_the_polygon_and_agree_on_every_cut(monkeypatch):
    from hybridplan.cells.merge import _mesh

    poly = _eroded_street()
    overlays = []
    monkeypatch.setattr(shapely, "intersection", lambda *a: overlays.append(a))
    strips = geometry._strips(poly, 600)
    monkeypatch.undo()
    assert not overlays  # cut by the rectangle clip, not the overlay
    assert shapely.get_num_coordinates(poly) > 600 and len(strips) > 2
    arr = np.array(strips, dtype=object)
    assert shapely.is_valid(arr).all()
    assert sum(s.area for s in strips) == pytest.approx(poly.area, rel=1e-12)
    assert shapely.union_all(arr).symmetric_difference(poly).area < 1e-9 * poly.area
    # conforming: the strips' triangles make one mesh, and every edge without its reversed
    # edge lies on the polygon's boundary (none on a cut line between two strips)
    tris = [t for s in strips for t in geometry.triangulate(s)]
    assert _mesh(tris) is not None
    edges = {
        (_keys(a), _keys(b)): (a, b)
        for t in tris
        for a, b in zip(t, np.roll(t, -1, 0), strict=True)
    }
    lone = [ab for k, ab in edges.items() if (k[1], k[0]) not in edges]
    mids = shapely.points([0.5 * (a + b) for a, b in lone])
    assert shapely.distance(mids, poly.boundary).max() < 1e-9


def test_cuts_that_disagree_are_detected():
    left = Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    right = Polygon([(1, 0), (2, 0), (2, 1), (1, 1)])
    assert geometry._cuts_agree([left, right], [1.0], 0)
    nudged = Polygon([(1, 0), (2, 0), (2, 1), (1, 1 + 1e-15)])
    assert not geometry._cuts_agree([left, nudged], [1.0], 0)
    below = Polygon([(1, 0), (2, 0), (2, 1), (1, 1), (1, 0.5)])  # an extra vertex on the cut
    assert not geometry._cuts_agree([left, below], [1.0], 0)


def test_strips_fall_back_to_the_overlay_when_the_clip_is_not_valid(monkeypatch):
    poly = _eroded_street(256)
    clipped = geometry._strips(poly, 600)
    bowtie = Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])  # self-crossing: invalid
    monkeypatch.setattr(geometry.shapely, "clip_by_rect", lambda g, *r: bowtie)
    overlay = geometry._strips(poly, 600)
    assert len(overlay) >= 2 and shapely.is_valid(np.array(overlay, dtype=object)).all()
    assert sum(s.area for s in overlay) == pytest.approx(poly.area, rel=1e-12)
    assert sum(s.area for s in clipped) == pytest.approx(poly.area, rel=1e-12)
    assert all(not s.equals(bowtie) for s in overlay)


def test_meets_another_answers_as_the_intersects_query():
    from hybridplan.geometry import meets_another

    rng = np.random.default_rng(5)
    centres = rng.uniform(0, 60, (300, 2))
    discs = shapely.buffer(shapely.points(centres), rng.uniform(0.2, 1.5, 300), quad_segs=2)
    # a frame whose envelope holds everything (a map's border wall), touched by one square only
    frame = Polygon(
        [(-5, -5), (65, -5), (65, 65), (-5, 65)], [[(-4, -4), (-4, 64), (64, 64), (64, -4)]]
    )
    touching = shapely.box(64, 30, 66, 31)
    geoms = np.array([frame, *discs, touching], dtype=object)
    a, b = shapely.STRtree(geoms).query(geoms, predicate="intersects")
    want = np.zeros(len(geoms), dtype=bool)
    want[a[a != b]] = True
    got = meets_another(geoms)
    assert np.array_equal(got, want)
    assert got[0] and got[-1] and 0 < got.sum() < len(geoms)
    assert not meets_another(geoms[:1]).any() and len(meets_another(geoms[:0])) == 0
