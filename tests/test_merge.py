"""The linked Hertel-Mehlhorn merge and the vectorised cell adjacency give exactly the output
of the original list-based code, kept here as the reference.

The references (``reference_merge``, ``reference_cells``) are the code that ``merge_convex`` and
``_build_cells`` were before they were rewritten, and share nothing with the package's merge:
vertex lists of nanometre key tuples, dictionaries of directed edges (the halfspaces come from
``geometry.halfspaces``, one polygon at a time). Equal means the same cells in the same order,
each with the same vertices (``np.array_equal``: the same floats, the same cyclic order, the
same first vertex), and for decompositions the same ``H``, ``b`` and neighbours.
"""

from __future__ import annotations

import math

import factory
import numpy as np
import pytest
import shapely

from hybridplan.cells import merge as linked
from hybridplan.cells.decomposition import TILE_VERTICES, decompose, eroded_free_space
from hybridplan.cells.merge import edge_neighbors, merge_convex
from hybridplan.errors import HybridPlanError
from hybridplan.geometry import halfspaces, triangulate
from hybridplan.world.generators import grid_world, random_world, slalom_world
from hybridplan.world.model import load_world, world_from_dict

# --------------------------------------------------------------------------- the reference


def _convex_at(ks: list, coords: dict, idx: tuple[int, ...], tol: float = 1e-9) -> bool:
    n = len(ks)
    for i in idx:
        (px, py), (qx, qy), (rx, ry) = coords[ks[i - 1]], coords[ks[i]], coords[ks[(i + 1) % n]]
        e1x, e1y, e2x, e2y = qx - px, qy - py, rx - qx, ry - qy
        if e1x * e2y - e1y * e2x < -tol * math.hypot(e1x, e1y) * math.hypot(e2x, e2y):
            return False
    return True


def reference_merge(polys: list[np.ndarray]) -> list[np.ndarray]:
    """The original ``geometry.merge_convex``: the greedy merge on vertex lists."""
    cells: dict[int, list[tuple[int, int]]] = {}
    coords: dict[tuple[int, int], tuple[float, float]] = {}
    for i, p in enumerate(polys):
        p = np.asarray(p, dtype=float)
        ks = list(map(tuple, np.rint(p * 1e9).astype(np.int64).tolist()))
        for k, q in zip(ks, p.tolist(), strict=True):
            coords.setdefault(k, tuple(q))
        cells[i] = ks
    edge_owner: dict[tuple, int] = {}
    for i, ks in cells.items():
        for a, b in zip(ks, ks[1:] + ks[:1], strict=True):
            edge_owner[(a, b)] = i
    shared = []
    for (a, b), i in edge_owner.items():
        j = edge_owner.get((b, a))
        if j is not None and i < j:
            (ax, ay), (bx, by) = coords[a], coords[b]
            shared.append((math.hypot(bx - ax, by - ay), a, b))
    shared.sort(reverse=True)
    for _, a, b in shared:
        i = edge_owner.get((a, b))
        j = edge_owner.get((b, a))
        if i is None or j is None or i == j:
            continue
        A, B = cells[i], cells[j]
        ia = A.index(a)
        A_rot = A[ia + 1 :] + A[: ia + 1]
        jb = B.index(b)
        B_rot = B[jb + 1 :] + B[: jb + 1]
        merged = A_rot + B_rot[1:-1]
        if not _convex_at(merged, coords, (0, len(A_rot) - 1)):
            continue
        cells[i] = merged
        del cells[j]
        for x, y in zip(merged, merged[1:] + merged[:1], strict=True):
            edge_owner[(x, y)] = i
        edge_owner.pop((a, b), None)
        edge_owner.pop((b, a), None)
    return [np.array([coords[k] for k in ks], dtype=float) for ks in cells.values()]


