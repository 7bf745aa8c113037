"""The paper's route: graph search over the cell adjacency graph.

Nodes are points on the shared edges ("portals", a few per edge), plus start and goal; two
nodes are joined when they lie on the boundary of the same cell, at their Euclidean distance.
The shortest node path gives both a coarse polyline route and the cell sequence.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from ..cells.decomposition import Decomposition
from ..errors import RoutingError

__all__ = ["graph_route", "cell_components", "portal_points"]


def portal_points(seg: np.ndarray, spacing: float) -> np.ndarray:
    """Points on a shared edge ``seg`` ``(2, 2)``: the midpoint, plus more every ``spacing`` [m]."""
    length = float(np.linalg.norm(seg[1] - seg[0]))
    k = int(np.clip(np.ceil(length / max(spacing, 1e-9)), 1, 7))
    t = (np.arange(k) + 0.5) / k
    return seg[0] + t[:, None] * (seg[1] - seg[0])


@functools.lru_cache(maxsize=256)
def _pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(k, 1)``, cached (it was most of the route's time on many cells)."""
    a, b = np.triu_indices(k, 1)
    a.flags.writeable = b.flags.writeable = False
    return a, b


def cell_components(dec: Decomposition) -> np.ndarray:
    """Connected-component label of each cell in the adjacency graph."""
    n = len(dec.cells)
    if not dec.adjacency:
        return np.arange(n)
    a = np.array(dec.adjacency)
    g = sp.coo_matrix((np.ones(len(a)), (a[:, 0], a[:, 1])), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _shared_edges(dec: Decomposition) -> tuple[list[tuple[int, int]], np.ndarray]:
    """The adjacency pairs ``(i, j)``, ``i < j``, and their shared edges ``(n, 2, 2)`` (as
    :meth:`~hybridplan.cells.decomposition.Decomposition.shared_edge`: cell ``i``'s edge, the
    longest if it has several toward ``j``), from every cell's edges at once."""
    adj = dec.adjacency
    cells = dec.cells
    V = np.concatenate([c.vertices for c in cells])
    size = np.array([len(c.vertices) for c in cells])
    first = np.cumsum(size) - size
    owner = np.repeat(np.arange(len(cells)), size)
    after = (np.arange(len(V)) - first[owner] + 1) % size[owner] + first[owner]  # next vertex
    nb = np.concatenate([np.asarray(c.neighbors, dtype=np.int64) for c in cells])
    row = np.flatnonzero(nb > owner)  # cell i's edges toward a larger index j
    key = owner[row] * len(cells) + nb[row]
    want = np.array([i * len(cells) + j for i, j in adj], dtype=np.int64)
    order = np.argsort(key, kind="stable")
    pos = np.searchsorted(key[order], want)
    segs = np.empty((len(adj), 2, 2))
    if len(adj):
        hit = order[np.minimum(pos, len(order) - 1)] if len(order) else np.zeros(0, int)
        r = row[hit]
        segs[:, 0] = V[r]
        segs[:, 1] = V[after[r]]
        # several edges toward one neighbour, or one listed only by the larger cell: the
        # cell's own choice (rare)
        many = np.bincount(np.searchsorted(want, key), minlength=len(adj))[: len(adj)]
        odd = np.flatnonzero((many != 1) | (key[hit] != want))
        for e in odd:
            segs[e] = dec.shared_edge(*adj[e])
    return adj, segs


def _portal_nodes(segs: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`portal_points` of every shared edge, concatenated, and the edge of each point."""
    d = segs[:, 1] - segs[:, 0]
    length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    q = length / max(spacing, 1e-9)
    k = np.clip(np.ceil(q), 1, 7).astype(np.int64)
    # where the count sits on an integer boundary, the scalar formula decides (same rounding)
    for e in np.flatnonzero(np.abs(q - np.rint(q)) <= 1e-9 * np.maximum(q, 1.0)):
        k[e] = len(portal_points(segs[e], spacing))
    edge = np.repeat(np.arange(len(segs)), k)
    local = np.arange(len(edge)) - np.repeat(np.cumsum(k) - k, k)
    t = (local + 0.5) / k[edge]
    return segs[edge, 0] + t[:, None] * d[edge], edge


def _within_cell_pairs(group: np.ndarray, node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every pair ``(u, v)`` of nodes that share a group (``group`` sorted), each once."""
    size = np.bincount(group)
    start = np.cumsum(size) - size
    local = np.arange(len(group)) - start[group]
    later = size[group] - 1 - local  # partners after each node in its group
    a = np.repeat(np.arange(len(group)), later)
    b = a + 1 + (np.arange(len(a)) - np.repeat(np.cumsum(later) - later, later))
    return node[a], node[b]


def graph_route(
    dec: Decomposition,
    start: np.ndarray,
    goal: np.ndarray,
    start_cell: int,
    goal_cell: int,
    spacing: float = 1.0,
):
    """Shortest portal path from ``start`` to ``goal``.

    Returns
    -------
    cells : list of int
        Cell sequence (start cell first, goal cell last, no repeats).
    points : numpy.ndarray
        ``(N, 2)`` coarse route polyline [m].

    Raises
    ------
    RoutingError
        When the two cells are not connected.
    """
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


def _drop_loops(cells: list[int]) -> list[int]:
    """``cells`` with every loop cut (a cell met again truncates back to its first visit),
    with a position index instead of list searches (linear, not quadratic)."""
    out: list[int] = []
    where: dict[int, int] = {}
    for c in cells:
        if c in where:
            cut = where[c] + 1
            for d in out[cut:]:
                del where[d]
            del out[cut:]
        else:
            where[c] = len(out)
            out.append(c)
    return out
