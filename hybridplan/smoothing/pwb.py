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
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ..curves import BezierCurve
from .assembly import (
    PointMaps,
    Rows,
    add_smoothness,
    curvature_cones,
    guess_middle_points,
    guess_vector,
    heading_cone_rows,
    leg_rows,
    no_rows,
    objective_terms,
    polygon_rows,
    region_rows,
)
from .corridor import Corridor
from .qp import QProblem, QSolution, solve_qp

__all__ = ["Assembly", "PWBProblem", "build_pwb", "solve_pwb", "segment_cells", "paper_counts"]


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


class _Layout(NamedTuple):
    """Variables of a PWB problem: ``x = (free middle points, heading lengths, curvature
    lengths l from i_ell, slacks from i_sl)``."""

    seg: np.ndarray  # (S,) corridor position of each segment
    n: int  # variables
    n_cv: int  # curvature lengths (= slacks): S or 0
    i_ell: int
    i_sl: int
    dense: bool  # compute with dense arrays
    out_dense: bool  # return dense matrices


def _layout(corridor, per_cell, hs: bool, hg: bool, curved: bool, dense: bool | None):
    """The variable layout and the dense / sparse choices (see :func:`build_pwb`)."""
    seg = segment_cells(corridor, per_cell)
    if len(seg) == 1 and hs and hg:  # one segment cannot follow two headings: split it
        seg = np.repeat(seg, 2)
    S = len(seg)
    n_free = 2 * (S - int(hs) - int(hg))
    n_cv = S if curved else 0
    n = n_free + int(hs) + int(hg) + 2 * n_cv
    if dense is None:  # dense for ProxSuite's dense backend (plain problems); Clarabel: sparse
        dense = not curved and n <= DENSE_BUILD_MAX_VARIABLES
    # small problems are computed with dense arrays whatever their output: scipy.sparse's
    # per-call overhead made the sparse assembly of a curvature program 1.9 ms against 1.0 ms
    i_ell = n_free + int(hs) + int(hg)
    return _Layout(seg, n, n_cv, i_ell, i_ell + n_cv, n <= 2 * DENSE_BUILD_MAX_VARIABLES, dense)


def _curvature_rows(maps: PointMaps, curvature: dict, lay: _Layout, rows: Rows):
    """The rows of the curvature restriction (legs, the polygon's rows if ``sides``, slacks
    ``>= 0``); returns the cones ``(K, k)`` of the exact norm bound or ``(None, None)``."""
    ell0 = np.asarray(curvature["ell0"], dtype=float)
    kap = float(curvature["kappa"])
    sides = curvature.get("sides")
    cones = (None, None)
    leg_rows(maps, np.asarray(curvature["dir"], dtype=float), lay.i_ell, rows)
    if sides:
        polygon_rows(maps, ell0, kap, sides, lay.i_ell, lay.i_sl, rows)
    else:
        cones = curvature_cones(maps, ell0, kap, lay.n, lay.i_ell, lay.i_sl)
    rows.direct(lay.i_sl + np.arange(len(lay.seg)), 0.0, np.inf)  # slack >= 0
    return cones


def _guess_and_working(corridor, maps, lay, ends, headings, curvature, guess_points):
    """The guess (the corridor's guide or ``guess_points``, with the curvature variant's
    lengths ``ell0``) as a vector; ``ends`` is ``(start, goal)``, ``headings``
    ``(hs, hg, start_yaw, goal_yaw, heading_min)``."""
    start, goal = ends
    hs, hg, start_yaw, goal_yaw, heading_min = headings
    if guess_points is None:
        Qg = guess_middle_points(corridor, lay.seg, start, goal)
    else:
        Qg = guess_points[:, 1]
    guess = guess_vector(maps, Qg, lay.n, start, goal, hs, hg, start_yaw, goal_yaw, heading_min)
    if lay.n_cv:
        guess[lay.i_ell : lay.i_sl] = curvature["ell0"]
    return guess


def _working_set(rows: Rows, C, guess: np.ndarray, kind: np.ndarray, screen: float):
    """Rows to start the screened solve with: the safe-region rows (``len(kind)`` first rows)
    within ``screen`` of ``guess`` (twice that for a joint's rows) and every other row."""
    m_reg = len(kind)
    slack = rows.hi[0] - C[:m_reg] @ guess
    # joints sit where the route bends, and the optimum cuts those corners most: their
    # rows start in the set from twice as far (measured on the bundled worlds: one
    # round instead of two on three of them, 8 % less time in all)
    near = slack < np.where(kind == 1, screen, 2.0 * screen)
    return np.concatenate([np.flatnonzero(near), np.arange(m_reg, rows.n)])


