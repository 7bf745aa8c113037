"""The paper's route: graph search over the cell adjacency graph.

Nodes are points on the shared edges ("portals", a few per edge), plus start and goal; two
nodes are joined when they lie on the boundary of the same cell, at their Euclidean distance.
The shortest node path gives both a coarse polyline route and the cell sequence.
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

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
    """Connected-component label of each cell in the adjacency graph (computed once per
    decomposition: :attr:`~hybridplan.cells.decomposition.Decomposition.components`)."""
    return dec.components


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


@dataclass(frozen=True, eq=False)
class _PortalGraph:
    """The part of the portal graph that does not depend on the query: the portal nodes
    (numbered from 2: 0 and 1 are the start and the goal), the edges between portals of one
    cell (a canonical CSR matrix of ``2 + portals`` nodes) and the portals of each cell."""

    pairs: np.ndarray  # (E, 2) adjacency pairs
    edge: np.ndarray  # shared edge of each portal
    portals: np.ndarray  # (K, 2)
    matrix: sp.csr_matrix
    members: dict  # cell -> portal node indices (from 2), in node order
    order: np.ndarray  # the cells in order of first mention in `pairs`
    rank: dict  # cell -> its place in `order`


_GRAPHS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _portal_graph(dec: Decomposition, spacing: float) -> _PortalGraph:
    """:class:`_PortalGraph` of ``dec``, built once per decomposition and spacing (a
    :class:`~hybridplan.Planner` keeps its decomposition between queries)."""
    per_dec = _GRAPHS.setdefault(dec, {})
    known = per_dec.get(float(spacing))
    if known is not None:
        return known
    adj, segs = _shared_edges(dec)
    portals, edge = _portal_nodes(segs, spacing)
    pairs = np.asarray(adj, dtype=np.int64).reshape(-1, 2)
    n = len(portals) + 2
    nodes = np.arange(2, n)
    member_cell = np.concatenate([pairs[edge, 0], pairs[edge, 1]])
    member_node = np.concatenate([nodes, nodes])
    by_cell = np.argsort(member_cell, kind="stable")
    cells, node = member_cell[by_cell], member_node[by_cell]
    groups = np.unique(cells, return_inverse=True)[1] if len(cells) else cells
    u, v = _within_cell_pairs(groups, node) if len(cells) else (cells, cells)
    P = np.vstack([np.zeros((2, 2)), portals])
    d = np.linalg.norm(P[u] - P[v], axis=1) + 1e-12
    # two portal points of one shared edge lie in both of its cells: keep their edge once
    # (a sparse matrix would add the duplicates up and count that distance twice)
    r_, c_, w_ = np.concatenate([u, v]), np.concatenate([v, u]), np.concatenate([d, d])
    _, once = np.unique(r_ * n + c_, return_index=True)
    matrix = sp.csr_matrix((w_[once], (r_[once], c_[once])), shape=(n, n))
    split = np.flatnonzero(np.diff(cells)) + 1
    members = {
        int(g[0]): nd for g, nd in zip(np.split(cells, split), np.split(node, split), strict=True)
    }
    ids, first = np.unique(pairs.ravel(), return_index=True)
    order = ids[np.argsort(first, kind="stable")]
    graph = _PortalGraph(
        pairs, edge, portals, matrix, members, order, {int(c): i for i, c in enumerate(order)}
    )
    per_dec[float(spacing)] = graph
    return graph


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
    g = _portal_graph(dec, spacing)
    P = np.vstack([np.asarray(start, float), np.asarray(goal, float), g.portals])
    pairs, edge = g.pairs, g.edge
    # the cells in order of first mention (start, goal, then the pairs): when two cells hold
    # both ends of a route edge, the later one is that edge's cell
    ends = (int(start_cell), int(goal_cell))

    def pos(c: int) -> int:
        if c in ends:
            return ends.index(c)
        r = g.rank[c]
        return r + 2 - sum(1 for e in ends if g.rank.get(e, -1) < r and e in g.rank)

    # the start's and the goal's edges to the portals of their cells, added to the fixed part
    qu, qv = [], []
    for node, cell in ((0, ends[0]), (1, ends[1])):
        ports = g.members.get(cell, np.zeros(0, dtype=np.int64))
        qu.append(np.full(len(ports), node, dtype=np.int64))
        qv.append(ports)
    u, v = np.concatenate(qu), np.concatenate(qv)
    if not len(u) and not g.matrix.nnz:
        raise RoutingError("the cell graph has no edges")
    d = np.linalg.norm(P[u] - P[v], axis=1) + 1e-12
    n = len(P)
    query = sp.csr_matrix(
        (np.concatenate([d, d]), (np.concatenate([u, v]), np.concatenate([v, u]))), shape=(n, n)
    )
    query.sum_duplicates()  # canonical (sorted indices), as the fixed part is
    G = g.matrix + query
    G.sum_duplicates()
    dist, pred = dijkstra(G, directed=True, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise RoutingError(f"cells {start_cell} (start) and {goal_cell} (goal) are not connected")
    path = [1]
    while path[-1] != 0:
        path.append(int(pred[path[-1]]))
    path.reverse()

    def held(x: int) -> dict:
        if x < 2:
            c = ends[x]
            return {pos(c): c}
        a, b = int(pairs[edge[x - 2], 0]), int(pairs[edge[x - 2], 1])
        return {pos(a): a, pos(b): b}

    cells: list[int] = []
    for x, y in zip(path[:-1], path[1:], strict=True):
        hx, hy = held(x), held(y)
        c = hx[max(hx.keys() & hy.keys())]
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
