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
``sum ||P1 - P0||^2 + ||P2 - P1||^2 + lam ||P2 - P0||^2``. Everything is assembled from
arrays (no Python loop per segment or row; the blocks are in :mod:`.assembly`):
``p = T x + t0`` gives all control points.

Optional, for the curvature-limited variant (:mod:`.curvature`): per segment a direction
``d`` and a length variable ``l`` with ``d . a >= l``, ``d . b >= l`` (legs ``a = P1 - P0``,
``b = P2 - P1``) and ``|b - a| <= 2 kappa (2 l0 l - l0^2)`` (a second-order cone for Clarabel,
or an inscribed polygon of the norm ball as linear rows), softened by penalised slacks. Since
the hodograph ``2((1 - t) a + t b)`` then has length at least ``2 l`` and the second
derivative is ``2 (b - a)``, the curvature is at most ``|b - a| / (2 l^2) <= kappa``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..curves import BezierCurve
from .assembly import (
    PointMaps,
    Triplets,
    guess_middle_points,
    guess_vector,
    no_rows,
    objective_block,
    point_rows,
)
from .corridor import Corridor
from .qp import QProblem, QSolution, solve_qp

__all__ = ["PWBProblem", "build_pwb", "solve_pwb", "segment_cells", "paper_counts"]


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
    guess : numpy.ndarray, optional
        A point near the optimum: the control points spread along the corridor's guide (or
        the given control points); :func:`solve_pwb` starts from it.
    working : numpy.ndarray, optional
        Rows to start the screened solve with (see :func:`~hybridplan.smoothing.qp.solve_qp`):
        the safe-region rows within ``screen`` metres of ``guess`` and every other row.
    """

    qp: QProblem
    seg: np.ndarray
    T: np.ndarray | sp.csr_matrix
    t0: np.ndarray
    n_slack: int = 0
    heading: tuple[bool, bool] = (False, False)
    guess: np.ndarray | None = None
    working: np.ndarray | None = None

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


#: Up to this many variables a plain QP is assembled as dense NumPy arrays (ProxSuite dense
#: takes them as they are); beyond it, and for the curvature variant (solved by Clarabel), as
#: sparse CSC matrices, whose memory stays linear.
DENSE_BUILD_MAX_VARIABLES = 200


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
    dense: bool | None = None,
    screen: float | None = 0.5,
    guess_points: np.ndarray | None = None,
) -> PWBProblem:
    """Assemble the PWB QP for ``corridor`` (vectorised: no Python loop per segment or row).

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
        lengths [m], "kappa": bound [1/m], "penalty": slack weight, "sides": None}`` (see the
        module doc). Without ``sides`` the norm bound is a second-order cone per segment
        (``QProblem.K``, Clarabel only); with ``sides`` an inscribed polygon of linear rows.
    heading_min : float
        Lower bound [m] on the length of a heading leg (0: the paper's ``>= 0``; a positive
        bound keeps the first/last segment from collapsing into a cusp at the pose).
    dense : bool, optional
        Dense NumPy matrices (default up to :data:`DENSE_BUILD_MAX_VARIABLES` variables) or
        sparse CSC ones.
    screen : float, optional
        Distance [m] from the guess within which a safe-region row of a middle point starts
        in the working set (twice that for a joint's rows; None: no working set, every row
        from the start). The optimum does not depend on it.
    guess_points : numpy.ndarray, optional
        ``(S, 3, 2)`` control points to guess from (e.g. the last iterate of a sequence of
        QPs) instead of the corridor's guide.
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
    if dense is None:  # dense for ProxSuite's dense backend (plain problems); Clarabel: sparse
        dense = curvature is None and n <= DENSE_BUILD_MAX_VARIABLES
    out_dense = dense
    # small problems are computed with dense arrays whatever their output: scipy.sparse's
    # per-call overhead made the sparse assembly of a curvature program 1.9 ms against 1.0 ms
    dense = n <= 2 * DENSE_BUILD_MAX_VARIABLES
    maps = PointMaps(S, start, goal, hs, hg, start_yaw, goal_yaw)
    i_ell = n_free + int(hs) + int(hg)
    i_sl = i_ell + n_cv

    # objective: sum_i sum_d p_id' (W + lam WL) p_id, i.e. 1/2 x'Px + q'x with P = 2 T'WT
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
    n_aux = int(hs) + int(hg) + 2 * n_cv
    if n_aux:  # tiny regularisation keeps heading lengths, leg bounds and slacks determined
        idx = np.arange(n - n_aux, n)
        if dense:
            P0[idx, idx] += 1e-9
        else:
            Pt.add(idx, idx, 1e-9)
    if n_cv:
        q[i_sl:] = float(curvature.get("penalty", 1e4))

    # safe-polytope rows: P1 = Q_i of every segment (b_in and b_out); a joint between two
    # cells gets the rows of both (b_out of the first as P2, b_in of the second as P0). A joint
    # inside one cell is the midpoint of two Q's already in that (convex) cell: no rows.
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
    Ct = Triplets()
    # each row is h . point: two coordinates of two terms each
    rs, hr = blk_seg[nb], Hcat[ridx]
    Ct.add(
        np.repeat(np.arange(m_reg), 4),
        maps.col[rs, kind].reshape(-1),
        (hr[:, :, None] * maps.val[rs, kind]).reshape(-1),
    )
    shift = np.einsum("rd,rd->r", hr, maps.const[rs, kind])
    lo = [np.full(m_reg, -np.inf)]
    hi = [bsrc - shift]
    row = m_reg

    def direct(cols, lower: float, upper: float):  # rows on single variables
        nonlocal row
        cols = np.asarray(cols, dtype=int)
        Ct.add(row + np.arange(len(cols)), cols, np.ones(len(cols)))
        lo.append(np.full(len(cols), lower, dtype=float))
        hi.append(np.full(len(cols), upper, dtype=float))
        row += len(cols)

    if hs or hg:
        direct([maps.i_sa] * hs + [maps.i_sb] * hg, heading_min, np.inf)

    cone_K = cone_k = None
    if curvature is not None:
        D = np.asarray(curvature["dir"], dtype=float)
        ell0 = np.asarray(curvature["ell0"], dtype=float)
        kap = float(curvature["kappa"])
        sides = curvature.get("sides")
        iS = np.arange(S)
        for k in (0, 1):  # d . leg - l >= 0 with legs a = P1 - P0 (k = 0), b = P2 - P1
            Ak = np.zeros((S, 3, 2))
            Ak[:, k], Ak[:, k + 1] = -D, D
            sh = point_rows(maps, row, iS, Ak, Ct)
            Ct.add(row + iS, i_ell + iS, -1.0)
            lo.append(-sh)
            hi.append(np.full(S, np.inf))
            row += S
        bma = np.array([1.0, -2.0, 1.0])  # b - a = P0 - 2 P1 + P2
        if sides:  # |b - a| through an inscribed polygon: M_s . (b - a) <= R cos(pi / sides)
            ang = 2 * np.pi * np.arange(sides) / sides
            M = np.column_stack([np.cos(ang), np.sin(ang)])
            lin = 2.0 * kap * np.cos(np.pi / sides)
            Am = np.einsum("k,sd->skd", bma, M)
            Am = np.broadcast_to(Am[None], (S, sides, 3, 2)).reshape(S * sides, 3, 2)
            segs = np.repeat(iS, sides)
            sh = point_rows(maps, row, segs, Am, Ct)
            rr = row + np.arange(S * sides)
            Ct.add(rr, i_ell + segs, -2.0 * lin * ell0[segs])
            Ct.add(rr, i_sl + segs, -1.0)
            lo.append(np.full(S * sides, -np.inf))
            hi.append(-lin * ell0[segs] ** 2 - sh)
            row += S * sides
        else:  # the exact cone: |b - a| <= 2 kappa (2 l0 l - l0^2) + slack
            Av = np.zeros((2 * S, 3, 2))
            Av[0::2, :, 0] = Av[1::2, :, 1] = bma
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
        direct(i_sl + iS, 0.0, np.inf)  # slack >= 0

    P = P0 + Pt.matrix((n, n), dense)
    C = Ct.matrix((row, n), dense)
    guess = working = None
    if screen is not None or guess_points is not None:
        if guess_points is None:
            Qg = guess_middle_points(corridor, seg, start, goal)
        else:
            Qg = guess_points[:, 1]
        guess = guess_vector(maps, Qg, n, start, goal, hs, hg, start_yaw, goal_yaw, heading_min)
        if n_cv:
            guess[i_ell:i_sl] = curvature["ell0"]
        if screen is not None:
            slack = hi[0] - C[:m_reg] @ guess
            # joints sit where the route bends, and the optimum cuts those corners most: their
            # rows start in the set from twice as far (measured on the bundled worlds: one
            # round instead of two on three of them, 8 % less time in all)
            near = slack < np.where(kind == 1, screen, 2.0 * screen)
            working = np.concatenate([np.flatnonzero(near), np.arange(m_reg, row)])
    if dense and not out_dense:
        P, C = sp.csc_matrix(P), sp.csc_matrix(C)
    qp = QProblem(
        P=P,
        q=q,
        A=no_rows(n),
        b=np.zeros(0),
        C=C,
        l=np.concatenate(lo),
        u=np.concatenate(hi),
        K=cone_K,
        k=cone_k,
        build_time=time.perf_counter() - t_start,
    )
    return PWBProblem(
        qp=qp,
        seg=seg,
        T=T,
        t0=maps.const.reshape(-1),
        n_slack=n_cv,
        heading=(hs, hg),
        guess=guess,
        working=working,
    )


def solve_pwb(
    prob: PWBProblem, x0: np.ndarray | None = None, **kw
) -> tuple[QSolution, BezierCurve | None]:
    """Solve an assembled PWB problem; returns the solution and the curve (None unless found).

    Unless ``x0`` or ``working`` are given, the solve starts from the problem's guess and
    working set."""
    kw.setdefault("working", prob.working)
    sol = solve_qp(prob.qp, x0=prob.guess if x0 is None else x0, **kw)
    if not sol.found:
        return sol, None
    return sol, BezierCurve(prob.control_points(sol.x))