def reference_cells(polys: list[np.ndarray]) -> list[tuple]:
    """The original ``_build_cells``: per cell its vertices, ``H``, ``b`` and neighbours."""
    keys = [list(map(tuple, np.rint(np.asarray(v) * 1e9).astype(np.int64).tolist())) for v in polys]
    owner: dict[tuple, int] = {}
    for i, ks in enumerate(keys):
        for a, b in zip(ks, ks[1:] + ks[:1], strict=True):
            owner[(a, b)] = i
    out = []
    for v, ks in zip(polys, keys, strict=True):
        H, b = halfspaces(v)
        nb = tuple(owner.get((b_, a), -1) for a, b_ in zip(ks, ks[1:] + ks[:1], strict=True))
        out.append((v, H, b, nb))
    return out


# --------------------------------------------------------------------------- comparisons


def assert_same_polygons(got: list[np.ndarray], want: list[np.ndarray]) -> None:
    assert len(got) == len(want)
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g.dtype == w.dtype and g.shape == w.shape, f"cell {k}"
        assert np.array_equal(g, w), f"cell {k}: {g.tolist()} != {w.tolist()}"


def assert_fast_and_same(polys: list[np.ndarray]) -> list[np.ndarray]:
    """The edge-cycle merge (not its list fallback) runs on ``polys`` and equals the reference."""
    arrs = [np.asarray(p, dtype=float) for p in polys]
    mesh = linked._mesh(arrs)
    assert mesh is not None, "the input should be a conforming partition"
    cells = linked._cells_of(mesh, linked._splice(mesh))
    assert cells is not None, "the linked merge should not need the fallback here"
    want = reference_merge(polys)
    assert_same_polygons(cells, want)
    assert_same_polygons(merge_convex(polys), want)
    return want


def assert_same_decomposition(world, kind: str, clearance: float) -> None:
    """``decompose`` gives the reference's region, triangles and cells."""
    dec = decompose(world, kind, clearance)
    region = eroded_free_space(world, clearance) if clearance > 0 else world.free_space
    assert shapely.to_wkb(dec.region) == shapely.to_wkb(region)
    tris = triangulate(region, TILE_VERTICES)
    want = reference_cells(reference_merge(tris) if kind == "merged" else tris)
    assert len(dec.cells) == len(want)
    for c, (v, H, b, nb) in zip(dec.cells, want, strict=True):
        assert np.array_equal(c.vertices, v)
        assert np.array_equal(c.H, H) and np.array_equal(c.b, b)
        assert c.neighbors == nb


def _triangles(world, clearance: float) -> list[np.ndarray]:
    region = eroded_free_space(world, clearance) if clearance > 0 else world.free_space
    return triangulate(region, TILE_VERTICES)


def _bundled():
    out = []
    for f in sorted(factory.WORLDS_DIR.rglob("*.yaml")):
        try:
            out.append(load_world(f))
        except HybridPlanError:  # the map's own metadata file, not a world
            continue
    return out


BUNDLED = _bundled()


# --------------------------------------------------------------------------- worlds


def test_every_bundled_world_is_covered():
    names = {w.name for w in BUNDLED}
    assert len(BUNDLED) >= 8, names


@pytest.mark.parametrize("world", BUNDLED, ids=lambda w: w.name)
def test_bundled_worlds_merge_as_the_reference(world):
    for r in (0.0, world.clearance):
        assert_fast_and_same(_triangles(world, r))
        assert_same_decomposition(world, "merged", r)
    assert_same_decomposition(world, "triangular", world.clearance)


@pytest.mark.parametrize("seed", range(0, 40, 3))
def test_random_worlds_merge_as_the_reference(seed):
    for data in (random_world(seed), random_world(seed, n_obstacles=25)):
        world = world_from_dict(data)
        for r in (0.0, world.clearance):
            assert_fast_and_same(_triangles(world, r))
        assert_same_decomposition(world, "merged", world.clearance)


@pytest.mark.parametrize(
    "data", [slalom_world(30), grid_world(20, 15)], ids=["slalom30", "grid300"]
)
def test_slalom_and_grid_merge_as_the_reference(data):
    world = world_from_dict(data)
    for r in (0.0, world.clearance):
        assert_fast_and_same(_triangles(world, r))
        assert_same_decomposition(world, "merged", r)
        assert_same_decomposition(world, "triangular", r)


