"""The paper's piece-wise quadratic Bezier (PWB) QP, solved with ProxSuite.

Decision variables: the joints ``J_1 .. J_{S-1}`` (``J_0`` = start and ``J_S`` = goal are
fixed, so C0 and the end-point equalities hold by construction) and the middle control points
``Q_0 .. Q_{S-1}``; segment ``i`` is ``(P0, P1, P2) = (J_i, Q_i, J_{i+1})``. Constraints:
``H P0, H P1 <= b_safe_in`` and ``H P1, H P2 <= b_safe_out`` of the segment's cell; C1 at
every inner joint, ``2 J_{i+1} - Q_i - Q_{i+1} = 0`` (the paper's
``P2^i - P1^i = P1^{i+1} - P0^{i+1}``); with a start/goal heading, the first/last leg
along it with a length ``>= 0`` (an extra variable). Objective (the paper's):
``sum ||P1 - P0||^2 + ||P2 - P1||^2 + lam ||P2 - P0||^2``.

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

__all__ = ["PWBProblem", "build_pwb", "solve_pwb", "segment_cells"]


def segment_cells(corridor: Corridor, per_cell: int | np.ndarray) -> np.ndarray:
    """Position in the corridor of each curve segment (``per_cell`` segments per cell)."""
    k = np.broadcast_to(np.asarray(per_cell, dtype=int), (len(corridor),))
    return np.repeat(np.arange(len(corridor)), k)


@dataclass(frozen=True, eq=False)
class PWBProblem:
    """The assembled QP with its variable layout.

    Attributes
    ----------
    qp : QProblem
    seg : numpy.ndarray
        ``(S,)`` corridor position of each segment.
    start, goal : numpy.ndarray
    n_joint : int
        Number of free joints ``S - 1``.
    heading : tuple of bool
        Whether the start / goal heading variables exist.
    """

    qp: QProblem
    seg: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    n_joint: int
    heading: tuple[bool, bool]
    n_slack: int = 0

    @property
    def n_segments(self) -> int:
        """Number of Bezier segments S."""
        return len(self.seg)

    def control_points(self, x: np.ndarray) -> np.ndarray:
        """``(S, 3, 2)`` control points from a solution vector ``x``."""
        S = self.n_segments
        J = np.vstack([self.start, x[: 2 * self.n_joint].reshape(-1, 2), self.goal])
        Q = x[2 * self.n_joint : 2 * self.n_joint + 2 * S].reshape(S, 2)
        return np.stack([J[:-1], Q, J[1:]], axis=1)

    def vector(self, P: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`control_points` (heading lengths recovered from the legs)."""
        x = [P[1:, 0].reshape(-1), P[:, 1].reshape(-1)]
        if self.heading[0]:
            x.append([np.linalg.norm(P[0, 1] - P[0, 0])])
        if self.heading[1]:
            x.append([np.linalg.norm(P[-1, 2] - P[-1, 1])])
        return np.concatenate(x)


