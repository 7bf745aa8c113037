"""Searches of a reference polyline on Python floats, for the pure-pursuit loop.

The loop runs one control period at a time, so NumPy's per-call overhead on 2-vectors and
windows of a few dozen samples dominated it. These helpers compute the same floats with
scalar arithmetic (``+ - * /`` and ``sqrt`` round identically in Python and NumPy):

* a squared distance ``dx * dx + dy * dy`` is what ``np.sum(d ** 2, axis=1)`` gives on two
  columns, and its square root what ``np.linalg.norm(d, axis=1)`` gives;
* the nearest sample is the first minimum, as ``np.argmin``;
* :func:`interp` follows ``np.interp``'s formula and special cases for one point;
* :class:`ReferenceSearch` skips samples that cannot be the nearest, by the triangle
  inequality with a margin far above the rounding errors;
* a dot product of 2-vectors stays NumPy's (``np.dot`` may round differently from
  ``a0 * b0 + a1 * b1``): :class:`StopDistance` calls it on a reused buffer and takes the
  norms of the reference chords from ``np.vecdot``, which calls the same dot kernel per row.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

__all__ = ["ReferenceSearch", "StopDistance", "first_beyond", "interp", "nearest", "window_max"]


def nearest(xs: list[float], ys: list[float], lo: int, hi: int, px: float, py: float) -> int:
    """Index in ``[lo, hi)`` (``lo < hi``) of the reference sample ``(xs[k], ys[k])`` [m]
    nearest to ``(px, py)`` [m]: the first one at the smallest squared distance."""
    dx, dy = xs[lo] - px, ys[lo] - py
    best, k_best = dx * dx + dy * dy, lo
    for k in range(lo + 1, hi):
        dx, dy = xs[k] - px, ys[k] - py
        d = dx * dx + dy * dy
        if d < best:
            best, k_best = d, k
    return k_best


def first_beyond(xs: list[float], ys: list[float], lo: int, px: float, py: float, dist) -> int:
    """First index from ``lo`` on whose sample is at least ``dist`` [m] from ``(px, py)``
    [m], else the last index."""
    sqrt = math.sqrt
    for k in range(lo, len(xs)):
        dx, dy = xs[k] - px, ys[k] - py
        if sqrt(dx * dx + dy * dy) >= dist:
            return k
    return len(xs) - 1


#: Relative and absolute [m] slack of the bounds that let :class:`ReferenceSearch` skip
#: samples: far larger than the rounding errors of the distances (~1e-16 relative).
_REL, _ABS = 1e-9, 1e-12


class ReferenceSearch:
    """:func:`nearest` and :func:`first_beyond` over the samples ``pts`` ``(N, 2)`` [m], with
    the same answers; the nearest sample is searched from a pivot ``idx`` (one of the first
    ``n_pivots`` samples) over at most ``width`` samples.

    For each pivot the smallest distance to the samples ``head`` to ``width - 1`` places
    after it is tabled. With ``D`` the robot's distance to the pivot, a sample farther than
    ``2 D`` from the pivot is farther from the robot than the pivot, so not the nearest:
    when the tabled distance exceeds ``2 D`` (with the slack ``_REL``, ``_ABS``), only the
    first ``head`` samples are searched.
    """

    def __init__(self, pts: np.ndarray, n_pivots: int, width: int, head: int = 4) -> None:
        pts = np.asarray(pts, dtype=float)
        N = len(pts)
        self.xs, self.ys = pts[:, 0].tolist(), pts[:, 1].tolist()
        self.head = head
        far = np.full(n_pivots, np.inf)
        for m in range(head, width):
            n = min(n_pivots, N - m)  # the pivots with a sample m places after them
            if n <= 0:
                break
            d = pts[m : m + n] - pts[:n]
            np.minimum(far[:n], np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]), out=far[:n])
        self.far = far.tolist()

    def nearest(self, idx: int, hi: int, px: float, py: float) -> int:
        """:func:`nearest` over ``[idx, hi)``, ``hi <= idx + width``."""
        dx, dy = self.xs[idx] - px, self.ys[idx] - py
        if self.far[idx] > 2.0 * math.sqrt(dx * dx + dy * dy) * (1.0 + _REL) + _ABS:
            hi = min(hi, idx + self.head)
        return nearest(self.xs, self.ys, idx, hi, px, py)

    def first_beyond(self, idx: int, px: float, py: float, dist) -> int:
        """:func:`first_beyond` from ``idx``."""
        return first_beyond(self.xs, self.ys, idx, px, py, dist)


def window_max(values: np.ndarray, width: int) -> list[float]:
    """``max(values[i : i + width])`` for every ``i`` (windows cut at the end), as floats.

    By doubling: the maxima over windows of 1, 2, 4, ... samples, then two overlapping
    windows of the largest power of two not above ``width``; a maximum is exact, so each
    value equals the slice's ``max()``."""
    n = len(values)
    if n == 0:
        return []
    width = max(1, min(int(width), n))
    m = np.concatenate([np.asarray(values, dtype=float), np.full(width, -np.inf)])
    p = 1
    while 2 * p <= width:
        m = np.maximum(m[:-p], m[p:])
        p *= 2
    # m[i] = max(values[i : i + p]) (padding -inf); combine [i, i + p) and [i + width - p, ..)
    return np.maximum(m[:n], m[width - p : width - p + n]).tolist()