# --------------------------------------------------------------------------- hand-made


def _ring(n: int, radius: float = 1.0, phase: float = 0.0) -> np.ndarray:
    t = phase + 2 * np.pi * np.arange(n) / n
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)])


def test_a_fan_around_a_boundary_vertex_merges_in_a_chain():
    # a half-disc fan: every triangle shares the apex; merges chain through the apex
    t = np.linspace(0.0, np.pi, 13)
    arc = np.column_stack([np.cos(t), np.sin(t)])
    apex = np.zeros(2)
    tris = [np.array([apex, arc[k], arc[k + 1]]) for k in range(len(arc) - 1)]
    cells = assert_fast_and_same(tris)
    assert len(cells) == 1 and len(cells[0]) == 14  # the half disc, one cell


def test_an_irregular_fan_keeps_the_reference_decisions():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 1.8 * np.pi, 20))
    rad = rng.uniform(0.5, 2.0, 20)
    arc = np.column_stack([rad * np.cos(t), rad * np.sin(t)])
    tris = [np.array([[0.0, 0.0], arc[k], arc[k + 1]]) for k in range(len(arc) - 1)]
    cells = assert_fast_and_same(tris)
    assert 1 < len(cells) < len(tris)  # some merges refused (reflex), some made


def test_a_strip_of_triangles_merges_in_a_chain():
    # a rectangle with many collinear vertices on both long sides, zig-zag triangulated
    x = np.arange(11.0)
    bottom, top = np.column_stack([x, 0 * x]), np.column_stack([x + 0.5, 0 * x + 1.0])
    tris = []
    for k in range(10):
        tris.append(np.array([bottom[k], bottom[k + 1], top[k]]))
        tris.append(np.array([bottom[k + 1], top[k + 1], top[k]]))
    cells = assert_fast_and_same(tris)
    assert len(cells) == 1  # a parallelogram with all 22 vertices kept
    assert len(cells[0]) == 22


def test_equal_edge_lengths_are_taken_in_the_reference_order():
    # a row of unit squares, each cut by a diagonal: every tie broken by the vertex keys
    tris = []
    for i in range(8):
        a, b, c, d = (i, 0), (i + 1, 0), (i + 1, 1), (i, 1)
        if i % 3:
            tris += [np.array([a, b, c], float), np.array([a, c, d], float)]
        else:
            tris += [np.array([a, b, d], float), np.array([b, c, d], float)]
    assert_fast_and_same(tris)
    assert_fast_and_same(tris[::-1])


def test_a_grid_with_interior_vertices_merges_as_the_reference():
    # every interior vertex has a full fan: cells that close around one pass through a vertex
    # twice, which the fallback reproduces
    tris = []
    for i in range(6):
        for j in range(4):
            a, b, c, d = (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)
            if (i + j) % 2:
                tris += [np.array([a, b, c], float), np.array([a, c, d], float)]
            else:
                tris += [np.array([a, b, d], float), np.array([b, c, d], float)]
    assert_same_polygons(merge_convex(tris), reference_merge(tris))
    assert_same_polygons(merge_convex(tris[::-1]), reference_merge(tris[::-1]))


@pytest.mark.parametrize("seed", range(8))
def test_random_delaunay_partitions_merge_as_the_reference(seed):
    rng = np.random.default_rng(seed)
    # points on a coarse lattice give collinear vertices and equal edge lengths
    pts = rng.integers(0, 12, size=(60, 2)) * 0.5 if seed % 2 else rng.uniform(0, 6, (60, 2))
    tris = shapely.get_parts(shapely.delaunay_triangles(shapely.multipoints(pts)))
    polys = [np.asarray(t.exterior.coords)[:3] for t in tris]
    polys = [p if _area2(p) > 0 else p[::-1].copy() for p in polys]
    assert_same_polygons(merge_convex(polys), reference_merge(polys))


