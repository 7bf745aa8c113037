"""The crossing search over all of a route's segments at once gives the floats of the former
search, one segment at a time (kept here as the reference)."""

from __future__ import annotations

import numpy as np
import shapely

from hybridplan.cells.decomposition import decompose
from hybridplan.routing import cells as C
from hybridplan.world.generators import random_world
from hybridplan.world.model import world_from_dict


def _reference_intervals(stack, p0, p1):
    """The former per-segment clip (one STRtree query and one clip per segment)."""
    H, b, starts, counts, lo, hi, boxes = stack
    a, c = np.minimum(p0, p1) - C._BOX_PAD, np.maximum(p0, p1) + C._BOX_PAD
    cand = np.sort(boxes.query(shapely.linestrings([a, c])))
    near = cand[np.all((lo[cand] <= c) & (hi[cand] >= a), axis=1)]
    if len(near) == 0:
        return near, np.ones(0), np.zeros(0)
    cnt = counts[near]
    sub = np.cumsum(np.concatenate([[0], cnt[:-1]]))
    rows = np.repeat(starts[near] - sub, cnt) + np.arange(int(cnt.sum()))
    Hs = H[rows]
    d = p1 - p0
    num = b[rows] - Hs @ p0
    den = Hs @ d
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = num / den
    lower = np.where(den < 0, ratio, -np.inf)
    upper = np.where(den > 0, ratio, np.inf)
    upper = np.where((den == 0) & (num < 0), -np.inf, upper)
    t_in = np.maximum(np.maximum.reduceat(lower, sub), 0.0)
    t_out = np.minimum(np.minimum.reduceat(upper, sub), 1.0)
    return near, t_in, t_out


def test_all_segments_at_once_equal_one_at_a_time():
    for seed in range(6):
        world = world_from_dict(random_world(seed, n_obstacles=25))
        dec = decompose(world, "merged", world.clearance)
        stack = C._stack(dec)
        rng = np.random.default_rng(seed)
        xmin, ymin, xmax, ymax = world.bounds
        walk = np.cumsum(rng.normal(0.0, 0.3, (250, 2)), axis=0) + [xmax / 2, ymax / 2]
        P = np.clip(walk, [xmin, ymin], [xmax, ymax])
        P[5] = P[4]  # a zero-length segment
        seg, cell = C._candidates(stack, P)
        t_in, t_out = C._clip(stack, P, seg, cell)
        for k in range(len(P) - 1):
            near, a, b = _reference_intervals(stack, P[k], P[k + 1])
            mine = seg == k
            assert np.array_equal(near, cell[mine])
            assert np.array_equal(a, t_in[mine]) and np.array_equal(b, t_out[mine])
        cells = C.route_to_cells(dec, P)
        assert cells and all(
            b in {j for i, j in dec.adjacency if i == a} | {i for i, j in dec.adjacency if j == a}
            for a, b in zip(cells, cells[1:], strict=False)
        )
