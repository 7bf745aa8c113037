"""route_to_cells: exact crossings, vertex and gap filling, loops, disconnected graphs."""

from __future__ import annotations

import re

import factory
import numpy as np
import pytest
from shapely.geometry import LineString, Point

from hybridplan.cells.decomposition import Cell, Decomposition, decompose
from hybridplan.errors import RoutingError
from hybridplan.geometry import halfspaces
from hybridplan.routing.cells import route_to_cells


def assert_chain(dec: Decomposition, cells: list[int], points: np.ndarray):
    """Adjacent consecutive cells, no repeats, first/last the start's/goal's cells."""
    adjacent = set(dec.adjacency)
    assert all((min(a, b), max(a, b)) in adjacent for a, b in zip(cells, cells[1:], strict=False))
    assert len(set(cells)) == len(cells)

    def cell_of(p):
        c = dec.locate(p)
        return int(np.argmin(dec.slack(p))) if c is None else c

    assert cells[0] == cell_of(points[0])
    assert cells[-1] == cell_of(points[-1])


def oracle(dec: Decomposition, points: np.ndarray, step: float = 4e-3) -> list[int] | None:
    """Dense sampling + locate + collapse + loop cut; None when a sample falls outside."""
    samples = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        samples.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    S = np.vstack(samples)
    H = np.concatenate([c.H for c in dec.cells])
    b = np.concatenate([c.b for c in dec.cells])
    starts = np.cumsum([0] + [len(c.b) for c in dec.cells[:-1]])
    slack = np.maximum.reduceat(H @ S.T - b[:, None], starts, axis=0)  # (cells, samples)
    located = np.argmin(slack, axis=0)
    if np.any(slack[located, np.arange(len(S))] > 1e-7):
        return None
    seq: list[int] = []
    for c in located.tolist():
        if not seq or seq[-1] != c:
            seq.append(c)
    out: list[int] = []
    for c in seq:
        if c in out:
            del out[out.index(c) + 1 :]
        else:
            out.append(c)
    return out


WORLDS = ["one_square", "l_shape", "non_convex", "two_squares_gap"]


@pytest.mark.parametrize("kind", ["triangular", "merged"])
@pytest.mark.parametrize("name", WORLDS)
def test_matches_dense_sampling_on_random_polylines(name, kind):
    world = factory.build(factory.ALL[name]())
    dec = decompose(world, kind, world.clearance)
    region = dec.region
    rng = np.random.default_rng(len(name) + len(kind))
    xmin, ymin, xmax, ymax = world.bounds
    compared = 0
    for _ in range(30):
        pts = [world.start.xy]
        while len(pts) < 6:
            q = rng.uniform([xmin, ymin], [xmax, ymax])
            if region.covers(LineString([pts[-1], q])):
                pts.append(q)
        P = np.array(pts)
        cells = route_to_cells(dec, P)
        assert_chain(dec, cells, P)
        ref = oracle(dec, P)
        adjacent = set(dec.adjacency)
        if ref is not None and all(
            (min(a, b), max(a, b)) in adjacent for a, b in zip(ref, ref[1:], strict=False)
        ):
            # Dense sampling missed no sliver crossing: the sequences must agree exactly.
            assert cells == ref
            compared += 1
    assert compared >= 15


def grid_decomposition() -> Decomposition:
    """Four unit squares 0 1 / 2 3 (0 lower left, 3 upper right) as a hand-made partition."""
    squares = {
        0: (0, 0),
        1: (1, 0),
        2: (0, 1),
        3: (1, 1),
    }
    # Edge k of a CCW unit square: 0 bottom, 1 right, 2 top, 3 left.
    neighbors = {
        0: (-1, 1, 2, -1),
        1: (-1, -1, 3, 0),
        2: (0, 3, -1, -1),
        3: (1, -1, -1, 2),
    }
    cells = []
    for i, (x, y) in squares.items():
        v = np.array([[x, y], [x + 1, y], [x + 1, y + 1], [x, y + 1]], dtype=float)
        H, b = halfspaces(v)
        cells.append(Cell(index=i, vertices=v, H=H, b=b, neighbors=neighbors[i]))
    from shapely.geometry import box

    return Decomposition(cells=tuple(cells), kind="grid", clearance=0.0, region=box(0, 0, 2, 2))


def test_route_through_a_vertex_is_filled():
    dec = grid_decomposition()
    P = np.array([[0.5, 0.5], [1.5, 1.5]])  # through the shared corner (1, 1)
    cells = route_to_cells(dec, P)
    assert cells in ([0, 1, 3], [0, 2, 3])
    assert_chain(dec, cells, P)


