"""The paper's piece-wise quadratic Bezier (PWB) QP, solved with ProxSuite.

The paper's decision variables are the control points ``P0^i, P1^i, P2^i`` of every segment,
tied by C0 (``P2^i = P0^{i+1}``), C1 (``P2^i - P1^i = P1^{i+1} - P0^{i+1}``) and the end
points. Together these say that the joint is the midpoint of the neighbouring middle points,
``J_{i+1} = (P1^i + P1^{i+1}) / 2``: the curve is a uniform quadratic B-spline whose control
polygon is ``start, Q_0, ..., Q_{S-1}, goal`` (``Q_i = P1^i``). We therefore keep only the
``Q_i`` as variables: C0, C1 and the end points hold *by construction*, there are no equality
rows, and the problem has half the variables (the paper's counts are reported alongside).
With a start (goal) yaw, ``Q_0 = start + s_a u`` (``Q_{S-1} = goal - s_b w``) with a length
``s >= heading_min`` replaces the free point.

Constraints are the paper's: ``H P0, H P1 <= b_safe_in`` and ``H P1, H P2 <= b_safe_out`` of
each segment's cell. Objective (the paper's):
``sum ||P1 - P0||^2 + ||P2 - P1||^2 + lam ||P2 - P0||^2``. Everything is assembled as sparse
products of small maps (no Python loop per constraint row): ``p = T x + t0`` gives all
control points.

Optional, for the curvature-limited variant (:mod:`.curvature`): per segment a direction
``d`` and a length variable ``l`` with ``d . a >= l``, ``d . b >= l`` (legs ``a = P1 - P0``,
``b = P2 - P1``) and ``|b - a| <= 2 kappa (2 l0 l - l0^2)`` (an inscribed polygon of the norm
ball), softened by penalised slacks. Since the hodograph ``2((1 - t) a + t b)`` then has length
at least ``2 l`` and the second derivative is ``2 (b - a)``, the curvature is at most
``|b - a| / (2 l^2) <= kappa``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..curves import BezierCurve
from .corridor import Corridor
from .qp import QProblem, QSolution, solve_qp

__all__ = ["PWBProblem", "build_pwb", "solve_pwb", "segment_cells", "paper_counts"]

#: The paper's objective per segment and coordinate, as a quadratic form over (P0, P1, P2).
_W = np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
_WL = np.array([[1.0, 0.0, -1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 1.0]])


def segment_cells(corridor: Corridor, per_cell: int | np.ndarray) -> np.ndarray:
    """Position in the corridor of each curve segment (``per_cell`` segments per cell)."""
    k = np.broadcast_to(np.asarray(per_cell, dtype=int), (len(corridor),))
    return np.repeat(np.arange(len(corridor)), k)


def paper_counts(corridor: Corridor, seg: np.ndarray) -> tuple[int, int, int]:
    """Variables, equalities and inequalities of the paper's formulation of the same problem
    (all control points as variables; C0, C1 and end points as equality rows)."""
    S = len(seg)
    K = np.array([len(corridor.H[c]) for c in seg])
    return 6 * S, 4 * (S - 1) + 4, int(4 * K.sum())


@dataclass(frozen=True, eq=False)
class PWBProblem:
    """The assembled QP with its variable layout.

    Attributes
    ----------
    qp : QProblem
    seg : numpy.ndarray
        ``(S,)`` corridor position of each segment.
    T, t0 : numpy.ndarray or scipy.sparse matrix, numpy.ndarray
        All control points as ``p = T x + t0`` (``p`` is ``(S, 3, 2)`` flattened); ``T`` is
        dense for small problems.
    n_slack : int
        Number of trailing slack variables (curvature variant).
    heading : tuple of bool
        Whether the start / goal heading lengths are variables.
    """

    qp: QProblem
    seg: np.ndarray
    T: np.ndarray | sp.csr_matrix
    t0: np.ndarray
    n_slack: int = 0
    heading: tuple[bool, bool] = (False, False)

    @property
    def n_segments(self) -> int:
        """Number of Bezier segments S."""
        return len(self.seg)

    def control_points(self, x: np.ndarray) -> np.ndarray:
        """``(S, 3, 2)`` control points from a solution vector ``x``."""
        return (self.T @ x + self.t0).reshape(-1, 3, 2)

    def vector(self, P: np.ndarray) -> np.ndarray:
        """A vector ``x`` whose control points are ``P`` (least squares; exact for a C1 ``P``)."""
        from scipy.sparse.linalg import lsqr

        return lsqr(self.T, np.asarray(P, float).reshape(-1) - self.t0, atol=1e-14, btol=1e-14)[0]


#: Up to this many segments the QP is assembled with dense NumPy arrays (then stored sparse):
#: scipy.sparse's per-call overhead dominated the build of small problems (1.5 ms against
#: 0.2 ms for the bundled worlds); beyond it the sparse products keep memory linear.
DENSE_BUILD_MAX_SEGMENTS = 150


class _Ops:
    """The few matrix operations of the assembly, dense (small problems) or sparse."""

    def __init__(self, dense: bool):
        self.dense = dense

    def coo(self, v, r, c, shape):
        if self.dense:
            M = np.zeros(shape)
            np.add.at(M, (np.asarray(r, int), np.asarray(c, int)), np.asarray(v, float))
            return M
        return sp.csr_matrix((v, (r, c)), shape=shape)

    def eye(self, n: int):
        return np.eye(n) if self.dense else sp.identity(n, format="csr")

    def kron(self, a, b):
        if self.dense:
            return np.kron(np.asarray(a), np.asarray(b))
        return sp.kron(a, b, format="csr")

    def diag(self, v):
        return np.diag(v) if self.dense else sp.diags(v, format="csr")

    def block_diag(self, blocks):
        if self.dense:
            from scipy.linalg import block_diag

            return block_diag(*blocks)
        return sp.block_diag(blocks, format="csr")

    def vstack(self, blocks):
        if self.dense:
            return np.vstack([np.atleast_2d(np.asarray(b)) for b in blocks])
        return sp.vstack(blocks).tocsc()

    def sparse(self, M):
        return sp.csc_matrix(M)


def _unit(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw), np.sin(yaw)])


def _point_map(S: int, start, goal, hs: bool, hg: bool, start_yaw, goal_yaw, n: int, ops: _Ops):
    """``T``, ``t0`` with all control points ``p = T x + t0`` (x: free Q's, then s_a, s_b)."""
    # Q_i = MQ x + q0
    free = np.ones(S, dtype=bool)
    if hs:
        free[0] = False
    if hg:
        free[S - 1] = False
    col_of = -np.ones(S, dtype=int)
    col_of[free] = 2 * np.arange(free.sum())
    i_sa = 2 * int(free.sum())
    i_sb = i_sa + int(hs)
    r, c, v = [], [], []
    q0 = np.zeros(2 * S)
    for d in range(2):
        idx = np.flatnonzero(free)
        r.append(2 * idx + d)
        c.append(col_of[idx] + d)
        v.append(np.ones(len(idx)))
    if hs:
        u = _unit(start_yaw)
        r.append(np.array([0, 1]))
        c.append(np.array([i_sa, i_sa]))
        v.append(u)
        q0[0:2] = start
    if hg:
        w = _unit(goal_yaw)
        r.append(np.array([2 * S - 2, 2 * S - 1]))
        c.append(np.array([i_sb, i_sb]))
        v.append(-w)
        q0[2 * S - 2 :] = goal
    MQ = ops.coo(np.concatenate(v), np.concatenate(r), np.concatenate(c), (2 * S, n))
    # control points from Q: P1^i = Q_i; P0^i = (Q_{i-1} + Q_i)/2, P2^i = (Q_i + Q_{i+1})/2
    i = np.arange(S)
    rows, cols, vals = [], [], []

    def put(point_rows: np.ndarray, q_idx: np.ndarray, w: float) -> None:
        for d in range(2):
            rows.append(point_rows + d)
            cols.append(2 * q_idx + d)
            vals.append(np.full(len(q_idx), w))

    put(6 * i + 2, i, 1.0)  # P1
    inner = i[1:]
    put(6 * inner, inner - 1, 0.5)  # P0 of segments 1..S-1
    put(6 * inner, inner, 0.5)
    first = i[:-1]
    put(6 * first + 4, first, 0.5)  # P2 of segments 0..S-2
    put(6 * first + 4, first + 1, 0.5)
    A = ops.coo(np.concatenate(vals), np.concatenate(rows), np.concatenate(cols), (6 * S, 2 * S))
    t_fixed = np.zeros(6 * S)
    t_fixed[0:2] = start
    t_fixed[6 * S - 2 :] = goal
    return A @ MQ, A @ q0 + t_fixed, i_sa, i_sb


def build_pwb(
    corridor: Corridor,
    start: np.ndarray,
    goal: np.ndarray,
    lam: float,
    per_cell: int | np.ndarray = 1,
    start_yaw: float | None = None,
    goal_yaw: float | None = None,
    curvature: dict | None = None,
    heading_min: float = 0.0,
) -> PWBProblem:
    """Assemble the PWB QP for ``corridor`` (sparse, vectorised).

    Parameters
    ----------
    corridor : Corridor
    start, goal : numpy.ndarray
        ``(2,)`` fixed end points [m].
    lam : float
        Weight lambda of ``||P2 - P0||^2``.
    per_cell : int or array of int
        Segments per corridor cell (at least 2 in all when both headings are given).
    start_yaw, goal_yaw : float, optional
        Headings [rad] the first/last leg must follow.
    curvature : dict, optional
        Curvature restriction: ``{"dir": (S, 2) unit directions, "ell0": (S,) linearisation
        lengths [m], "kappa": bound [1/m], "sides": polygon sides (8), "penalty": slack weight}``
        (see the module doc).
    heading_min : float
        Lower bound [m] on the length of a heading leg (0: the paper's ``>= 0``; a positive
        bound keeps the first/last segment from collapsing into a cusp at the pose).
    """
    t_start = time.perf_counter()
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    seg = segment_cells(corridor, per_cell)
    hs, hg = start_yaw is not None, goal_yaw is not None
    if len(seg) == 1 and hs and hg:  # one segment cannot follow two headings: split it
        seg = np.repeat(seg, 2)
    S = len(seg)
    n_free = 2 * (S - int(hs) - int(hg))
    n_cv = S if curvature is not None else 0
    n = n_free + int(hs) + int(hg) + 2 * n_cv
    ops = _Ops(S <= DENSE_BUILD_MAX_SEGMENTS)
    T, t0, i_sa, i_sb = _point_map(S, start, goal, hs, hg, start_yaw, goal_yaw, n, ops)
    i_ell = n_free + int(hs) + int(hg)
    i_sl = i_ell + n_cv

    # objective: p' Wbig p with Wbig = I_S (x) (W + lam WL) (x) I_2
    Wseg = np.kron(_W + lam * _WL, np.eye(2))
    Wbig = ops.kron(ops.eye(S), Wseg)
    TW = T.T @ Wbig
    P = 2.0 * (TW @ T)
    q = 2.0 * (TW @ t0)
    n_aux = int(hs) + int(hg) + 2 * n_cv
    if n_aux:  # tiny regularisation keeps heading lengths, leg bounds and slacks determined
        P = P + ops.diag(np.r_[np.zeros(n - n_aux), np.full(n_aux, 1e-9)])
    if n_cv:
        q[i_sl:] = float(curvature.get("penalty", 1e4))

    # safe-polytope rows: P1 always, P0 of segments > 0 (b_in), P2 of segments < S-1 (b_out);
    # a joint between two segments of the same cell gets that cell's rows once
    blocks_H, blocks_pt, blocks_b = [], [], []
    for i in range(S):
        c = seg[i]
        H, bi, bo = corridor.H[c], corridor.b_in[c], corridor.b_out[c]
        blocks_H.append(H)
        blocks_pt.append(np.full(len(H), 3 * i + 1))
        blocks_b.append(np.minimum(bi, bo))
        if i < S - 1:
            blocks_H.append(H)
            blocks_pt.append(np.full(len(H), 3 * i + 2))
            blocks_b.append(bo)
        if i > 0 and not (seg[i - 1] == c and np.array_equal(corridor.b_out[c], bi)):
            blocks_H.append(H)
            blocks_pt.append(np.full(len(H), 3 * i))
            blocks_b.append(bi)
    Hs = np.concatenate(blocks_H)
    pt = np.concatenate(blocks_pt)
    m = len(Hs)
    G = ops.coo(
        Hs.reshape(-1),
        np.repeat(np.arange(m), 2),
        np.stack([2 * pt, 2 * pt + 1], 1).reshape(-1),
        (m, 6 * S),
    )
    C_blocks = [G @ T]
    lo = [np.full(m, -np.inf)]
    hi = [np.concatenate(blocks_b) - G @ t0]

    e = ops.eye(n)
    if hs:
        C_blocks.append(e[i_sa])
        lo.append([heading_min])
        hi.append([np.inf])
    if hg:
        C_blocks.append(e[i_sb])
        lo.append([heading_min])
        hi.append([np.inf])

    if curvature is not None:
        D = np.asarray(curvature["dir"], dtype=float)
        ell0 = np.asarray(curvature["ell0"], dtype=float)
        kap = float(curvature["kappa"])
        sides = int(curvature.get("sides", 8))
        ang = 2 * np.pi * np.arange(sides) / sides
        M = np.column_stack([np.cos(ang), np.sin(ang)])
        lin = 2.0 * kap * np.cos(np.pi / sides)  # inscribed polygon of the radius-R disc
        # legs a = P1 - P0, b = P2 - P1 and b - a as maps of p
        eye2 = np.eye(2)
        La = ops.kron(ops.eye(S), np.kron([[-1.0, 1.0, 0.0]], eye2))
        Lb = ops.kron(ops.eye(S), np.kron([[0.0, -1.0, 1.0]], eye2))
        Dm = ops.block_diag([d[None, :] for d in D])  # (S, 2S)
        sel_ell = e[i_ell : i_ell + S]
        sel_sl = e[i_sl : i_sl + S]
        for L in (La, Lb):  # d . leg - l >= 0
            DL = Dm @ L
            C_blocks.append(DL @ T - sel_ell)
            lo.append(-(DL @ t0))
            hi.append(np.full(S, np.inf))
        Mb = ops.kron(ops.eye(S), M)  # (sides S, 2S)
        MB = Mb @ (Lb - La)
        rep = ops.kron(ops.eye(S), np.ones((sides, 1)))  # segment of each row
        C_blocks.append(MB @ T - rep @ ops.diag(lin * 2.0 * ell0) @ sel_ell - rep @ sel_sl)
        lo.append(np.full(sides * S, -np.inf))
        hi.append(-(rep @ (lin * ell0**2)) - MB @ t0)
        C_blocks.append(sel_sl)  # slack >= 0
        lo.append(np.zeros(S))
        hi.append(np.full(S, np.inf))

    C = ops.sparse(ops.vstack(C_blocks))
    P = ops.sparse(P)
    qp = QProblem(
        P=P,
        q=q,
        A=sp.csc_matrix((0, n)),
        b=np.zeros(0),
        C=C,
        l=np.concatenate([np.asarray(v, float) for v in lo]),
        u=np.concatenate([np.asarray(v, float) for v in hi]),
        build_time=time.perf_counter() - t_start,
    )
    return PWBProblem(
        qp=qp, seg=seg, T=T, t0=np.asarray(t0).ravel(), n_slack=n_cv, heading=(hs, hg)
    )


def solve_pwb(
    prob: PWBProblem, x0: np.ndarray | None = None, **kw
) -> tuple[QSolution, BezierCurve | None]:
    """Solve an assembled PWB problem; returns the solution and the curve (None unless found)."""
    sol = solve_qp(prob.qp, x0=x0, **kw)
    if not sol.found:
        return sol, None
    return sol, BezierCurve(prob.control_points(sol.x))