@pytest.mark.parametrize("seed", range(8))
def test_random_polygons_with_holes_merge_as_the_reference(seed):
    # constrained Delaunay triangles of a random polygon with holes, as decompose makes them
    rng = np.random.default_rng(100 + seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, 40))
    outer = np.column_stack([np.cos(t), np.sin(t)]) * rng.uniform(4, 6, (40, 1))
    if seed % 2:
        outer = np.round(outer * 2) / 2  # lattice: collinear runs and equal lengths
    holes = [_ring(int(rng.integers(3, 7)), 0.6, rng.uniform()) + c for c in ([-1.5, 0], [1.5, 0])]
    region = (
        shapely.Polygon(outer)
        .buffer(0)
        .difference(shapely.union_all([shapely.Polygon(h) for h in holes]))
    )
    polys = triangulate(region)
    assert len(polys) > 20
    assert_fast_and_same(polys)


def _area2(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_vertices_take_the_coordinates_of_their_first_occurrence():
    # two triangles whose shared corner differs by 0.1 nm: one key, the first one's floats
    a = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    b = np.array([[1.0, 0.0], [1.0 + 1e-10, 1.0], [0.0, 1.0 + 1e-10]])
    assert_fast_and_same([a, b])
    assert_fast_and_same([b, a])


# --------------------------------------------------------------------------- the fallback


def test_a_full_fan_whose_cell_meets_itself_falls_back_to_the_lists():
    # triangles all around an interior vertex: the last merges make a cell that passes
    # through one vertex twice, where only the list semantics give the reference's cells
    ring = _ring(8)
    tris = [np.array([[0.0, 0.0], ring[k], ring[(k + 1) % 8]]) for k in range(8)]
    arrs = [np.asarray(p, dtype=float) for p in tris]
    mesh = linked._mesh(arrs)
    assert mesh is not None and linked._cells_of(mesh, linked._splice(mesh)) is None
    assert_same_polygons(merge_convex(tris), reference_merge(tris))


@pytest.mark.parametrize(
    "polys",
    [
        [],  # nothing
        [np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])],
        # one corner twice (two vertices 0.1 nm apart) in the first triangle
        [
            np.array([[0.0, 0.0], [1.0, 0.0], [1.0 + 1e-10, 0.0], [0.0, 1.0]]),
            np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
        ],
        # the same directed edge in two overlapping triangles
        [
            np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 2.0]]),
            np.array([[1.0, 0.0], [0.0, 0.0], [0.5, -1.0]]),
        ],
    ],
    ids=["empty", "two-vertex", "repeated-key", "duplicate-edge"],
)
def test_inputs_outside_the_contract_give_the_reference_output(polys):
    assert_same_polygons(merge_convex(polys), reference_merge(polys))


# --------------------------------------------------------------------------- adjacency


def test_edge_neighbors_are_the_last_polygon_holding_the_reversed_edge():
    a = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    b = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    c = np.array([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]])  # overlaps b: holds b's reversed edge too
    polys = [a, b, c]
    nb = edge_neighbors(np.concatenate(polys), [3, 3, 3])
    want = [n for _, _, _, ns in reference_cells(polys) for n in ns]
    assert nb.tolist() == want
    assert nb.tolist()[:3] == [-1, 2, -1]  # a's diagonal: both b and c hold 0,1 -> 1,0; c last


def test_lists_and_the_geometry_name_give_the_same_merge():
    # plain lists of lists, and hybridplan.geometry.merge_convex (the name convex_pieces uses)
    from hybridplan import geometry

    t = np.linspace(0.0, np.pi, 9)
    arc = np.column_stack([np.cos(t), np.sin(t)])
    tris = [[[0.0, 0.0], arc[k].tolist(), arc[k + 1].tolist()] for k in range(len(arc) - 1)]
    want = reference_merge(tris)
    assert_same_polygons(merge_convex(tris), want)
    assert_same_polygons(geometry.merge_convex(tris), want)
    poly = shapely.Polygon([(0, 0), (4, 0), (4, 3), (2, 1), (0, 3)])  # not convex
    assert_same_polygons(geometry.convex_pieces(poly), reference_merge(triangulate(poly)))
