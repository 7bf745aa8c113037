"""The sequence of decomposition cells that a route polyline passes through.

Each route segment is clipped exactly against every convex cell ``{x : H x <= b}``
(Cyrus-Beck), which gives the cells in the order the segment crosses them. Stretches of the
route outside every cell (the decomposed region is eroded by the circumscribed radius, while
the route is checked with the real footprint) are sampled and mapped to the nearest cell by
slack. Consecutive cells that are not adjacent (the route crossed a vertex, or a gap) are
joined by the shortest path in the adjacency graph, and loops are cut, so that the result is
a simple chain of adjacent cells from the start's cell to the goal's cell.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from ..cells.decomposition import Decomposition
from ..errors import RoutingError

__all__ = ["route_to_cells"]

_LOCATE_TOL = 1e-7  # [m], as Decomposition.locate
_MAX_GAP_SAMPLES = 100_000


def _as_points(points: object) -> np.ndarray:
    try:
        P = np.array(points, dtype=float)
    except (TypeError, ValueError) as e:
        raise RoutingError(f"route points must be an (N, 2) array of numbers: {e}") from e
    if P.ndim != 2 or P.shape[1] not in (2, 3) or len(P) == 0:
        raise RoutingError(f"route points must be an (N >= 1, 2) array; got shape {P.shape}")
    P = P[:, :2]
    if not np.all(np.isfinite(P)):
        raise RoutingError("route points contain NaN or infinite values")
    return P


def _nearest_cell(dec: Decomposition, p: np.ndarray) -> int:
    """The cell holding ``p``, else the one whose half-planes ``p`` violates least."""
    return int(np.argmin(dec.slack(p)))


def _stack(dec: Decomposition) -> tuple:
    """:func:`_cell_stack` of ``dec``, made once per decomposition."""
    cached = dec.__dict__.get("_route_stack")
    if cached is None:
        cached = dec.__dict__["_route_stack"] = _cell_stack(dec)
    return cached


def _cell_stack(dec: Decomposition) -> tuple:
    """All cells' half-planes stacked: ``H (R, 2)``, ``b (R,)``, first row of each cell,
    rows per cell, each cell's bounding box ``lo``, ``hi`` ``(n_cells, 2)`` and an STRtree
    of those boxes (their diagonals: a segment's envelope is its box)."""
    import shapely

    H = np.concatenate([c.H for c in dec.cells])
    b = np.concatenate([c.b for c in dec.cells])
    counts = np.array([len(c.b) for c in dec.cells])
    starts = np.cumsum(np.concatenate([[0], counts[:-1]]))
    lo = np.array([c.vertices.min(axis=0) for c in dec.cells])
    hi = np.array([c.vertices.max(axis=0) for c in dec.cells])
    boxes = shapely.STRtree(shapely.linestrings(np.stack([lo, hi], axis=1)))
    return H, b, starts, counts, lo, hi, boxes


#: Padding [m] of the cells' bounding boxes when picking the cells a segment may cross (far
#: above the rounding of a half-plane test, far below any cell).
_BOX_PAD = 1e-6


def _segment_intervals(
    stack: tuple, p0: np.ndarray, p1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cells whose bounding box meets the segment's, ascending, and per such cell the
    parameter interval ``[t_in, t_out]`` of ``p0 + t (p1 - p0)`` inside it.

    Returns arrays ``(cells, t_in, t_out)``; empty cells have ``t_in > t_out``; every other
    cell is empty. The candidates come from an STRtree of the boxes (envelopes, closed), and
    a closed box test picks the cells among them, so a segment costs what its neighbourhood
    holds, not the map.
    """
    P = np.array([p0, p1], dtype=float)
    seg, near = _candidates(stack, P)
    if len(near) == 0:
        return near, np.ones(0), np.zeros(0)
    return (near, *_clip(stack, P, seg, near))


def _candidates(stack: tuple, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cells whose bounding box meets each segment's of the polyline ``P``: arrays
    ``(segment, cell)`` sorted by segment, then cell (one STRtree query for all the
    segments' boxes; the same closed box test as :func:`_segment_intervals`)."""
    import shapely

    _, _, _, _, lo, hi, boxes = stack
    p0, p1 = P[:-1], P[1:]
    a, c = np.minimum(p0, p1) - _BOX_PAD, np.maximum(p0, p1) + _BOX_PAD
    seg, cell = boxes.query(shapely.linestrings(np.stack([a, c], axis=1)))
    order = np.lexsort((cell, seg))
    seg, cell = seg[order], cell[order]
    keep = np.all((lo[cell] <= c[seg]) & (hi[cell] >= a[seg]), axis=1)
    return seg[keep], cell[keep]


def _clip(stack: tuple, P: np.ndarray, seg: np.ndarray, cell: np.ndarray):
    """Per pair ``(seg[i], cell[i])`` (sorted by segment, then cell), the parameter interval
    ``[t_in, t_out]`` of ``P[k] + t (P[k + 1] - P[k])`` inside the cell (empty when
    ``t_in > t_out``). The rows' products with each segment's points are taken segment by
    segment (the same matrix products as one segment at a time, so the same floats); the
    rest is vectorised over every pair."""
    H, b, starts, counts = stack[:4]
    cnt = counts[cell]
    sub = np.cumsum(np.concatenate([[0], cnt[:-1]]))
    rows = np.repeat(starts[cell] - sub, cnt) + np.arange(int(cnt.sum()))
    row_seg = np.repeat(seg, cnt)
    Hs = H[rows]
    num = b[rows]
    den = np.empty(len(rows))
    ends = np.searchsorted(row_seg, np.arange(len(P)))
    for k in np.unique(seg).tolist():
        part = slice(ends[k], ends[k + 1])
        Hk = Hs[part]
        num[part] -= Hk @ P[k]  # row r: t * (H_r . d) <= num_r
        den[part] = Hk @ (P[k + 1] - P[k])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den
    lower = np.where(den < 0, ratio, -np.inf)
    upper = np.where(den > 0, ratio, np.inf)
    # Rows parallel to the segment: all or nothing.
    upper = np.where((den == 0) & (num < 0), -np.inf, upper)
    t_in = np.maximum(np.maximum.reduceat(lower, sub), 0.0)
    t_out = np.minimum(np.minimum.reduceat(upper, sub), 1.0)
    return t_in, t_out


def _crossings(
    dec: Decomposition, P: np.ndarray, gap_step: _GapStep
) -> list[tuple[int, np.ndarray | None]]:
    """Cells visited by the polyline, in order: a list of ``(cell, exit point or None)``.

    The exit point is where the route leaves that cell along the current stretch (used to
    name the place where the route leaves a connected component); None for a sample outside
    every cell, mapped to its nearest cell.
    """
    events: list[tuple[int, float, int, np.ndarray | None]] = []  # (segment, t, cell, exit)
    budget = _MAX_GAP_SAMPLES
    stack = _stack(dec)
    seg_of, cell_of = _candidates(stack, P)
    t_in_all, t_out_all = _clip(stack, P, seg_of, cell_of) if len(seg_of) else ((), ())
    bounds = np.searchsorted(seg_of, np.arange(len(P)))
    for k in range(len(P) - 1):
        p0, p1 = P[k], P[k + 1]
        seg_len = float(np.linalg.norm(p1 - p0))
        if seg_len == 0.0:
            continue
        part = slice(bounds[k], bounds[k + 1])
        near, t_in, t_out = cell_of[part], t_in_all[part], t_out_all[part]
        eps = 1e-12 / seg_len
        hit = np.flatnonzero(t_out - t_in > eps)
        hit = hit[np.lexsort((t_out[hit], t_in[hit]))]
        covered = 0.0  # the segment is covered by cells on [0, covered]
        for h in hit.tolist():
            if t_in[h] > covered + eps:
                budget = _sample_gap(dec, P, k, covered, t_in[h], gap_step, events, budget)
            events.append((k, float(t_in[h]), int(near[h]), p0 + t_out[h] * (p1 - p0)))
            covered = max(covered, float(t_out[h]))
        if covered < 1.0 - eps:
            budget = _sample_gap(dec, P, k, covered, 1.0, gap_step, events, budget)
    events.sort(key=lambda e: (e[0], e[1]))
    return [(c, q) for _, _, c, q in events]


class _GapStep:
    """The sampling step [m] of route stretches outside every cell: half the smallest cell's
    size (at least 1e-4 of the route's extent), computed when a first gap needs it (the cells'
    areas cost more than the whole crossing search on a large map)."""

    def __init__(self, dec: Decomposition, P: np.ndarray):
        self._dec, self._P, self._step = dec, P, None

    def __call__(self) -> float:
        if self._step is None:
            lo, hi = self._P.min(axis=0), self._P.max(axis=0)
            sizes = [math.sqrt(max(c.area, 0.0)) for c in self._dec.cells]
            self._step = max(0.5 * min(sizes), 1e-4 * float(np.linalg.norm(hi - lo)), 1e-9)
        return self._step


def _sample_gap(
    dec: Decomposition,
    P: np.ndarray,
    k: int,
    t0: float,
    t1: float,
    step: _GapStep,
    events: list,
    budget: int,
) -> int:
    """Map samples of segment ``k`` on ``(t0, t1)``, outside every cell, to nearest cells."""
    p0, p1 = P[k], P[k + 1]
    length = (t1 - t0) * float(np.linalg.norm(p1 - p0))
    n = max(1, min(budget, math.ceil(length / step())))
    for t in t0 + (np.arange(n) + 0.5) / n * (t1 - t0):
        q = p0 + t * (p1 - p0)
        events.append((k, float(t), _nearest_cell(dec, q), None))
    return max(budget - n, 1)


def _shortest_path(a: int, b: int, nbrs: list[list[int]], centroids: np.ndarray) -> list[int]:
    """Dijkstra on centroid distances: cells from ``a`` to ``b`` inclusive ([] if none)."""
    dist = {a: 0.0}
    prev: dict[int, int] = {}
    heap = [(0.0, a)]
    while heap:
        du, u = heapq.heappop(heap)
        if u == b:
            path = [b]
            while path[-1] != a:
                path.append(prev[path[-1]])
            return path[::-1]
        if du > dist[u]:
            continue
        for v in nbrs[u]:
            dv = du + float(np.linalg.norm(centroids[u] - centroids[v]))
            if dv < dist.get(v, math.inf):
                dist[v] = dv
                prev[v] = u
                heapq.heappush(heap, (dv, v))
    return []


def _remove_loops(seq: list[int]) -> list[int]:
    out: list[int] = []
    where: dict[int, int] = {}
    for c in seq:
        if c in where:
            cut = where[c] + 1
            for d in out[cut:]:
                del where[d]
            del out[cut:]
        else:
            where[c] = len(out)
            out.append(c)
    return out


def route_to_cells(decomposition: Decomposition, points: np.ndarray) -> list[int]:
    """The cells a route polyline passes through, in order, each once, adjacent in sequence.

    Parameters
    ----------
    decomposition : Decomposition
        The convex cells and their adjacency.
    points : numpy.ndarray
        ``(N, 2)`` route vertices [m] (``(N, 3)`` poses are accepted; yaw is ignored), start
        first and goal last; the route is the polyline through them.

    Returns
    -------
    list of int
        Cell indices: the first is the start's cell, the last the goal's cell (each
        :meth:`Decomposition.locate`, or the nearest cell by slack for a point outside every
        cell); consecutive cells share an edge; no cell repeats.

    Raises
    ------
    RoutingError
        For bad ``points``, or when the start's and goal's cells are not connected in the
        cell graph (the message names where the route leaves the start's component, e.g.
        through a gap too narrow for the circumscribed disc).

    Notes
    -----
    Stretches of the route outside every cell are sampled every half of the smallest cell's
    size (at most 100 000 samples in all). Cells outside the start's connected component that
    the route visits are skipped when the goal is still reachable.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> dec = hp.decompose(world, "merged", world.clearance)
    >>> cells = hp.route_to_cells(dec, [world.start.xy, [6.0, 1.0], world.goal.xy])
    >>> cells[0] == dec.locate(world.start.xy), cells[-1] == dec.locate(world.goal.xy)
    (True, True)
    """
    P = _as_points(points)
    dec = decomposition
    n = len(dec.cells)
    if n == 0:
        raise RoutingError("the decomposition has no cells")
    nbrs = dec.neighbour_lists  # kept with the decomposition, as its component labels
    label = dec.components

    start_cell = dec.locate(P[0], _LOCATE_TOL)
    start_cell = _nearest_cell(dec, P[0]) if start_cell is None else start_cell
    goal_cell = dec.locate(P[-1], _LOCATE_TOL)
    goal_cell = _nearest_cell(dec, P[-1]) if goal_cell is None else goal_cell
    if len(P) == 1:
        return [start_cell]

    visits = [(start_cell, P[0]), *_crossings(dec, P, _GapStep(dec, P)), (goal_cell, P[-1])]

    if label[goal_cell] != label[start_cell]:
        # The exit point: where the route last leaves a cell of the start's component before
        # it first comes nearest to a cell outside it.
        exit_point = P[0]
        for c, q in visits:
            if label[c] != label[start_cell]:
                break
            if q is not None:
                exit_point = q
        raise RoutingError(
            f"the cell graph does not connect the start's cell {start_cell} to the goal's "
            f"cell {goal_cell}: the route leaves the start's connected component at "
            f"({exit_point[0]:.3f}, {exit_point[1]:.3f}) m (the decomposed free space is "
            "disconnected there, e.g. a gap narrower than the clearance of the decomposition)"
        )

    seq: list[int] = []
    centroids = None  # only needed to join cells that are not adjacent (rare)
    for c, _ in visits:
        if label[c] != label[start_cell] or (seq and seq[-1] == c):
            continue
        if seq and c not in nbrs[seq[-1]]:
            if centroids is None:
                centroids = np.array([cell.centroid for cell in dec.cells])
            seq.extend(_shortest_path(seq[-1], c, nbrs, centroids)[1:])
        else:
            seq.append(c)
    return _remove_loops(seq)
