"""Hertel-Mehlhorn merge of a conforming polygon partition into convex cells, and the
adjacency of polygon edges.

The polygons are edge cycles over integer vertex ids (nanometre keys, numbered in their
lexicographic order), so that a merge is a splice of two cycles in constant time and a
union-find keeps which cell owns which edge.
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import NamedTuple

import numpy as np

__all__ = ["merge_convex", "edge_neighbors"]

_shape = attrgetter("shape")


def _vertex_ids(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer ids of the points' nanometre keys ``rint(1e9 xy)``, numbered in the keys'
    lexicographic order, and per id the index in ``xy`` of its first occurrence."""
    keys = np.rint(xy * 1e9).astype(np.int64)
    order = np.lexsort((keys[:, 1], keys[:, 0]))  # stable: equal keys keep their order
    k = keys[order]
    new = np.ones(len(k), dtype=bool)
    new[1:] = (k[1:] != k[:-1]).any(axis=1)
    ids = np.empty(len(k), dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids, order[new]


def _cycle_links(sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For polygons of ``sizes`` vertices stacked in one array: the first row of each, and
    per row the rows of the next and previous vertex of its polygon (cyclic)."""
    first = np.cumsum(sizes) - sizes
    last = first + sizes - 1
    nxt = np.arange(1, int(sizes.sum()) + 1)
    nxt[last] = first
    prv = np.arange(-1, int(sizes.sum()) - 1)
    prv[first] = last
    return first, nxt, prv


def _find_rows(sorted_keys: np.ndarray, order: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Per entry of ``keys``, the row ``order[k]`` where ``sorted_keys[k]`` equals it, or -1."""
    if len(sorted_keys) == 0:
        return np.full(len(keys), -1, dtype=np.int64)
    pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return np.where(sorted_keys[pos] == keys, order[pos], -1)


def edge_neighbors(vertices: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Per edge of many polygons, the polygon across it: the last polygon holding the reversed
    edge (end points compared as nanometre keys), or -1.

    ``vertices`` stacks the polygons (``(N, 2)`` [m]), ``sizes`` gives their vertex counts;
    edge ``k`` runs from row ``k`` to the next vertex of its polygon. Returns ``(N,)`` ints.
    """
    sizes = np.asarray(sizes, dtype=np.int64)
    if len(vertices) == 0:
        return np.zeros(0, dtype=np.int64)
    ids, first_of = _vertex_ids(np.asarray(vertices, dtype=float))
    _, nxt, _ = _cycle_links(sizes)
    nv = len(first_of)
    owner = np.repeat(np.arange(len(sizes)), sizes)
    pair = ids * nv + ids[nxt]
    order = np.lexsort((owner, pair))
    sp = pair[order]
    last = np.r_[sp[1:] != sp[:-1], True]  # the highest owner of each directed edge
    found = _find_rows(sp[last], order[last], ids[nxt] * nv + ids)
    return np.where(found >= 0, owner[np.maximum(found, 0)], -1)


def _turns_left(xs: list, ys: list, p: int, q: int, r: int, tol: float = 1e-9) -> bool:
    """True when the path ``p -> q -> r`` (vertex ids) turns left or goes straight.

    Merging two convex polygons across a shared edge can only create reflex angles at the
    edge's two end points, so checking those is enough (Hertel-Mehlhorn).
    """
    e1x, e1y, e2x, e2y = xs[q] - xs[p], ys[q] - ys[p], xs[r] - xs[q], ys[r] - ys[q]
    return not e1x * e2y - e1y * e2x < -tol * math.hypot(e1x, e1y) * math.hypot(e2x, e2y)


class _Mesh(NamedTuple):
    """Polygons as directed edges (one per vertex row) with integer vertex ids."""

    xy: np.ndarray  # (V, 2) coordinates [m] of each vertex id (its first occurrence)
    tail: np.ndarray  # (N,) vertex id at which each edge starts
    head: np.ndarray  # (N,) vertex id at which it ends
    owner: np.ndarray  # (N,) polygon of each edge
    first: np.ndarray  # (P,) first edge of each polygon
    nxt: np.ndarray  # (N,) next edge of its polygon
    prv: np.ndarray  # (N,) previous edge
    twin: np.ndarray  # (N,) the reversed edge, or -1


def _mesh(polys: list[np.ndarray]) -> _Mesh | None:
    """The edges of ``polys``; None when a directed edge (as nanometre keys) is in two of them.
    (A polygon through one key twice is caught by :func:`_cells_of`.)"""
    sizes = np.fromiter(map(len, polys), dtype=np.int64, count=len(polys))
    xy = np.concatenate(polys)
    tail, first_of = _vertex_ids(xy)
    first, nxt, prv = _cycle_links(sizes)
    nv = len(first_of)
    owner = np.repeat(np.arange(len(polys)), sizes)
    head = tail[nxt]
    pair = tail * nv + head
    order = np.argsort(pair, kind="stable")
    sp = pair[order]
    if np.any(sp[1:] == sp[:-1]):
        return None
    twin = _find_rows(sp, order, head * nv + tail)
    return _Mesh(xy[first_of], tail, head, owner, first, nxt, prv, twin)


def _shared_edges(m: _Mesh) -> tuple[list, list]:
    """Each shared edge once, as the edge ``a -> b`` of the lower-numbered polygon and its
    twin, longest first (ties: the greater ``(a, b)`` first)."""
    e = np.flatnonzero(m.twin >= 0)
    e = e[m.owner[e] < m.owner[m.twin[e]]]
    a, b = m.tail[e], m.head[e]
    d = m.xy[b] - m.xy[a]
    length = np.array(list(map(math.hypot, d[:, 0].tolist(), d[:, 1].tolist())), dtype=float)
    e = e[np.lexsort((b, a, length))[::-1]]
    return e.tolist(), m.twin[e].tolist()


class _Merged(NamedTuple):
    """The state after the greedy merges."""

    parent: np.ndarray  # (P,) union-find parent of each input polygon
    start: list  # per polygon, the first edge of its cell while it is a root
    nxt: list  # per edge, the next edge of its cell
    prv: list  # per edge, the previous edge
    removed: list  # the edges merged away


def _splice(m: _Mesh) -> _Merged:
    """The greedy merges: each shared edge in turn joins the two cells on its sides when the
    union stays convex, a splice of their edge cycles (a merge keeps the cell on the edge's
    ``a -> b`` side)."""
    xs, ys = m.xy[:, 0].tolist(), m.xy[:, 1].tolist()
    tail, head, owner = m.tail.tolist(), m.head.tolist(), m.owner.tolist()
    nxt, prv = m.nxt.tolist(), m.prv.tolist()
    parent = list(range(len(m.first)))
    start = m.first.tolist()
    removed: list[int] = []
    hypot = math.hypot
    for e, f in zip(*_shared_edges(m), strict=True):
        i, j = owner[e], owner[f]
        while parent[i] != i:  # find, with path halving
            parent[i] = parent[parent[i]]
            i = parent[i]
        while parent[j] != j:
            parent[j] = parent[parent[j]]
            j = parent[j]
        if i == j:
            continue
        # cell i holds a -> b (edge e), cell j holds b -> a (edge f); their union runs
        # ... pa -> a -> nb ... pb -> b -> na ..., convex unless it turns right at a or b
        x, y, u, w = prv[e], nxt[e], prv[f], nxt[f]
        a, b = tail[e], tail[f]
        p, r = tail[u], head[y]  # the turn at b (as _turns_left, inline: the hot loop)
        e1x, e1y, e2x, e2y = xs[b] - xs[p], ys[b] - ys[p], xs[r] - xs[b], ys[r] - ys[b]
        if e1x * e2y - e1y * e2x < -1e-9 * hypot(e1x, e1y) * hypot(e2x, e2y):
            continue
        p, r = tail[x], head[w]  # the turn at a
        e1x, e1y, e2x, e2y = xs[a] - xs[p], ys[a] - ys[p], xs[r] - xs[a], ys[r] - ys[a]
        if e1x * e2y - e1y * e2x < -1e-9 * hypot(e1x, e1y) * hypot(e2x, e2y):
            continue
        nxt[x], prv[w], nxt[u], prv[y] = w, x, y, u
        parent[j] = i
        start[i] = y  # the merged cell starts at b
        removed += (e, f)
    return _Merged(np.array(parent), start, nxt, prv, removed)


def _cells_of(m: _Mesh, s: _Merged) -> list[np.ndarray] | None:
    """The vertices of each surviving cell, in cell order, each from its first edge (list
    ranking by pointer jumping); None when a cell passes through a vertex twice."""
    n, parent = len(m.tail), s.parent
    while np.any(parent[parent] != parent):
        parent = parent[parent]
    roots = np.flatnonzero(parent == np.arange(len(parent)))
    alive = np.ones(n, dtype=bool)
    alive[s.removed] = False
    edges = np.flatnonzero(alive)
    cell = parent[m.owner[edges]]
    visits = np.sort(cell * len(m.xy) + m.tail[edges])
    # a merged cell keeps every visit of its two cells but one each of a and b (both had them): no
    # repeat at the end means none ever, the condition for the list merge's very result
    if np.any(visits[1:] == visits[:-1]):
        return None
    first = np.asarray(s.start)[roots]
    succ = np.append(np.where(alive, s.nxt, n), n)  # row n: a sentinel ending every list
    succ[np.asarray(s.prv)[first]] = n  # each cell's list ends just before its first edge
    dist = np.append(alive.astype(np.int64), 0)
    for _ in range(2 + n.bit_length()):  # dist[e]: edges from e to the end of its list
        if np.all(succ == n):
            break
        dist = dist + dist[succ]
        succ = succ[succ]
    else:  # a list without an end: never for cycles spliced as above
        return None
    pos = np.empty(len(parent), dtype=np.int64)
    pos[roots] = np.arange(len(roots))
    order = edges[np.lexsort((-dist[edges], pos[cell]))]
    xy = m.xy[m.tail[order]]
    sizes = dist[first].tolist()
    ends = np.cumsum(sizes).tolist()
    return [xy[e - k : e] for e, k in zip(ends, sizes, strict=True)]


def _merge_lists(polys: list[np.ndarray]) -> list[np.ndarray]:
    """:func:`merge_convex` on vertex lists, for the partitions whose merge the edge cycles
    do not reproduce (a polygon or a merged cell through one vertex twice, a directed edge in
    two polygons, fewer than three vertices): the rule is the same, on the lists as they are."""
    cells: dict[int, list[tuple[int, int]]] = {}
    coords: dict[tuple[int, int], tuple[float, float]] = {}
    for i, p in enumerate(polys):
        ks = list(map(tuple, np.rint(p * 1e9).astype(np.int64).tolist()))  # nanometre keys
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
        i, j = edge_owner.get((a, b)), edge_owner.get((b, a))
        if i is None or j is None or i == j:
            continue
        A, B = cells[i], cells[j]
        ia, jb = A.index(a), B.index(b)
        A_rot = A[ia + 1 :] + A[: ia + 1]  # ends with a; starts after a
        B_rot = B[jb + 1 :] + B[: jb + 1]  # ends with b
        merged = A_rot + B_rot[1:-1]
        n = len(merged)
        turns = [(merged[k - 1], merged[k], merged[(k + 1) % n]) for k in (0, len(A_rot) - 1)]
        xs = {k: coords[k][0] for t in turns for k in t}
        ys = {k: coords[k][1] for t in turns for k in t}
        if not all(_turns_left(xs, ys, *t) for t in turns):
            continue
        cells[i] = merged
        del cells[j]
        for x, y in zip(merged, merged[1:] + merged[:1], strict=True):
            edge_owner[(x, y)] = i
        edge_owner.pop((a, b), None)
        edge_owner.pop((b, a), None)
    return [np.array([coords[k] for k in ks], dtype=float) for ks in cells.values()]


def merge_convex(polys: list[np.ndarray]) -> list[np.ndarray]:
    """Hertel-Mehlhorn merge: join neighbours across shared edges while the union stays convex.

    The input polygons must form a conforming partition (neighbours share whole edges with
    identical end points, as a constrained Delaunay triangulation does). Vertices are compared
    as nanometre keys and take the coordinates of their first occurrence; they are kept,
    including collinear ones, so that the result is still conforming. Shared edges are taken
    longest first (ties by their end points' keys, greatest first); a merged cell starts at
    the end point of the removed edge that comes after it in the first cell.

    Parameters
    ----------
    polys : list of numpy.ndarray
        CCW ``(K, 2)`` polygons [m].

    Returns
    -------
    list of numpy.ndarray
        The merged CCW polygons ``(K, 2)`` [m], in input order: of the two cells that a merge
        joins, the one on the side of the lower-numbered input polygon of the shared edge
        keeps its place.

    Notes
    -----
    The merge runs on edge cycles (:func:`_splice`). Where a cell would pass through one
    vertex twice (triangles all around an interior vertex, a polygon through one key twice)
    or a directed edge is in two polygons, the cycles and the original vertex lists can
    disagree, so such partitions are merged on the lists (:func:`_merge_lists`, slower).
    """
    arrs = [np.asarray(p, dtype=float) for p in polys]
    if not arrs:
        return []
    m = None
    if all(len(s) == 2 and s[0] >= 3 and s[1] == 2 for s in set(map(_shape, arrs))):
        m = _mesh(arrs)
    out = _cells_of(m, _splice(m)) if m is not None else None
    return out if out is not None else _merge_lists(arrs)
