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

The blocks (objective, rows) are in :mod:`.cubic_rows`; a sequence of programs on one corridor
(the curvature restriction's) assembles the parts they share once (``kept``).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ..curves import BezierCurve, bezier_curvature_bound, bezier_points
from .assembly import guess_middle_points
from .corridor import Corridor
from .cubic_rows import cone_rows, curvature_rows, deboor_maps, objective_terms, region_rows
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


class _Core(NamedTuple):
    """What the builds of one corridor with the same counts, poses, weights and degree share,
    the plain problem's and the curvature restriction's alike: the control points' maps, the
    objective over the point variables, the region and cone rows."""

    seg: np.ndarray
    maps: tuple  # deboor_maps
    Tp: np.ndarray
    t0p: np.ndarray
    P: np.ndarray  # (n_x, n_x)
    q: np.ndarray
    region: tuple  # (C, u, kind) of :func:`region_rows`
    cone: tuple | None  # (C, lo) of :func:`cone_rows`


class _Fixed(NamedTuple):
    """What a build keeps between the iterations of the curvature restriction: every part
    that does not depend on its directions, lengths and guess."""

    seg: np.ndarray
    maps: tuple  # deboor_maps
    Tp: np.ndarray
    t0p: np.ndarray
    T: np.ndarray
    t0: np.ndarray
    P: np.ndarray | sp.csc_matrix  # the objective (sparse for the curvature variant)
    q: np.ndarray
    region: tuple  # (C, u, kind) of :func:`region_rows`
    C: np.ndarray | sp.csr_matrix  # the region, cone and heading rows over all variables
    lo: np.ndarray
    hi: np.ndarray


def _core(corridor, start, goal, lam, per_cell, yaws, smoothness, n) -> _Core:
    """The parts of :func:`build_cubic` that depend on neither the heading legs' least
    length nor the curvature restriction."""
    seg = segment_cells(corridor, per_cell)
    S = len(seg)
    maps = deboor_maps(S, n, start, goal, *yaws)
    G, g = maps[:2]
    n_x = G.shape[2]
    E = extraction(S, n)
    # (S, n + 1, 2, n_x): each entry one product (a column of G has one non-zero row)
    Tp = (E.reshape(S * (n + 1), -1) @ G.reshape(G.shape[0], -1)).reshape(S, n + 1, 2, n_x)
    t0p = np.einsum("skj,jd->skd", E, g)
    P, q = objective_terms(Tp.reshape(-1, n_x), t0p.reshape(-1), S, n, lam, smoothness)
    region = region_rows(corridor, seg, Tp, t0p)
    return _Core(seg, maps, Tp, t0p, P, q, region, cone_rows(corridor, seg, Tp, t0p))


def _fixed(core: _Core, heading_min: float, curved: bool) -> _Fixed:
    """The parts of :func:`build_cubic` that the curvature restriction's iterations share."""
    seg, maps, Tp, t0p = core.seg, core.maps, core.Tp, core.t0p
    S, n_x = len(seg), maps[0].shape[2]
    i_sa, i_sb = maps[3:]
    nv = n_x + 2 * S * curved
    T = np.zeros((Tp[..., 0].size, nv))
    T[:, :n_x] = Tp.reshape(-1, n_x)
    t0 = t0p.reshape(-1)
    Pf = np.zeros((nv, nv))
    Pf[:n_x, :n_x] = core.P
    qf = np.zeros(nv)
    qf[:n_x] = core.q
    aux = [i for i in (i_sa, i_sb) if i is not None] + list(range(n_x, nv))
    Pf[aux, aux] += 1e-9  # keeps the heading lengths and leg bounds determined
    Cr, ur, _ = core.region
    C_blocks = [Cr]  # over the point variables (and heading lengths): the first n_x columns
    lo_b, hi_b = [np.full(len(ur), -np.inf)], [ur]
    cone = core.cone
    if cone is not None:  # after the region rows: the screened working set counts on that
        C_blocks.append(cone[0])
        lo_b.append(cone[1])
        hi_b.append(np.full(len(cone[1]), np.inf))
    heads = [i for i in (i_sa, i_sb) if i is not None]
    if heads:
        Ch = np.zeros((len(heads), n_x))
        Ch[np.arange(len(heads)), heads] = 1.0
        C_blocks.append(Ch)
        lo_b.append(np.full(len(heads), float(heading_min)))
        hi_b.append(np.full(len(heads), np.inf))
    C, lo, hi = np.vstack(C_blocks), np.concatenate(lo_b), np.concatenate(hi_b)
    if curved:  # sparse over all nv columns: each program adds its own rows below these
        Cs = sp.csr_matrix(C)
        Pf, C = sp.csc_matrix(Pf), sp.csr_matrix((Cs.data, Cs.indices, Cs.indptr), (len(C), nv))
    return _Fixed(seg, maps, Tp, t0p, T, t0, Pf, qf, core.region, C, lo, hi)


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
    kept: dict | None = None,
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
    kept : dict, optional
        Where the parts that do not depend on ``curvature`` and ``guess_points`` (the
        objective, the control points' maps, the region, cone and heading rows) are kept
        between builds of one corridor, as the curvature restriction's iterations and the
        plain problem before them are: a build with the same counts, poses, weights and
        degree takes them from here (the same arrays) instead of computing them again (the
        maps, objective, region and cone rows whatever ``heading_min`` and ``curvature``).
    """
    t_start = time.perf_counter()
    n = int(degree)
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    curved = curvature is not None
    kept = {} if kept is None else kept
    key = (id(corridor), np.asarray(per_cell).tobytes(), start.tobytes(), goal.tobytes())
    key += (start_yaw, goal_yaw, float(lam), float(smoothness), n)
    core = kept.get(key)
    if core is None:
        core = kept[key] = _core(
            corridor, start, goal, lam, per_cell, (start_yaw, goal_yaw), smoothness, n
        )
    fx = kept.get(key + (float(heading_min), curved))
    if fx is None:
        fx = kept[key + (float(heading_min), curved)] = _fixed(core, heading_min, curved)
    seg, (G, g, free_idx, i_sa, i_sb) = fx.seg, fx.maps
    S, n_x = len(seg), G.shape[2]
    n_cv = S if curved else 0
    nv = n_x + 2 * n_cv
    qf = fx.q.copy()
    C, lo, hi = fx.C, fx.lo, fx.hi
    K = k = None
    if curved:
        Cc, lc, K, k = curvature_rows(fx.Tp, fx.t0p, n_x, curvature, S, n)
        qf[n_x + S :] = float(curvature.get("penalty", 1e4))
        Cs = np.zeros((S, nv))
        Cs[np.arange(S), n_x + S + np.arange(S)] = 1.0
        C = _csr_rows(C, np.vstack([Cc, Cs]))
        lo = np.concatenate([lo, lc, np.zeros(S)])
        hi = np.concatenate([hi, np.full(len(lc), np.inf), np.full(S, np.inf)])
    guess = _guess(corridor, seg, S, n, G, g, free_idx, (i_sa, i_sb), start, goal, heading_min,
                   guess_points, nv)  # fmt: skip
    if curved:
        guess[n_x : n_x + S] = curvature["ell0"]
    working = None
    if screen is not None:
        Cr, ur, kind = fx.region
        slack = ur - Cr @ guess[:n_x]
        near = slack < np.where(kind == 1, screen, 2.0 * screen)
        working = np.concatenate([np.flatnonzero(near), np.arange(len(ur), len(lo))])
    qp = QProblem(
        P=fx.P,
        q=qf,
        A=sp.csc_matrix((0, nv)),
        b=np.zeros(0),
        C=C,
        l=lo,
        u=hi,
        K=None if K is None else _csr_rows(None, K),
        k=k,
        build_time=time.perf_counter() - t_start,
    )
    return CubicProblem(qp, seg, fx.T, fx.t0, n_cv, guess, working, n)


def _csr_rows(top: sp.csr_matrix | None, rows: np.ndarray) -> sp.csr_matrix:
    """The canonical CSR matrix of the rows of ``top`` (canonical CSR, or None) above the
    dense ``rows``: what ``sp.vstack([top, sp.csr_matrix(rows)], format="csr")`` holds, made
    by one constructor (scipy's stacking makes and checks several matrices on the way)."""
    r, c = np.nonzero(rows)
    counts = np.bincount(r, minlength=rows.shape[0])
    data, indices, base = [rows[r, c]], [c], 0
    indptr = [np.zeros(1, dtype=np.int64)]
    if top is not None:
        data.insert(0, top.data)
        indices.insert(0, top.indices)
        indptr.append(top.indptr[1:].astype(np.int64))
        base = int(top.indptr[-1])
    indptr.append(base + np.cumsum(counts))
    shape = (rows.shape[0] + (0 if top is None else top.shape[0]), rows.shape[1])
    return sp.csr_matrix((np.concatenate(data), np.concatenate(indices), np.concatenate(indptr)),
                         shape=shape)  # fmt: skip


def _guess(corridor, seg, S, n, G, g, free_idx, heads, start, goal, hmin, guess_points, nv):
    """The vector ``x`` of a first guess: the de Boor points at their Greville abscissae along
    the corridor's guide (or fitted to ``guess_points`` by least squares)."""
    N = S + n
    x = np.zeros(nv)
    if guess_points is not None:
        # the normal equations: E has full column rank and a condition number of about 3
        E = extraction(S, n).reshape(S * (n + 1), N)
        D = np.linalg.solve(E.T @ E, E.T @ np.asarray(guess_points).reshape(S * (n + 1), 2))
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


#: Parameters of each segment at which :func:`curvature_bound_ok` first samples the curvature.
_SAMPLES = np.linspace(0.0, 1.0, 9)
#: Parts of each segment of :func:`curvature_bound_ok`'s first bound: a divisor of the 256
#: parts of :attr:`BezierCurve.curvature_bound`, so that each of its parts is a union of
#: those parts (measured with degree 3 on the bundled worlds, random worlds 0..4,
#: random-heading worlds 0..9 and 38 and aisle worlds 0..3: all 70 iterates that the 256
#: parts accept are accepted by 8 parts already).
_COARSE_PARTS = 16


def curvature_bound_ok(curve: BezierCurve, kappa: float, tol: float = 1e-9) -> bool:
    """The rigorous peak-curvature bound of ``curve`` (:attr:`BezierCurve.curvature_bound`,
    the one the pipeline's check uses) within ``kappa`` [1/m].

    The curvature at a few samples of each segment is tried first: the bound is above every
    value of the curvature, so a sample above the limit gives the same answer (no) without the
    bound's 256 parts per segment (the curvature restriction asks about iterates far above
    it, one per iteration). Then the same bound on :data:`_COARSE_PARTS` parts: on a part of
    a part, the Bernstein coefficients are convex combinations of those on the part (de
    Casteljau subdivision), so the 256 parts' bound is at most the coarse one, and a coarse
    bound within the limit gives the same answer (yes); only above it are the 256 parts
    computed."""
    limit = kappa * (1 + tol)
    P = curve.control_points
    t = _SAMPLES[None, :]
    d1, d2 = bezier_points(P[:, None], t, 1), bezier_points(P[:, None], t, 2)  # (M, 9, 2)
    cross = np.abs(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(cross <= 1e-300, 0.0, cross / np.linalg.norm(d1, axis=-1) ** 3)
    if np.any(np.nan_to_num(k, nan=np.inf) > limit):
        return False
    if np.max(bezier_curvature_bound(P, _COARSE_PARTS)) <= limit:
        return True
    return bool(curve.curvature_bound <= limit)