def interp(x: float, xp: list[float], fp: list[float]) -> float:
    """``np.interp(x, xp, fp)`` for one point ``x``, with ``xp`` non-decreasing: the same
    index (the last ``j`` with ``xp[j] <= x``), formula ``slope * (x - xp[j]) + fp[j]`` and
    special cases (outside: the end values; on a sample or at the last one: its value;
    NaN in one direction: the other)."""
    n = len(xp)
    if n == 1:
        return fp[0]
    if x != x:
        return x
    if x > xp[-1]:
        return fp[-1]
    if x < xp[0]:
        return fp[0]
    j = bisect_right(xp, x) - 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    out = slope * (x - xp[j]) + fp[j]
    if out != out:
        out = slope * (x - xp[j + 1]) + fp[j + 1]
        if out != out and fp[j] == fp[j + 1]:
            out = fp[j]
    return out


class StopDistance:
    """Distance [m] along a gear segment's reference ``(K, 2)`` from the robot's projection
    to its end (negative once past the stop line); on the last reference interval, to the
    stop line through the end normal to ``tangent`` (the unit tangent at the end)."""

    def __init__(self, ref: np.ndarray, tangent: np.ndarray) -> None:
        ref = np.ascontiguousarray(ref, dtype=float)
        self.K = len(ref)
        self.xs, self.ys = ref[:, 0].tolist(), ref[:, 1].tolist()
        chords = np.diff(ref, axis=0)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(chords, axis=1))])
        self.arc = arc.tolist()
        self.rows = list(chords)
        if hasattr(np, "vecdot"):
            sq = np.vecdot(chords, chords)
        else:  # NumPy < 2.0 (the package allows 1.24): the same dot product, row by row
            sq = np.array([np.dot(c, c) for c in chords])
        self.norms = np.sqrt(sq).tolist()
        self.tangent = tangent
        self._u = np.empty(2)

    def __call__(self, idx: int, px: float, py: float) -> float:
        """From the robot at ``(px, py)`` [m], nearest to sample ``idx``."""
        u = self._u
        if idx >= self.K - 2:
            u[0], u[1] = px - self.xs[-1], py - self.ys[-1]
            return -float(np.dot(u, self.tangent))
        u[0], u[1] = px - self.xs[idx], py - self.ys[idx]
        along = float(np.dot(u, self.rows[idx])) / max(self.norms[idx], 1e-300)
        return (self.arc[-1] - self.arc[idx]) - along