def _unit(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw), np.sin(yaw)])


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
        Segments per corridor cell.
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
    t0 = time.perf_counter()
    seg = segment_cells(corridor, per_cell)
    S = len(seg)
    nJ = S - 1
    nQ = S
    hs, hg = start_yaw is not None, goal_yaw is not None
    n_cv = S if curvature is not None else 0  # one length and one slack per segment
    n = 2 * nJ + 2 * nQ + hs + hg + 2 * n_cv
    i_ell = 2 * nJ + 2 * nQ + hs + hg
    i_sl = i_ell + n_cv
    iJ = lambda j: 2 * (j - 1)  # noqa: E731  (joint j = 1..S-1)
    iQ = lambda i: 2 * nJ + 2 * i  # noqa: E731
    i_hs = 2 * nJ + 2 * nQ
    i_hg = i_hs + hs

    # ---- objective: per segment and coordinate, x' W x over (P0, P1, P2)
    W = np.array([[1 + lam, -1, -lam], [-1, 2, -1], [-lam, -1, 1 + lam]], dtype=float)
    # variable index of (P0, P1, P2) per segment and coordinate; -1 = fixed
    idx = np.full((S, 3), -1, dtype=int)
    idx[1:, 0] = 2 * np.arange(nJ)
    idx[:, 1] = 2 * nJ + 2 * np.arange(S)
    idx[:-1, 2] = 2 * np.arange(nJ)
    fixed = np.zeros((S, 3, 2))
    fixed[0, 0] = start
    fixed[-1, 2] = goal
    rows, cols, vals = [], [], []
    q = np.zeros(n)
    for a in range(3):
        for b in range(3):
            for d in range(2):
                ia, ib = idx[:, a], idx[:, b]
                both = (ia >= 0) & (ib >= 0)
                rows.append(ia[both] + d)
                cols.append(ib[both] + d)
                vals.append(np.full(both.sum(), 2.0 * W[a, b]))
                lin = (ia >= 0) & (ib < 0)
                np.add.at(q, ia[lin] + d, 2.0 * W[a, b] * fixed[lin, b, d])
    P = sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    n_aux = hs + hg + 2 * n_cv
    if n_aux:  # tiny regularisation keeps heading lengths, leg bounds and slacks determined
        P = P + sp.diags(np.r_[np.zeros(n - n_aux), np.full(n_aux, 1e-9)])
    if n_cv:
        q[i_sl:] = float(curvature.get("penalty", 1e4))

    # ---- equalities: C1 at inner joints, headings
    er, ec, ev, eb = [], [], [], []
    row = 0
    for i in range(S - 1):
        j = i + 1
        for d in range(2):
            er += [row, row, row]
            ec += [iJ(j) + d, iQ(i) + d, iQ(i + 1) + d]
            ev += [2.0, -1.0, -1.0]
            eb.append(0.0)
            row += 1
    if hs:
        u = _unit(start_yaw)
        for d in range(2):  # Q_0 - s u = start
            er += [row, row]
            ec += [iQ(0) + d, i_hs]
            ev += [1.0, -u[d]]
            eb.append(start[d])
            row += 1
    if hg:
        w = _unit(goal_yaw)
        for d in range(2):  # Q_{S-1} + s w = goal
            er += [row, row]
            ec += [iQ(S - 1) + d, i_hg]
            ev += [1.0, w[d]]
            eb.append(goal[d])
            row += 1

    # ---- inequalities: cell rows for every free control point
    blocks_H, blocks_var, blocks_b = [], [], []
    for i in range(S):
        c = seg[i]
        H, bi, bo = corridor.H[c], corridor.b_in[c], corridor.b_out[c]
        blocks_H.append(H)
        blocks_var.append(np.full(len(H), iQ(i)))
        blocks_b.append(np.minimum(bi, bo))
        if i < S - 1:  # P2 of segment i = joint i+1, in P_safe_out of its cell
            blocks_H.append(H)
            blocks_var.append(np.full(len(H), iJ(i + 1)))
            blocks_b.append(bo)
        if i > 0:  # P0 of segment i = joint i, in P_safe_in (skip exact duplicates)
            cp = seg[i - 1]
            if not (cp == c and np.array_equal(corridor.b_out[cp], bi)):
                blocks_H.append(H)
                blocks_var.append(np.full(len(H), iJ(i)))
                blocks_b.append(bi)
    Hs = np.concatenate(blocks_H)
    vs = np.concatenate(blocks_var)
    m = len(Hs)
    r_idx = np.repeat(np.arange(m), 2)
    c_idx = np.stack([vs, vs + 1], axis=1).reshape(-1)
    C = sp.csc_matrix((Hs.reshape(-1), (r_idx, c_idx)), shape=(m, n))
    u_in = np.concatenate(blocks_b)
    l_in = np.full(m, -np.inf)
    extra_C, extra_l, extra_u = [], [], []
    for flag, col in ((hs, i_hs), (hg, i_hg)):
        if flag:
            extra_C.append(([col], [1.0]))
            extra_l.append(heading_min)
            extra_u.append(np.inf)

    if curvature is not None:
        D = np.asarray(curvature["dir"], dtype=float)
        ell0 = np.asarray(curvature["ell0"], dtype=float)
        kap = float(curvature["kappa"])
        sides = int(curvature.get("sides", 8))
        ang = 2 * np.pi * np.arange(sides) / sides
        M = np.column_stack([np.cos(ang), np.sin(ang)])  # normals of the inscribed polygon
        shrink = np.cos(np.pi / sides)

        def point(j: int):
            """Joint j as (columns, signs, constant)."""
            if j == 0:
                return [], np.asarray(start, float)
            if j == S:
                return [], np.asarray(goal, float)
            return [iJ(j)], np.zeros(2)

        def expr(i: int, wa: float, wq: float, wb: float):
            """Linear 2-vector wa J_i + wq Q_i + wb J_{i+1}: [(col, weight)], constant."""
            terms, const = [(iQ(i), wq)], np.zeros(2)
            for j, w in ((i, wa), (i + 1, wb)):
                cols_, c0 = point(j)
                terms += [(c, w) for c in cols_]
                const = const + w * c0
            return terms, const

        def lin_row(terms, const, v: np.ndarray, extra: list[tuple[int, float]]):
            cols_, vals_ = [], []
            for c, w in terms:
                cols_ += [c, c + 1]
                vals_ += [w * v[0], w * v[1]]
            for c, w in extra:
                cols_.append(c)
                vals_.append(w)
            return (cols_, vals_), float(v @ const)

        for i in range(S):
            d = D[i]
            for wa, wq, wb in ((-1.0, 1.0, 0.0), (0.0, -1.0, 1.0)):  # a_i, b_i
                t_, c_ = expr(i, wa, wq, wb)
                Crow, k0 = lin_row(t_, c_, d, [(i_ell + i, -1.0)])  # d.leg - l >= 0
                extra_C.append(Crow)
                extra_l.append(-k0)
                extra_u.append(np.inf)
            t_, c_ = expr(i, 1.0, -2.0, 1.0)  # b_i - a_i
            lin = 2.0 * kap * shrink
            for m_ in M:  # m.(b - a) - lin (2 l0 l - l0^2) - slack <= 0
                Crow, k0 = lin_row(t_, c_, m_, [(i_ell + i, -lin * 2.0 * ell0[i]), (i_sl + i, -1.0)])
                extra_C.append(Crow)
                extra_l.append(-np.inf)
                extra_u.append(-lin * ell0[i] ** 2 - k0)
        for k in range(n_cv):
            extra_C.append(([i_sl + k], [1.0]))
            extra_l.append(0.0)
            extra_u.append(np.inf)
    A = sp.csc_matrix((ev, (er, ec)), shape=(row, n))
    if extra_C:  # rows given as (columns, values): one sparse matrix for all of them
        xr = np.concatenate([np.full(len(c_), k) for k, (c_, _) in enumerate(extra_C)])
        xc = np.concatenate([np.asarray(c_, dtype=int) for c_, _ in extra_C])
        xv = np.concatenate([np.asarray(v_, dtype=float) for _, v_ in extra_C])
        X = sp.csc_matrix((xv, (xr, xc)), shape=(len(extra_C), n))
        C = sp.vstack([C, X]).tocsc()
        l_in = np.concatenate([l_in, extra_l])
        u_in = np.concatenate([u_in, extra_u])
    qp = QProblem(P=P, q=q, A=A, b=np.asarray(eb, dtype=float), C=C, l=l_in, u=u_in,
                  build_time=time.perf_counter() - t0)
    return PWBProblem(qp=qp, seg=seg, start=np.asarray(start, float), goal=np.asarray(goal, float),
                      n_joint=nJ, heading=(hs, hg), n_slack=n_cv)


def solve_pwb(prob: PWBProblem, x0: np.ndarray | None = None, **kw) -> tuple[QSolution, BezierCurve | None]:
    """Solve an assembled PWB problem; returns the solution and the curve (None unless found)."""
    sol = solve_qp(prob.qp, x0=x0, **kw)
    if not sol.found:
        return sol, None
    return sol, BezierCurve(prob.control_points(sol.x))