@dataclass(frozen=True)
class Assembly:
    """How :func:`build_pwb` assembles and screens the problem (the optimum does not depend
    on it).

    Attributes
    ----------
    dense : bool, optional
        Dense NumPy matrices (default up to :data:`DENSE_BUILD_MAX_VARIABLES` variables) or
        sparse CSC ones.
    screen : float, optional
        Distance [m] from the guess within which a safe-region row of a middle point starts
        in the working set (twice that for a joint's rows; None: no working set, every row
        from the start).
    guess_points : numpy.ndarray, optional
        ``(S, 3, 2)`` control points to guess from (e.g. the last iterate of a sequence of
        QPs) instead of the corridor's guide.
    objective : dict, optional
        Where the objective's matrices are kept between builds (a sequence of QPs on one
        corridor whose objective is the same, as the curvature restriction's): a build with
        the same layout, end points, headings and weights takes them from here instead of
        computing them again (the same arrays).
    """

    dense: bool | None = None
    screen: float | None = 0.5
    guess_points: np.ndarray | None = None
    objective: dict | None = None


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
    smoothness: float = 0.0,
    assembly: Assembly | None = None,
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
    smoothness : float
        Weight ``w`` [dimensionless] of ``w sum_joints ||B''_{i+1} - B''_i||^2`` added to the
        objective (:func:`~hybridplan.smoothing.assembly.add_smoothness`): the jumps of the
        second derivative across the joints, which make the curvature jump. 0: the paper's
        objective exactly (the same matrices, bit for bit).
    assembly : Assembly, optional
        Dense or sparse matrices, the working set's screen and guess (:class:`Assembly`;
        the optimum does not depend on it).
    """
    t_start = time.perf_counter()
    asm = Assembly() if assembly is None else assembly
    dense, screen, guess_points = asm.dense, asm.screen, asm.guess_points
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    hs, hg = start_yaw is not None, goal_yaw is not None
    lay = _layout(corridor, per_cell, hs, hg, curvature is not None, dense)
    seg, n, n_cv = lay.seg, lay.n, lay.n_cv
    S = len(seg)
    maps = PointMaps(S, start, goal, hs, hg, start_yaw, goal_yaw)
    key = (seg.tobytes(), start.tobytes(), goal.tobytes(), start_yaw, goal_yaw, n, n_cv)
    key += (float(lam), float(smoothness), lay.dense)
    kept = None if asm.objective is None else asm.objective.get(key)
    if kept is None:
        T, P0, q, Pt = objective_terms(maps, S, n, int(hs) + int(hg) + 2 * n_cv, lam, lay.dense)
        if smoothness:
            P0, q = add_smoothness(T, maps.const.reshape(-1), P0, q, float(smoothness), lay.dense)
        if asm.objective is not None:
            asm.objective[key] = (T, P0, q.copy(), Pt)
    else:
        T, P0, q, Pt = kept
        q = q.copy()  # its slack entries are set below
    if n_cv:
        q[lay.i_sl :] = float(curvature.get("penalty", 1e4))
    rows = Rows()
    kind = region_rows(corridor, seg, maps, rows)
    if corridor.cones is not None:  # a footprint's heading cones (after the region rows)
        heading_cone_rows(corridor, seg, maps, rows)
    if hs or hg:
        rows.direct([maps.i_sa] * hs + [maps.i_sb] * hg, heading_min, np.inf)
    cone_K, cone_k = (None, None)
    if curvature is not None:
        cone_K, cone_k = _curvature_rows(maps, curvature, lay, rows)
    P = P0 + Pt.matrix((n, n), lay.dense)
    C = rows.C.matrix((rows.n, n), lay.dense)
    guess = working = None
    if screen is not None or guess_points is not None:
        headings = (hs, hg, start_yaw, goal_yaw, heading_min)
        guess = _guess_and_working(
            corridor, maps, lay, (start, goal), headings, curvature, guess_points
        )
        if screen is not None:
            working = _working_set(rows, C, guess, kind, screen)
    if lay.dense and not lay.out_dense:
        P, C = sp.csc_matrix(P), sp.csc_matrix(C)
    qp = QProblem(
        P=P,
        q=q,
        A=no_rows(n),
        b=np.zeros(0),
        C=C,
        l=np.concatenate(rows.lo),
        u=np.concatenate(rows.hi),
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