def test_loops_are_cut():
    dec = grid_decomposition()
    P = np.array([[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5], [0.5, 0.6], [0.6, 1.5]])
    # 0 1 3 2 0 2: the loop 0 1 3 2 is cut at the return to 0, then 2.
    assert route_to_cells(dec, P) == [0, 2]
    # Back and forth along an edge between 0 and 1 several times.
    P = np.array([[0.2, 0.5], [1.5, 0.5], [0.5, 0.5], [1.5, 0.5], [1.5, 1.8]])
    assert route_to_cells(dec, P) == [0, 1, 3]


def test_route_along_a_shared_edge():
    dec = grid_decomposition()
    P = np.array([[0.5, 0.5], [1.0, 0.5], [1.0, 1.5], [1.5, 1.5]])
    cells = route_to_cells(dec, P)
    assert_chain(dec, cells, P)


def test_points_outside_the_region_map_to_nearest_cells():
    world = factory.build(factory.one_square())  # square [4, 6] x [2, 4]
    dec = decompose(world, "merged", 0.5)  # eroded more than the route's 0.25 m
    # Over the top of the square, 0.25 m above it: outside the eroded region there.
    P = np.array([[1.0, 3.0], [3.75, 4.25], [6.25, 4.25], [9.0, 3.0]])
    assert any(dec.locate(p) is None for p in np.linspace(P[1], P[2], 20))
    cells = route_to_cells(dec, P)
    assert_chain(dec, cells, P)
    centroids = np.array([dec.cells[c].centroid for c in cells])
    # The chain stays on the route's side: no cell centred below the square's middle.
    middle = (centroids[:, 0] > 4.0) & (centroids[:, 0] < 6.0)
    assert np.all(centroids[middle, 1] > 3.0)


def test_start_outside_every_cell():
    world = factory.build(factory.one_square())
    dec = decompose(world, "triangular", 0.5)
    start = np.array([3.7, 3.0])  # 0.3 m from the square: in the eroded band
    assert dec.locate(start) is None
    cells = route_to_cells(dec, np.array([start, [3.0, 5.0], [9.0, 3.0]]))
    assert cells[0] == int(np.argmin(dec.slack(start)))
    assert_chain(dec, cells, np.array([start, [9.0, 3.0]]))


def test_disconnected_graph_names_the_exit_point():
    world = factory.build(factory.two_squares_gap(gap=1.0))
    dec = decompose(world, "triangular", 0.6)  # the 1 m gap closes at 2 x 0.6 m
    P = np.array([[1.0, 3.0], [9.0, 3.0]])
    with pytest.raises(RoutingError, match="does not connect") as err:
        route_to_cells(dec, P)
    x, y = (float(v) for v in re.search(r"at \(([-\d.]+), ([-\d.]+)\)", str(err.value)).groups())
    assert 3.2 < x < 3.8 and y == pytest.approx(3.0)
    assert dec.region.distance(Point(x, y)) < 1e-6


def test_detour_through_another_component_is_skipped():
    world = factory.build(factory.two_squares_gap(gap=1.0))
    dec = decompose(world, "merged", 0.6)
    # Through the gap to the right part and back: start and goal both on the left.
    P = np.array([[1.0, 3.0], [8.0, 3.0], [8.0, 1.0], [8.0, 3.0], [1.0, 1.0]])
    cells = route_to_cells(dec, P)
    assert_chain(dec, cells, P)
    assert all(dec.cells[c].centroid[0] < 4.0 for c in cells)


def test_degenerate_routes_and_errors():
    dec = grid_decomposition()
    assert route_to_cells(dec, np.array([[0.5, 0.5]])) == [0]
    assert route_to_cells(dec, np.array([[0.5, 0.5], [0.5, 0.5], [0.6, 0.5]])) == [0]
    assert route_to_cells(dec, np.array([[0.5, 0.5, 0.3], [1.5, 0.5, 0.0]])) == [0, 1]
    for bad, msg in [
        (np.zeros((0, 2)), "shape"),
        (np.zeros((3, 4)), "shape"),
        ([[0.0, np.nan], [1.0, 1.0]], "NaN"),
        ("abc", "array"),
    ]:
        with pytest.raises(RoutingError, match=msg):
            route_to_cells(dec, bad)


def test_ompl_route_to_cells():
    from hybridplan.routing.ompl_route import plan_route

    world = factory.build(factory.footprint_robot())
    route = plan_route(world, seed=0)
    for kind in ("triangular", "merged"):
        dec = decompose(world, kind, world.clearance)
        assert_chain(dec, route_to_cells(dec, route.points), route.points)
