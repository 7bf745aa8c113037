"""Curvature-continuous PWB paths: cubic Bezier segments joined C2, as one QP.

A chain of ``S`` degree-n Bezier segments with C0, C1 and C2 joints (equal parameter speed
on both sides: the joint conditions are linear equalities in the control points) is a
uniform B-spline of degree n, and with clamped ends it is *every* such chain: its ``S + n``
de Boor points ``D_0, ..., D_{S+n-1}`` are the variables, and each segment's Bezier control
points are fixed linear combinations of them (:func:`extraction`). So the joint equalities
hold by construction and the QP has no equality rows (C2 makes the curvature continuous
wherever the speed is not zero). The end points are ``D_0 = start`` and
``D_{S+n-1} = goal``; a start (goal) yaw makes ``D_1 = start + s_a u``
(``D_{S+n-2} = goal - s_b w``) with a heading length ``s >= heading_min``, the first (last)
leg of the curve.

Constraints: every control point of a segment lies in that segment's safe region (``b_in``
for ``P0``, ``b_in`` and ``b_out`` for the inner points, ``b_out`` for ``Pn``); by the convex
hull property the segment then lies in the region, so the margin holds for any degree. A
footprint's regions carry a cone of headings each: every leg of the segment is kept in it
(two rows per leg), hence the tangent too. A
joint inside one region is the midpoint of its neighbours ``P(n-1)^i`` and ``P1^{i+1}`` (C1),
already in that region: no rows.

Objective (the paper's, generalised): per segment ``(n / 2) sum_k ||P(k+1) - Pk||^2 +
lam ||Pn - P0||^2`` (the leg term scaled so that a straight segment weighs as a quadratic
one), plus ``smoothness`` times the squared jumps of the third derivative across the joints
(the jumps of the curvature's rate; the curvature itself is continuous).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..curves import BezierCurve
from .assembly import guess_middle_points, unit
from .corridor import Corridor
from .pwb import segment_cells
from .qp import QProblem, QSolution, solve_qp

__all__ = ["CubicProblem", "extraction", "build_cubic", "solve_cubic", "DEGREE"]

#: Degree of the curvature-continuous segments.
DEGREE = 3


@functools.lru_cache(maxsize=64)
def extraction(S: int, n: int = DEGREE) -> np.ndarray:
    """``(S, n + 1, S + n)``: the Bezier control points of each segment of the clamped
    uniform B-spline of degree ``n`` with ``S`` segments (knots ``0, ..., S``) as weights of
    its de Boor points (cached; read-only).

    Each B-spline basis function is a degree-n polynomial on a segment: its values at
    ``n + 1`` points of the segment, mapped by the inverse Bernstein collocation matrix, are
    its Bernstein coefficients there."""
    from scipy.interpolate import BSpline

    knots = np.concatenate([np.zeros(n), np.arange(S + 1.0), np.full(n, float(S))])
    u = np.linspace(0.0, 1.0, n + 1)
    Bc = np.array([[math.comb(n, k) * x**k * (1 - x) ** (n - k) for k in range(n + 1)] for x in u])
    t = (np.arange(S)[:, None] + u[None, :]).reshape(-1)
    t = np.minimum(t, S - 1e-300)  # the last point from the inside (the basis is continuous)
    V = BSpline.design_matrix(t, knots, n).toarray().reshape(S, n + 1, S + n)
    E = np.einsum("kj,sjd->skd", np.linalg.inv(Bc), V)
    E[np.abs(E) < 1e-13] = 0.0
    E.flags.writeable = False
    return E


@dataclass(frozen=True, eq=False)
class CubicProblem:
    """The assembled degree-n QP with its variable layout.

    Attributes
    ----------
    qp : QProblem
    seg : numpy.ndarray
        ``(S,)`` corridor position of each segment.
    T, t0 : numpy.ndarray
        All control points as ``p = T x + t0`` (``p`` is ``(S, n + 1, 2)`` flattened).
    n_slack : int
        Number of trailing slack variables (curvature variant).
    guess : numpy.ndarray
        A point near the optimum (de Boor points along the corridor's guide, or a given
        curve's); the solve starts from it.
    working : numpy.ndarray or None
        Rows to start the screened solve with.
    degree : int
    """

    qp: QProblem
    seg: np.ndarray
    T: np.ndarray
    t0: np.ndarray
    n_slack: int
    guess: np.ndarray
    working: np.ndarray | None
    degree: int = DEGREE

    @property
    def n_segments(self) -> int:
        """Number of Bezier segments S."""
        return len(self.seg)

    def control_points(self, x: np.ndarray) -> np.ndarray:
        """``(S, n + 1, 2)`` control points from a solution vector ``x``."""
        return (self.T @ x + self.t0).reshape(len(self.seg), self.degree + 1, 2)


def _deboor_maps(S: int, n: int, start, goal, start_yaw, goal_yaw):
    """De Boor points as ``D = G x + g`` (``(S + n, 2, n_x)``, ``(S + n, 2)``), the number of
    point variables and the heading lengths' columns (or None)."""
    N = S + n
    free = np.ones(N, dtype=bool)
    free[[0, N - 1]] = False
    hs, hg = start_yaw is not None, goal_yaw is not None
    free[1] &= not hs
    free[N - 2] &= not hg
    n_pts = 2 * int(free.sum())
    n_x = n_pts + int(hs) + int(hg)
    G = np.zeros((N, 2, n_x))
    g = np.zeros((N, 2))
    idx = np.flatnonzero(free)
    G[idx, 0, 2 * np.arange(len(idx))] = 1.0
    G[idx, 1, 2 * np.arange(len(idx)) + 1] = 1.0
    g[0], g[N - 1] = start, goal
    i_sa = i_sb = None
    if hs:
        i_sa = n_pts
        G[1, :, i_sa] = unit(start_yaw)
        g[1] = start
    if hg:
        i_sb = n_pts + int(hs)
        G[N - 2, :, i_sb] = -unit(goal_yaw)
        g[N - 2] = goal
    return G, g, idx, i_sa, i_sb


def _objective(T, t0, S: int, n: int, lam: float, smoothness: float):
    """``P``, ``q`` of the objective (see the module doc) over ``p = T x + t0``."""
    m = n + 1
    L = np.diff(np.eye(m), axis=0)  # legs
    W = 0.5 * n * L.T @ L
    W[0, 0] += lam
    W[-1, -1] += lam
    W[0, -1] -= lam
    W[-1, 0] -= lam
    Tp = T.reshape(S, m, 2, -1)
    t0p = t0.reshape(S, m, 2)
    WT = np.einsum("jk,skdx->sjdx", W, Tp)
    P = 2.0 * np.einsum("sjdx,sjdy->xy", Tp, WT)
    q = 2.0 * np.einsum("sjdx,sjd->x", WT, t0p)
    if smoothness and S > 1:
        # third derivative of each segment: n!/(n-3)! times the third difference
        D3 = math.perm(n, 3) * np.diff(np.eye(m), n=3, axis=0)[0] if n >= 3 else np.zeros(m)
        d3x = np.einsum("k,skdx->sdx", D3, Tp)
        d3c = np.einsum("k,skd->sd", D3, t0p)
        J, j = d3x[1:] - d3x[:-1], d3c[1:] - d3c[:-1]  # (S - 1, 2, n_x), (S - 1, 2)
        # scaled by 1/n^2 so that the weight means for a third derivative what it means for
        # the quadratic chain's second (one segment of parameter length 1 either way)
        w = float(smoothness) / n**2
        P += 2.0 * w * np.einsum("jdx,jdy->xy", J, J)
        q += 2.0 * w * np.einsum("jdx,jd->x", J, j)
    return P, q


def _region_rows(corridor: Corridor, seg: np.ndarray, Tp, t0p):
    """Rows ``h . point <= b`` of every control point that needs them (see the module doc):
    ``(C, u, kind)`` with ``kind`` 1 for an inner point, 0/2 for a joint between regions."""
    S, m = Tp.shape[:2]
    blocks = []  # (segment, point, bound array)
    for i in range(S):
        c = seg[i]
        bmin = np.minimum(corridor.b_in[c], corridor.b_out[c])
        for k in range(1, m - 1):
            blocks.append((i, k, c, bmin, 1))
        if i + 1 < S and seg[i + 1] != c:  # a joint between two regions: both regions' rows
            blocks.append((i, m - 1, c, corridor.b_out[c], 2))
            blocks.append((i + 1, 0, seg[i + 1], corridor.b_in[seg[i + 1]], 0))
    H = np.concatenate([corridor.H[c] for _, _, c, _, _ in blocks])
    b = np.concatenate([bb for *_, bb, _ in blocks])
    bi = np.concatenate([np.full(len(corridor.H[c]), i) for i, _, c, _, _ in blocks])
    bk = np.concatenate([np.full(len(corridor.H[c]), k) for _, k, c, _, _ in blocks])
    kind = np.concatenate([np.full(len(corridor.H[c]), kd) for _, _, c, _, kd in blocks])
    C = np.einsum("rd,rdx->rx", H, Tp[bi, bk])
    u = b - np.einsum("rd,rd->r", H, t0p[bi, bk])
    return C, u, kind


def _cone_rows(corridor: Corridor, seg: np.ndarray, Tp, t0p):
    """``m . leg >= 0`` for the two edge normals ``m`` of the heading cone of each segment's
    region (a footprint's corridor, :func:`~hybridplan.smoothing.body.cone_normals`) and every
    leg of the segment: the tangent, a non-negative combination of the legs, then stays in the
    cone. ``(C, lo)`` over the point variables, or None without cones."""
    from .body import cone_normals

    cones = corridor.cones
    iS = [i for i in range(len(seg)) if cones is not None and cones[seg[i]] is not None]
    if not iS:
        return None
    M = np.array([cone_normals(*cones[seg[i]]) for i in iS])  # (s, 2 normals, 2)
    legs_x = Tp[iS, 1:] - Tp[iS, :-1]  # (s, n, 2, n_x)
    legs_c = t0p[iS, 1:] - t0p[iS, :-1]
    C = np.einsum("sjd,skdx->sjkx", M, legs_x).reshape(-1, Tp.shape[-1])
    lo = -np.einsum("sjd,skd->sjk", M, legs_c).reshape(-1)
    return C, lo


def _curvature_rows(Tp, t0p, n_x: int, curvature: dict, S: int, n: int):
    """Leg rows ``d . leg - l >= 0`` and the cones ``|second difference| <= ...`` of the
    curvature restriction (:mod:`.cubic_curvature`): ``(C, lo, K, k)`` over the extended
    variables ``(x, l, slack)``."""
    D = np.asarray(curvature["dir"], dtype=float)
    ell0 = np.asarray(curvature["ell0"], dtype=float)
    kap = float(curvature["kappa"])
    nv = n_x + 2 * S
    legs_x = Tp[:, 1:] - Tp[:, :-1]  # (S, n, 2, n_x)
    legs_c = t0p[:, 1:] - t0p[:, :-1]
    C = np.zeros((S * n, nv))
    C[:, :n_x] = np.einsum("sd,skdx->skx", D, legs_x).reshape(S * n, n_x)
    C[np.arange(S * n), n_x + np.repeat(np.arange(S), n)] = -1.0
    lo = -np.einsum("sd,skd->sk", D, legs_c).reshape(-1)
    # cones: |Delta^2 P_j| <= coef (2 l0 l - l0^2) + slack, j = 0 .. n - 2
    coef = kap * n / (n - 1)  # |second differences| <= n / (n - 1) kappa l^2 suffices
    dd_x = Tp[:, 2:] - 2 * Tp[:, 1:-1] + Tp[:, :-2]  # (S, n - 1, 2, n_x)
    dd_c = t0p[:, 2:] - 2 * t0p[:, 1:-1] + t0p[:, :-2]
    nc = S * (n - 1)
    K = np.zeros((3 * nc, nv))
    k = np.zeros(3 * nc)
    si = np.repeat(np.arange(S), n - 1)
    r = 3 * np.arange(nc)
    K[r, n_x + si] = 2.0 * coef * ell0[si]
    K[r, n_x + S + si] = 1.0
    k[r] = -coef * ell0[si] ** 2
    K[r + 1, :n_x] = dd_x[..., 0, :].reshape(nc, n_x)
    K[r + 2, :n_x] = dd_x[..., 1, :].reshape(nc, n_x)
    k[r + 1] = dd_c[..., 0].reshape(-1)
    k[r + 2] = dd_c[..., 1].reshape(-1)
    return C, lo, K, k


def build_cubic(
    corridor: Corridor,
    start: np.ndarray,
    goal: np.ndarray,
    lam: float,
    per_cell: int | np.ndarray = 1,
    start_yaw: float | None = None,
    goal_yaw: float | None = None,
    heading_min: float = 0.0,
    smoothness: float = 0.0,
    curvature: dict | None = None,
    guess_points: np.ndarray | None = None,
    screen: float | None = 0.5,
    degree: int = DEGREE,
) -> CubicProblem:
    """Assemble the degree-n C^(n-1) PWB QP for ``corridor`` (see the module doc).

    Parameters
    ----------
    corridor, start, goal, lam, per_cell, start_yaw, goal_yaw, heading_min, smoothness
        As for :func:`~hybridplan.smoothing.pwb.build_pwb` (``smoothness`` weighs the jumps of
        the third derivative).
    curvature : dict, optional
        ``{"dir": (S, 2), "ell0": (S,), "kappa": [1/m], "penalty": slack weight}``: the
        curvature restriction of :mod:`.cubic_curvature` (second-order cones; Clarabel).
    guess_points : numpy.ndarray, optional
        ``(S, n + 1, 2)`` control points to start from (the last iterate).
    screen : float, optional
        Distance [m] within which a row starts in the working set (None: every row).
    degree : int
        Degree n of the segments (3: cubic; the joints are C^(n-1)).
    """
    t_start = time.perf_counter()
    n = int(degree)
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    seg = segment_cells(corridor, per_cell)
    S = len(seg)
    G, g, free_idx, i_sa, i_sb = _deboor_maps(S, n, start, goal, start_yaw, goal_yaw)
    n_x = G.shape[2]
    E = extraction(S, n)
    Tp = np.einsum("skj,jdx->skdx", E, G)  # (S, n + 1, 2, n_x)
    t0p = np.einsum("skj,jd->skd", E, g)
    n_cv = S if curvature is not None else 0
    nv = n_x + 2 * n_cv
    T = np.zeros((S * (n + 1) * 2, nv))
    T[:, :n_x] = Tp.reshape(-1, n_x)
    t0 = t0p.reshape(-1)
    P, q = _objective(T[:, :n_x], t0, S, n, lam, smoothness)
    Pf = np.zeros((nv, nv))
    Pf[:n_x, :n_x] = P
    qf = np.zeros(nv)
    qf[:n_x] = q
    aux = [i for i in (i_sa, i_sb) if i is not None] + list(range(n_x, nv))
    Pf[aux, aux] += 1e-9  # keeps the heading lengths and leg bounds determined
    Cr, ur, kind = _region_rows(corridor, seg, Tp, t0p)
    C_blocks = [np.pad(Cr, ((0, 0), (0, nv - n_x)))]
    lo_b, hi_b = [np.full(len(ur), -np.inf)], [ur]
    cone = _cone_rows(corridor, seg, Tp, t0p)
    if cone is not None:  # after the region rows: the screened working set counts on that
        C_blocks.append(np.pad(cone[0], ((0, 0), (0, nv - n_x))))
        lo_b.append(cone[1])
        hi_b.append(np.full(len(cone[1]), np.inf))
    heads = [i for i in (i_sa, i_sb) if i is not None]
    if heads:
        Ch = np.zeros((len(heads), nv))
        Ch[np.arange(len(heads)), heads] = 1.0
        C_blocks.append(Ch)
        lo_b.append(np.full(len(heads), float(heading_min)))
        hi_b.append(np.full(len(heads), np.inf))
    K = k = None
    if curvature is not None:
        Cc, lc, K, k = _curvature_rows(Tp, t0p, n_x, curvature, S, n)
        qf[n_x + S :] = float(curvature.get("penalty", 1e4))
        Cs = np.zeros((S, nv))
        Cs[np.arange(S), n_x + S + np.arange(S)] = 1.0
        C_blocks += [Cc, Cs]
        lo_b += [lc, np.zeros(S)]
        hi_b += [np.full(len(lc), np.inf), np.full(S, np.inf)]
    C = np.vstack(C_blocks)
    lo, hi = np.concatenate(lo_b), np.concatenate(hi_b)
    guess = _guess(corridor, seg, S, n, G, g, free_idx, (i_sa, i_sb), start, goal, heading_min,
                   guess_points, nv)  # fmt: skip
    if curvature is not None:
        guess[n_x : n_x + S] = curvature["ell0"]
    working = None
    if screen is not None:
        slack = ur - Cr @ guess[:n_x]
        near = slack < np.where(kind == 1, screen, 2.0 * screen)
        working = np.concatenate([np.flatnonzero(near), np.arange(len(ur), len(lo))])
    import scipy.sparse as sp

    qp = QProblem(
        P=Pf if curvature is None else sp.csc_matrix(Pf),
        q=qf,
        A=sp.csc_matrix((0, nv)),
        b=np.zeros(0),
        C=C if curvature is None else sp.csc_matrix(C),
        l=lo,
        u=hi,
        K=None if K is None else sp.csr_matrix(K),
        k=k,
        build_time=time.perf_counter() - t_start,
    )
    return CubicProblem(qp, seg, T, t0, n_cv, guess, working, n)


def _guess(corridor, seg, S, n, G, g, free_idx, heads, start, goal, hmin, guess_points, nv):
    """The vector ``x`` of a first guess: the de Boor points at their Greville abscissae along
    the corridor's guide (or fitted to ``guess_points`` by least squares)."""
    N = S + n
    x = np.zeros(nv)
    if guess_points is not None:
        E = extraction(S, n).reshape(S * (n + 1), N)
        D = np.linalg.lstsq(E, np.asarray(guess_points).reshape(S * (n + 1), 2), rcond=None)[0]
    else:
        # de Boor point j sits near parameter (knots j+1 .. j+n averaged): place it there
        knots = np.concatenate([np.zeros(n), np.arange(S + 1.0), np.full(n, float(S))])
        xi = np.array([knots[j + 1 : j + n + 1].mean() for j in range(N)])
        Qg = guess_middle_points(corridor, seg, start, goal)  # one point per segment, t = 1/2
        par = np.arange(S) + 0.5
        D = np.column_stack([np.interp(xi, par, Qg[:, d]) for d in (0, 1)])
    x[2 * np.arange(len(free_idx))] = D[free_idx, 0]
    x[2 * np.arange(len(free_idx)) + 1] = D[free_idx, 1]
    i_sa, i_sb = heads
    if i_sa is not None:
        x[i_sa] = max(hmin, float((D[1] - start) @ G[1, :, i_sa]))
    if i_sb is not None:
        x[i_sb] = max(hmin, float(-(D[N - 2] - goal) @ G[N - 2, :, i_sb]))
    return x


def solve_cubic(prob: CubicProblem, **kw) -> tuple[QSolution, BezierCurve | None]:
    """Solve an assembled degree-n problem from its guess and working set; returns the
    solution and the curve (None unless found)."""
    kw.setdefault("working", prob.working)
    sol = solve_qp(prob.qp, x0=prob.guess, **kw)
    if not sol.found:
        return sol, None
    return sol, BezierCurve(prob.control_points(sol.x))


def curvature_bound_ok(curve: BezierCurve, kappa: float, tol: float = 1e-9) -> bool:
    """The rigorous peak-curvature bound of ``curve`` (:attr:`BezierCurve.curvature_bound`,
    the one the pipeline's check uses) within ``kappa`` [1/m]."""
    return bool(curve.curvature_bound <= kappa * (1 + tol))
