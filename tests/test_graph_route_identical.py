"""The graph route with its query-independent portal graph kept per decomposition gives the
routes of the former construction (kept below as a reference copy), query after query."""

from __future__ import annotations

import factory
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

import hybridplan as hp
from hybridplan.cells.decomposition import Decomposition
from hybridplan.errors import RoutingError
from hybridplan.options import Options
from hybridplan.pipeline.stages import prepare
from hybridplan.routing.graph import (
    _drop_loops,
    _portal_nodes,
    _shared_edges,
    _within_cell_pairs,
    graph_route,
)
from hybridplan.world.generators import random_world
from hybridplan.world.model import world_from_dict


def reference_graph_route(
    dec: Decomposition,
    start: np.ndarray,
    goal: np.ndarray,
    start_cell: int,
    goal_cell: int,
    spacing: float = 1.0,
):
    """The former graph route, every query building the whole portal graph."""
    if start_cell == goal_cell:
        return [start_cell], np.array([start, goal], dtype=float)
    adj, segs = _shared_edges(dec)
    portals, edge = _portal_nodes(segs, spacing)
    P = np.vstack([np.asarray(start, float), np.asarray(goal, float), portals])
    # the cells in order of first mention (start, goal, then the pairs): when two cells hold
    # both ends of a route edge, the later one is that edge's cell
    pairs = np.asarray(adj, dtype=np.int64).reshape(-1, 2)
    mention = np.concatenate([[start_cell, goal_cell], pairs.ravel()])
    ids, first = np.unique(mention, return_index=True)
    rank = np.empty(len(ids), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(ids))
    cell_ids = ids[np.argsort(first, kind="stable")]

    def pos(c):
        return rank[np.searchsorted(ids, c)]

    nodes = np.arange(len(P))
    member_cell = np.concatenate(
        [pos([start_cell, goal_cell]), pos(pairs[edge, 0]), pos(pairs[edge, 1])]
    )
    member_node = np.concatenate([[0, 1], nodes[2:], nodes[2:]])
    order = np.argsort(member_cell, kind="stable")
    u, v = _within_cell_pairs(member_cell[order], member_node[order])
    if not len(u):
        raise RoutingError("the cell graph has no edges")
    d = np.linalg.norm(P[u] - P[v], axis=1) + 1e-12
    # two portal points of one shared edge lie in both of its cells: keep their edge once
    # (a sparse matrix would add the duplicates up and count that distance twice)
    r_, c_, w_ = np.concatenate([u, v]), np.concatenate([v, u]), np.concatenate([d, d])
    _, once = np.unique(r_ * len(P) + c_, return_index=True)
    G = sp.csr_matrix((w_[once], (r_[once], c_[once])), shape=(len(P), len(P)))
    dist, pred = dijkstra(G, directed=True, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise RoutingError(f"cells {start_cell} (start) and {goal_cell} (goal) are not connected")
    path = [1]
    while path[-1] != 0:
        path.append(int(pred[path[-1]]))
    path.reverse()

    def held(x: int) -> set:
        if x < 2:
            return {int(pos(start_cell if x == 0 else goal_cell))}
        return {int(pos(pairs[edge[x - 2], 0])), int(pos(pairs[edge[x - 2], 1]))}

    cells: list[int] = []
    for x, y in zip(path[:-1], path[1:], strict=True):
        c = int(cell_ids[max(held(x) & held(y))])
        if not cells or cells[-1] != c:
            cells.append(c)
    if cells[0] != start_cell:
        cells.insert(0, start_cell)
    if cells[-1] != goal_cell:
        cells.append(goal_cell)
    return _drop_loops(cells), P[path]


def _queries(world, dec, n: int, seed: int):
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = world.bounds
    out = []
    while len(out) < n:
        a, b = rng.uniform([xmin, ymin], [xmax, ymax], (2, 2))
        ca, cb = dec.locate(a), dec.locate(b)
        if ca is not None and cb is not None and ca >= 0 and cb >= 0:
            out.append((a, b, ca, cb))
    return out


def test_kept_portal_graph_gives_the_former_routes():
    worlds = [
        factory.build(factory.two_squares_gap(0.8)),
        hp.load_world(factory.bundled("office")[0]),
    ]
    worlds += [world_from_dict(random_world(s)) for s in (1, 2, 3)]
    worlds.append(hp.load_world(factory.bundled("warehouse_map")[0]))
    compared = 0
    for k, world in enumerate(worlds):
        dec = prepare(world, Options()).dec
        for a, b, ca, cb in _queries(world, dec, 12, k):
            try:
                want = reference_graph_route(dec, a, b, ca, cb)
            except RoutingError as e:
                try:
                    graph_route(dec, a, b, ca, cb)
                except RoutingError as f:
                    assert str(f) == str(e)
                    continue
                raise AssertionError("the kept graph found a route the former did not") from e
            got = graph_route(dec, a, b, ca, cb)
            assert got[0] == want[0]
            assert np.array_equal(got[1], want[1])
            compared += 1
    assert compared > 50
