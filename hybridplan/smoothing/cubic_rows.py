"""Building blocks of the degree-n PWB QP of :mod:`.cubic`: the de Boor points as affine maps
of the variables, the objective, and the rows on control points and legs (safe regions,
heading cones, the curvature restriction's legs and cones), each over ``p = T x + t0`` in the
layout ``Tp`` ``(S, n + 1, 2, n_x)``, ``t0p`` ``(S, n + 1, 2)``.
"""

from __future__ import annotations

import math

import numpy as np

from .assembly import unit
from .corridor import Corridor

__all__ = ["deboor_maps", "objective_terms", "region_rows", "cone_rows", "curvature_rows"]


def deboor_maps(S: int, n: int, start, goal, start_yaw, goal_yaw):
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


def objective_terms(T, t0, S: int, n: int, lam: float, smoothness: float):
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
    n_x = Tp.shape[-1]
    WT = np.einsum("jk,skdx->sjdx", W, Tp)
    # the sums over segments, points and coordinates as matrix products (BLAS)
    P = 2.0 * (Tp.reshape(-1, n_x).T @ WT.reshape(-1, n_x))
    q = 2.0 * (WT.reshape(-1, n_x).T @ t0p.reshape(-1))
    if smoothness and S > 1:
        # third derivative of each segment: n!/(n-3)! times the third difference
        D3 = math.perm(n, 3) * np.diff(np.eye(m), n=3, axis=0)[0] if n >= 3 else np.zeros(m)
        d3x = np.einsum("k,skdx->sdx", D3, Tp)
        d3c = np.einsum("k,skd->sd", D3, t0p)
        J, j = d3x[1:] - d3x[:-1], d3c[1:] - d3c[:-1]  # (S - 1, 2, n_x), (S - 1, 2)
        # scaled by 1/n^2 so that the weight means for a third derivative what it means for
        # the quadratic chain's second (one segment of parameter length 1 either way)
        w = float(smoothness) / n**2
        Jm = J.reshape(-1, n_x)
        P += 2.0 * w * (Jm.T @ Jm)
        q += 2.0 * w * (Jm.T @ j.reshape(-1))
    return P, q


def region_rows(corridor: Corridor, seg: np.ndarray, Tp, t0p):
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


def cone_rows(corridor: Corridor, seg: np.ndarray, Tp, t0p):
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


def curvature_rows(Tp, t0p, n_x: int, curvature: dict, S: int, n: int):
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
