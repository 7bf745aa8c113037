"""Building blocks of the PWB QP's assembly (:func:`hybridplan.smoothing.pwb.build_pwb`):
control points as affine maps of the variables, COO triplets, the objective block, rows on
control points, and the guess along the corridor that the screened solve starts from. All
of it is array code: no Python loop per segment or row.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp

from .corridor import Corridor

__all__ = [
    "PointMaps",
    "Triplets",
    "point_terms",
    "objective_block",
    "no_rows",
    "point_rows",
    "guess_middle_points",
    "guess_vector",
    "unit",
]

#: The paper's objective per segment and coordinate, as a quadratic form over (P0, P1, P2).
_W = np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
_WL = np.array([[1.0, 0.0, -1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 1.0]])


def unit(yaw: float) -> np.ndarray:
    """The unit vector of heading ``yaw`` [rad]."""
    return np.array([np.cos(yaw), np.sin(yaw)])


@functools.lru_cache(maxsize=64)
def point_terms(S: int) -> tuple[np.ndarray, np.ndarray]:
    """``(S, 3, 2)`` indices of the two Q's of each control point and their weights (cached
    per S; read-only)."""
    i = np.arange(S)
    qj = np.empty((S, 3, 2), dtype=int)
    qj[:, 0, 0], qj[:, 0, 1] = np.maximum(i - 1, 0), i
    qj[:, 1] = i[:, None]
    qj[:, 2, 0], qj[:, 2, 1] = i, np.minimum(i + 1, S - 1)
    w = np.empty((S, 3, 2))
    w[:, 0], w[:, 1], w[:, 2] = 0.5, (1.0, 0.0), 0.5
    w[0, 0] = w[S - 1, 2] = 0.0  # the fixed end points
    qj.flags.writeable = w.flags.writeable = False
    return qj, w


class PointMaps:
    """Every control point as an affine map of ``x``, in arrays (no Python loop per segment).

    Coordinate ``d`` of point ``k`` (P0, P1, P2) of segment ``i`` is
    ``sum_t val[i, k, d, t] * x[col[i, k, d, t]] + const[i, k, d]`` with two terms ``t``:
    ``P1 = Q_i``, ``P0 = (Q_{i-1} + Q_i) / 2``, ``P2 = (Q_i + Q_{i+1}) / 2`` (the end points are
    constants), and each ``Q_j`` is a pair of free variables or a pose plus a heading length
    times the pose's direction.
    """

    def __init__(self, S: int, start, goal, hs: bool, hg: bool, start_yaw, goal_yaw):
        free = np.ones(S, dtype=bool)
        free[0] &= not hs
        free[S - 1] &= not hg
        n_free = 2 * int(free.sum())
        self.i_sa, self.i_sb = n_free, n_free + int(hs)
        qc = np.zeros((S, 2), dtype=int)  # column, weight and constant of each Q coordinate
        qw = np.ones((S, 2))
        qk = np.zeros((S, 2))
        qc[free] = 2 * np.arange(free.sum())[:, None] + np.arange(2)
        if hs:
            qc[0], qw[0], qk[0] = self.i_sa, unit(start_yaw), start
        if hg:
            qc[S - 1], qw[S - 1], qk[S - 1] = self.i_sb, -unit(goal_yaw), goal
        qj, w = point_terms(S)
        self.col = qc[qj].transpose(0, 1, 3, 2)  # (S, 3, 2 coordinates, 2 terms)
        self.val = (w[:, :, :, None] * qw[qj]).transpose(0, 1, 3, 2)
        self.const = np.einsum("ikt,iktd->ikd", w, qk[qj])
        self.const[0, 0] += start
        self.const[S - 1, 2] += goal


class Triplets:
    """COO triplets of one matrix, turned into a dense array or a CSC matrix at the end."""

    def __init__(self):
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []

    def add(self, r, c, v) -> None:
        """Append entries ``(r, c) = v`` (arrays of one shape, or broadcastable)."""
        r, c, v = np.asarray(r), np.asarray(c), np.asarray(v, float)
        if not (r.shape == c.shape == v.shape):
            r, c, v = np.broadcast_arrays(r, c, v)
        self.r.append(r.ravel())
        self.c.append(c.ravel())
        self.v.append(v.ravel())

    def matrix(self, shape: tuple[int, int], dense: bool):
        """The summed entries as a dense array or a CSC matrix of ``shape``."""
        if not self.r:
            return np.zeros(shape) if dense else sp.csc_matrix(shape)
        r, c, v = np.concatenate(self.r), np.concatenate(self.c), np.concatenate(self.v)
        if dense:
            flat = np.bincount(r * shape[1] + c, weights=v, minlength=shape[0] * shape[1])
            return flat.reshape(shape)
        return sp.csc_matrix((v, (r, c)), shape=shape)


@functools.lru_cache(maxsize=64)
def objective_block(lam: float) -> np.ndarray:
    """``2 (W + lam WL)`` of one segment on its 6 coordinates ``(P0, P1, P2) x (x, y)``."""
    W6 = np.kron(2.0 * (_W + lam * _WL), np.eye(2))
    W6.flags.writeable = False
    return W6


@functools.lru_cache(maxsize=64)
def no_rows(n: int) -> sp.csc_matrix:
    """The empty equality matrix ``(0, n)`` (shared: nothing writes to it)."""
    return sp.csc_matrix((0, n))


def point_rows(maps: PointMaps, row0: int, seg_i: np.ndarray, A: np.ndarray, out: Triplets):
    """Rows ``row0 + r``: ``sum_{k,d} A[r, k, d] * point(seg_i[r], k)_d`` as triplets; returns
    the constant part of each row (to move to the bound)."""
    R = len(seg_i)
    cols = maps.col[seg_i]  # (R, 3, 2, 2)
    vals = A[:, :, :, None] * maps.val[seg_i]
    rows = np.broadcast_to((row0 + np.arange(R))[:, None, None, None], cols.shape)
    nz = vals != 0.0
    out.add(rows[nz], cols[nz], vals[nz])
    return np.einsum("rkd,rkd->r", A, maps.const[seg_i])


def guess_middle_points(corridor: Corridor, seg: np.ndarray, start, goal) -> np.ndarray:
    """``(S, 2)`` middle points spread along each cell's guide piece (``j + 1/2`` of ``k``)."""
    if corridor.guide is not None:
        g = np.asarray(corridor.guide)
        a, b = g[:, 0], g[:, 1]
    else:  # start, the portals' midpoints, goal: each leg lies in its (convex) cell
        mids = np.asarray(corridor.portals).reshape(-1, 2, 2).mean(axis=1)
        pts = np.vstack([start, mids, goal])
        a, b = pts[:-1], pts[1:]
    S = len(seg)
    first = np.flatnonzero(np.concatenate([[True], seg[1:] != seg[:-1]]))
    run = np.diff(np.append(first, S))
    j = np.arange(S) - np.repeat(first, run)
    f = ((j + 0.5) / np.repeat(run, run))[:, None]
    return a[seg] + f * (b[seg] - a[seg])


def guess_vector(maps, Qg, n, start, goal, hs, hg, start_yaw, goal_yaw, hmin) -> np.ndarray:
    """The vector ``x`` of the guessed middle points ``Qg`` (heading lengths projected)."""
    x = np.zeros(n)
    S = len(Qg)
    free = np.ones(S, dtype=bool)
    free[0] &= not hs
    free[S - 1] &= not hg
    x[maps.col[:, 1, :, 0][free].ravel()] = Qg[free].ravel()
    if hs:
        x[maps.i_sa] = max(hmin, float((Qg[0] - start) @ unit(start_yaw)))
    if hg:
        x[maps.i_sb] = max(hmin, float((goal - Qg[S - 1]) @ unit(goal_yaw)))
    return x
