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
    pts = [np.asarray(start, float), np.asarray(goal, float)]
    cell_nodes: dict[int, list[int]] = {start_cell: [0], goal_cell: [1]}
    cell_nodes.setdefault(goal_cell, [1])
    if 1 not in cell_nodes[goal_cell]:
        cell_nodes[goal_cell].append(1)
    for i, j in dec.adjacency:
        for p in portal_points(dec.shared_edge(i, j), spacing):
            idx = len(pts)
            pts.append(p)
            cell_nodes.setdefault(i, []).append(idx)
            cell_nodes.setdefault(j, []).append(idx)
    P = np.array(pts)
    rows, cols, w = [], [], []
    node_cells: dict[int, list[int]] = {}  # the cells (by position in cell_nodes) of a node
    for k, nodes in enumerate(cell_nodes.values()):
        for x in nodes:
            node_cells.setdefault(x, []).append(k)
    for nodes in cell_nodes.values():
        nodes = np.array(nodes)
        a, b = _pairs(len(nodes))
        u, v = nodes[a], nodes[b]
        d = np.linalg.norm(P[u] - P[v], axis=1) + 1e-12
        rows += [u, v]
        cols += [v, u]
        w += [d, d]
    if not rows:
        raise RoutingError("the cell graph has no edges")
    # two portal points of one shared edge lie in both of its cells: keep their edge once
    # (a sparse matrix would add the duplicates up and count that distance twice)
    r_, c_, w_ = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    _, first = np.unique(r_ * len(P) + c_, return_index=True)
    G = sp.csr_matrix((w_[first], (r_[first], c_[first])), shape=(len(P), len(P)))
    dist, pred = dijkstra(G, directed=True, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise RoutingError(f"cells {start_cell} (start) and {goal_cell} (goal) are not connected")
    path = [1]
    while path[-1] != 0:
        path.append(int(pred[path[-1]]))
    path.reverse()
    cell_ids = list(cell_nodes)
    cells: list[int] = []
    for x, y in zip(path[:-1], path[1:], strict=True):
        # the cell of this edge; when two cells hold both nodes, the last one (as before)
        c = cell_ids[max(set(node_cells[x]) & set(node_cells[y]))]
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
