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
    "Rows",
    "objective_terms",
    "joint_jumps",
    "add_smoothness",
    "region_rows",
    "leg_rows",
    "polygon_rows",
    "curvature_cones",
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


#: ``b - a = P0 - 2 P1 + P2`` as weights on the control points.
_BMA = np.array([1.0, -2.0, 1.0])


class Rows:
    """Rows ``lo <= C x <= hi`` of a QP, appended block by block (triplets and bounds)."""

    def __init__(self):
        self.C = Triplets()
        self.lo: list[np.ndarray] = []
        self.hi: list[np.ndarray] = []
        self.n = 0  # rows so far

    def bounds(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Close a block of rows whose entries are in ``C``: their bounds."""
        self.lo.append(lower)
        self.hi.append(upper)
        self.n += len(lower)

    def direct(self, cols, lower: float, upper: float) -> None:
        """One row ``lower <= x_c <= upper`` per column ``c`` of ``cols``."""
        cols = np.asarray(cols, dtype=int)
        self.C.add(self.n + np.arange(len(cols)), cols, np.ones(len(cols)))
        self.bounds(np.full(len(cols), lower, dtype=float), np.full(len(cols), upper, dtype=float))


def objective_terms(maps: PointMaps, S: int, n: int, n_aux: int, lam: float, dense: bool):
    """``T`` (all control points ``p = T x + t0``), the Hessian ``P`` and linear term ``q`` of
    the paper's objective ``sum_i sum_d p_id' (W + lam WL) p_id`` (``1/2 x'Px + q'x`` with
    ``P = 2 T'WT``), and the triplets of the tiny regularisation of the last ``n_aux``
    variables (heading lengths, leg bounds, slacks), which keeps them determined.

    The smoothness term is added separately (:func:`add_smoothness`)."""
    c, v = maps.col, maps.val  # (S, 3, 2, 2)
    Tt = Triplets()
    Tt.add(np.repeat(np.arange(6 * S), 2), c.reshape(-1), v.reshape(-1))
    T = Tt.matrix((6 * S, n), dense)
    Pt = Triplets()
    W6 = objective_block(float(lam))  # 2 (W + lam WL) on (P0, P1, P2) x (x, y)
    if dense:  # small: two dense products
        WT = (W6 @ T.reshape(S, 6, n)).reshape(6 * S, n)
        P0 = T.T @ WT
        q = WT.T @ maps.const.reshape(-1)
    else:  # large: sparse products (T has two entries per row, W is block diagonal)
        WT = (sp.kron(sp.identity(S, format="csr"), W6, format="csr") @ T).tocsc()
        P0 = (T.T @ WT).tocsc()
        q = WT.T @ maps.const.reshape(-1)
    if n_aux:
        idx = np.arange(n - n_aux, n)
        if dense:
            P0[idx, idx] += 1e-9
        else:
            Pt.add(idx, idx, 1e-9)
    return T, P0, q, Pt


def joint_jumps(S: int, dense: bool):
    """``(2 (S - 1), 6 S)`` map from the control points (flattened ``(S, 3, 2)``) to the jump
    of the second derivative across each joint, ``B''_{i+1} - B''_i`` with
    ``B''_i = 2 (P0 - 2 P1 + P2)_i`` [m] (x and y rows of each joint)."""
    j = np.arange(S - 1)
    r = (2 * j[:, None] + np.arange(2)[None, :]).reshape(-1)  # rows (joint, coordinate)
    d = np.tile(np.arange(2), S - 1)
    jr = np.repeat(j, 2)
    Jt = Triplets()
    for k, w in enumerate(2.0 * _BMA):  # + segment i + 1, - segment i, point k
        Jt.add(r, 6 * (jr + 1) + 2 * k + d, np.full(r.size, w))
        Jt.add(r, 6 * jr + 2 * k + d, np.full(r.size, -w))
    return Jt.matrix((2 * (S - 1), 6 * S), dense)


def add_smoothness(T, t0: np.ndarray, P0, q: np.ndarray, weight: float, dense: bool):
    """Add ``weight * sum_joints ||B''_{i+1} - B''_i||^2`` to the objective ``1/2 x'Px + q'x``
    (``P += 2 w E'E``, ``q += 2 w E'e`` with ``E x + e`` the jumps; a constant is dropped).

    Along the uniform quadratic B-spline the jump is the third difference of its control
    polygon ``start, Q_0, ..., Q_{S-1}, goal``; at a joint, where the tangent ``B'`` is shared,
    the curvature jumps by ``(B' x (B''_{i+1} - B''_i)) / |B'|^3``. Returns ``(P0, q)``.
    """
    S = T.shape[0] // 6
    if S < 2 or weight == 0.0:
        return P0, q
    J = joint_jumps(S, dense)
    E = J @ T
    e = J @ t0
    if dense:
        return P0 + 2.0 * weight * (E.T @ E), q + 2.0 * weight * (E.T @ e)
    E = sp.csc_matrix(E)
    return (P0 + 2.0 * weight * (E.T @ E)).tocsc(), q + 2.0 * weight * (E.T @ e)


def region_rows(corridor: Corridor, seg: np.ndarray, maps: PointMaps, rows: Rows):
    """The safe-polytope rows (the first block of ``rows``); returns the control point
    (0, 1, 2) each row is on.

    ``P1 = Q_i`` of every segment gets ``b_in`` and ``b_out``; a joint between two cells gets
    the rows of both (``b_out`` of the first as P2, ``b_in`` of the second as P0). A joint
    inside one cell is the midpoint of two Q's already in that (convex) cell: no rows.
    """
    S = len(seg)
    K = np.array([len(h) for h in corridor.H])
    Hcat = np.concatenate(corridor.H)
    off = np.cumsum(K) - K
    bin_, bout = np.concatenate(corridor.b_in), np.concatenate(corridor.b_out)
    bmin = np.minimum(bin_, bout)
    cut = np.flatnonzero(seg[1:] != seg[:-1])  # joints between segments i and i+1 of two cells
    # (segment, point, cell) of each block of rows
    blk_seg = np.concatenate([np.arange(S), cut, cut + 1])
    blk_pt = np.repeat(np.array([1, 2, 0]), [S, len(cut), len(cut)])
    blk_cell = seg[blk_seg]
    nb = np.repeat(np.arange(len(blk_seg)), K[blk_cell])  # block of each row
    within = np.arange(len(nb)) - np.repeat(np.cumsum(K[blk_cell]) - K[blk_cell], K[blk_cell])
    ridx = off[blk_cell][nb] + within  # row of the concatenated cells' H
    kind = blk_pt[nb]
    bsrc = np.where(kind == 1, bmin[ridx], np.where(kind == 2, bout[ridx], bin_[ridx]))
    m_reg = len(ridx)
    # each row is h . point: two coordinates of two terms each
    rs, hr = blk_seg[nb], Hcat[ridx]
    rows.C.add(
        np.repeat(np.arange(m_reg), 4),
        maps.col[rs, kind].reshape(-1),
        (hr[:, :, None] * maps.val[rs, kind]).reshape(-1),
    )
    shift = np.einsum("rd,rd->r", hr, maps.const[rs, kind])
    rows.bounds(np.full(m_reg, -np.inf), bsrc - shift)
    return kind


def heading_cone_rows(corridor: Corridor, seg: np.ndarray, maps: PointMaps, rows: Rows) -> None:
    """``m . leg >= 0`` for the two edge normals ``m`` of the cone of each segment's region
    and both legs ``a = P1 - P0``, ``b = P2 - P1`` (four rows per segment,
    :func:`~hybridplan.smoothing.body.cone_normals`): the tangent, a conic combination of the
    legs, then stays in the cone."""
    from .body import cone_normals

    cones = corridor.cones
    iS = np.array([i for i in range(len(seg)) if cones[seg[i]] is not None], dtype=int)
    if not len(iS):
        return
    M = np.array([cone_normals(*cones[seg[i]]) for i in iS])  # (s, 2 normals, 2)
    for j in (0, 1):
        m = M[:, j]
        for k in (0, 1):
            Ak = np.zeros((len(iS), 3, 2))
            Ak[:, k], Ak[:, k + 1] = -m, m
            sh = point_rows(maps, rows.n, iS, Ak, rows.C)
            rows.bounds(-sh, np.full(len(iS), np.inf))


def leg_rows(maps: PointMaps, D: np.ndarray, i_ell: int, rows: Rows) -> None:
    """``d . leg - l >= 0`` for the legs ``a = P1 - P0`` and ``b = P2 - P1`` of every
    segment (directions ``D``, length variables from column ``i_ell``)."""
    S = len(D)
    iS = np.arange(S)
    for k in (0, 1):
        Ak = np.zeros((S, 3, 2))
        Ak[:, k], Ak[:, k + 1] = -D, D
        sh = point_rows(maps, rows.n, iS, Ak, rows.C)
        rows.C.add(rows.n + iS, i_ell + iS, -1.0)
        rows.bounds(-sh, np.full(S, np.inf))


def polygon_rows(maps, ell0, kap: float, sides: int, i_ell: int, i_sl: int, rows: Rows):
    """``|b - a|`` bounded through an inscribed polygon of ``sides`` edges:
    ``M_s . (b - a) <= 2 kappa cos(pi / sides) (2 l0 l - l0^2) + slack``."""
    S = len(ell0)
    iS = np.arange(S)
    ang = 2 * np.pi * np.arange(sides) / sides
    M = np.column_stack([np.cos(ang), np.sin(ang)])
    lin = 2.0 * kap * np.cos(np.pi / sides)
    Am = np.einsum("k,sd->skd", _BMA, M)
    Am = np.broadcast_to(Am[None], (S, sides, 3, 2)).reshape(S * sides, 3, 2)
    segs = np.repeat(iS, sides)
    sh = point_rows(maps, rows.n, segs, Am, rows.C)
    rr = rows.n + np.arange(S * sides)
    rows.C.add(rr, i_ell + segs, -2.0 * lin * ell0[segs])
    rows.C.add(rr, i_sl + segs, -1.0)
    rows.bounds(np.full(S * sides, -np.inf), -lin * ell0[segs] ** 2 - sh)


def curvature_cones(maps, ell0, kap: float, n: int, i_ell: int, i_sl: int):
    """The exact cones ``|b - a| <= 2 kappa (2 l0 l - l0^2) + slack`` as ``K x + k`` in
    ``(t_i, v_i)`` triples (``QProblem.K``, ``QProblem.k``)."""
    S = len(ell0)
    iS = np.arange(S)
    Av = np.zeros((2 * S, 3, 2))
    Av[0::2, :, 0] = Av[1::2, :, 1] = _BMA
    Vt = Triplets()
    kv = point_rows(maps, 0, np.repeat(iS, 2), Av, Vt)  # v_i = (b - a)_i = V x + kv
    # cone i is rows (3 i, 3 i + 1, 3 i + 2) = (t_i, v_i): t_i = 4 kappa l0 l + s - ...
    Kt = Triplets()
    vr = np.concatenate(Vt.r)
    Kt.add(3 * (vr // 2) + 1 + vr % 2, np.concatenate(Vt.c), np.concatenate(Vt.v))
    Kt.add(3 * iS, i_ell + iS, 4.0 * kap * ell0)
    Kt.add(3 * iS, i_sl + iS, np.ones(S))
    cone_K = Kt.matrix((3 * S, n), False).tocsr()
    cone_k = np.empty(3 * S)
    cone_k[0::3] = -2.0 * kap * ell0**2
    cone_k[1::3], cone_k[2::3] = kv[0::2], kv[1::2]
    return cone_K, cone_k
