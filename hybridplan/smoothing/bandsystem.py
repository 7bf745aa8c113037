"""The linear system of the banded interior-point method (:mod:`.banded`), built once per
solve: one-sided unit rows, a reverse Cuthill-McKee order, the map from row weights to the
band of the normal matrix, its banded Cholesky factor and the refined KKT solves.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, blas, cho_solve_banded, cholesky_banded
from scipy.sparse.csgraph import reverse_cuthill_mckee

__all__ = ["BandSystem", "build_system"]

#: Static regularisation of the normal matrix, relative to ``max(1, max |P_ii|)``; iterative
#: refinement against the unregularised band removes its effect on the steps.
_REG = 1e-10

#: Dual regularisation: the normal matrix uses ``D = 1 / max(s/z, delta)`` with
#: ``delta = _DELTA / max(1, max |P_ii|)``, and the corrector is refined on the exact
#: ``[P G'; G -S/Z]`` system. Without the bound, rows that are active at the optimum make
#: ``z/s`` grow past 1e16 and the normal matrix loses all accuracy (seen on random problems
#: with equality-like two-sided rows). 1e-8, 1e-10, 1e-12 and 1e-14 solved the same random and
#: PWB problems; 1e-8 needed 55 % more solves (slow refinement), 1e-12 and 1e-14 the fewest.
_DELTA = 1e-12


def _one_sided(C: sp.csr_matrix, l: np.ndarray, u: np.ndarray, tol: float):  # noqa: E741
    """``G x <= h`` from ``l <= C x <= u``: rows with an infinite side dropped, the others
    scaled to unit length and sorted by their number of entries (stable). Returns ``G``,
    ``h``, the row lengths (the factors that scale a row back) and whether an empty row is
    violated by more than ``tol``."""
    C.sum_duplicates()
    C.eliminate_zeros()
    iu = np.flatnonzero(u < np.inf)
    il = np.flatnonzero(l > -np.inf)
    sel = np.concatenate([iu, il])
    h = np.concatenate([u[iu], -l[il]])
    sign = np.concatenate([np.ones(iu.size), -np.ones(il.size)])
    cnt = np.diff(C.indptr)[sel]
    bad = bool(np.any(h[cnt == 0] < -tol))
    order = np.argsort(cnt, kind="stable")
    order = order[cnt[order] > 0]
    sel, h, sign, cnt = sel[order], h[order], sign[order], cnt[order]
    G = C[sel]
    nrm = np.sqrt(np.add.reduceat(G.data**2, G.indptr[:-1])) if sel.size else np.zeros(0)
    G.data *= np.repeat(sign / nrm, cnt)
    return G, h / nrm, nrm, bad


def _row_blocks(G: sp.csr_matrix):
    """Runs of rows of equal length of a ``G`` sorted by row length:
    ``(p, first row, columns (r, p), values (r, p))``."""
    cnt = np.diff(G.indptr)
    if cnt.size == 0:
        return
    starts = np.flatnonzero(np.r_[True, cnt[1:] != cnt[:-1]])
    ends = np.r_[starts[1:], len(cnt)]
    # a handful of runs, not a loop over the rows
    for r0, r1 in zip(starts.tolist(), ends.tolist(), strict=True):
        p = int(cnt[r0])
        if p:
            sl = slice(G.indptr[r0], G.indptr[r1])
            yield p, r0, G.indices[sl].reshape(-1, p), G.data[sl].reshape(-1, p)


def _pattern(G: sp.csr_matrix, P: sp.coo_matrix, n: int) -> sp.csr_matrix:
    """Symmetric pattern of ``P + G'G`` (a row with the columns of its predecessor adds
    nothing and is skipped)."""
    ra, rb = [P.row], [P.col]
    for p, _, cols, _ in _row_blocks(G):
        new = np.r_[True, np.any(cols[1:] != cols[:-1], axis=1)]
        ia, ib = np.tril_indices(p, -1)
        ra.append(cols[new][:, ia].ravel())
        rb.append(cols[new][:, ib].ravel())
    ra, rb = np.concatenate(ra), np.concatenate(rb)
    A = sp.coo_matrix((np.ones(ra.size, dtype=np.int8), (ra, rb)), shape=(n, n)).tocsr()
    return A + A.T


def _band_map(G: sp.csr_matrix, n: int, k: int) -> sp.csr_matrix:
    """``(m, (k+1) n)`` map from row weights ``w`` to LAPACK's lower band storage of
    ``G' diag(w) G``, flattened in Fortran order: ``band = (map.T @ w).reshape(k + 1, n,
    order="F")``. The pair ``i >= j`` of a row goes to ``j (k + 1) + i - j`` (neighbouring
    addresses for the neighbouring columns of a row). With ``G`` sorted by row length the CSR
    arrays are filled block by block, and the addresses are computed once per run of rows with
    the same columns."""
    m = G.shape[0]
    cnt = np.diff(G.indptr).astype(np.int64)
    ptr = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(cnt * (cnt + 1) // 2, out=ptr[1:])
    nb = (k + 1) * n
    itype = np.int32 if max(nb, int(ptr[-1])) < 2**31 else np.int64
    flat = np.empty(ptr[-1], dtype=itype)
    gg = np.empty(ptr[-1])
    for p, r0, cols, vals in _row_blocks(G):
        ia, ib = np.tril_indices(p)
        new = np.r_[True, np.any(cols[1:] != cols[:-1], axis=1)]
        uc = cols[new].astype(itype)
        lo = uc[:, ib]  # the columns are sorted within a row: uc[:, ia] >= uc[:, ib]
        addr = lo * (k + 1) + (uc[:, ia] - lo)
        sl = slice(ptr[r0], ptr[r0 + cols.shape[0]])
        # (np.take with out= and mode="clip" is unbuffered: 4x faster than fancy indexing)
        np.take(addr, np.cumsum(new) - 1, axis=0, out=flat[sl].reshape(-1, ia.size), mode="clip")
        g = gg[sl].reshape(-1, ia.size)
        np.multiply(np.take(vals, ia, axis=1), np.take(vals, ib, axis=1), out=g)
    return sp.csr_matrix((gg, flat, ptr.astype(itype)), shape=(m, nb))


class BandSystem:
    """The one-sided problem in the reverse Cuthill-McKee order ``perm``, with its band
    structure: built once per solve by :func:`build_system`.

    ``Gp`` holds the unit rows (``GT`` its transpose), ``Pp`` the Hessian and ``Pband`` its
    lower band (bandwidth ``k``); ``M`` maps row weights ``w`` to the band of
    ``Gp' diag(w) Gp``; ``h``, ``nrm`` are the rows' bounds and lengths, ``qp`` the linear term.
    """

    def __init__(self, Pp, Pband, q, Gp, h, nrm, perm, M):
        self.n, self.m = Pp.shape[0], Gp.shape[0]
        self.k = Pband.shape[0] - 1
        self.Pp, self.Pband, self.Gp, self.GT = Pp, Pband, Gp, Gp.T
        self.h, self.nrm, self.perm, self.M = h, nrm, perm, M
        self.qp = q[perm]
        self.qn = float(np.max(np.abs(self.qp)))
        self.pscale = max(1.0, float(np.max(np.abs(Pband[0]))))
        self.reg = _REG * self.pscale
        self.delta = _DELTA / self.pscale

    def band(self, w: np.ndarray) -> np.ndarray:
        """Lower band of ``P + G' diag(w) G`` (LAPACK storage)."""
        return self.Pband + (self.M @ w).reshape(self.k + 1, self.n, order="F")

    def factor(self, band: np.ndarray):
        """Cholesky factor of ``band`` plus regularisation (raised on a breakdown), or None."""
        for r in (self.reg, 1e2 * self.reg, 1e4 * self.reg, 1e6 * self.reg):
            ab = band.copy(order="F")
            ab[0] += r
            try:
                return cholesky_banded(ab, overwrite_ab=True, lower=True, check_finite=False)
            except (LinAlgError, ValueError):
                continue
        return None

    def band_solve(self, cf, band, r, atol):
        """``band^{-1} r`` by the regularised factor and up to two refinement steps (none for
        ``atol = inf``)."""
        x = cho_solve_banded((cf, True), r, check_finite=False)
        for _ in range(2 if np.isfinite(atol) else 0):
            res = r - blas.dsbmv(self.k, 1.0, band, x, lower=1)
            if float(np.max(np.abs(res))) <= atol:
                break
            x += cho_solve_banded((cf, True), res, check_finite=False)
        return x

    def kkt_solve(self, cf, D, winv, r1, r2, atol1, atol2, steps):
        """``[P G'; G -W^-1] [dx; dz] = [r1; r2]`` through the factor of ``P + G' D G`` with
        ``D = 1 / max(W^-1, delta)``, refined on the exact system (at most ``steps`` times)
        until the block residuals are at most ``atol1`` and ``atol2``. Returns ``dx``, ``dz``,
        ``G dx``, ``P dx`` and ``G' dz`` (the last two None when not computed)."""
        Gp, GT = self.Gp, self.GT
        dx = cho_solve_banded((cf, True), r1 + GT @ (D * r2), check_finite=False)
        Gdx = Gp @ dx
        dz = D * (Gdx - r2)
        Pdx = GTdz = None
        for i in range(steps + 1 if steps else 0):
            Pdx, GTdz = self.Pp @ dx, GT @ dz
            e1 = r1 - Pdx - GTdz
            e2 = r2 - Gdx + winv * dz
            if i == steps or (
                float(np.max(np.abs(e1))) <= atol1 and float(np.max(np.abs(e2))) <= atol2
            ):
                break
            ddx = cho_solve_banded((cf, True), e1 + GT @ (D * e2), check_finite=False)
            Gddx = Gp @ ddx
            dx += ddx
            Gdx += Gddx
            dz += D * (Gddx - e2)
        return dx, dz, Gdx, Pdx, GTdz

    def answer(self, x: np.ndarray, it: int):
        """The solved outcome, ``x`` back in the original variable order."""
        out = np.empty(self.n)
        out[self.perm] = x
        return True, out, it, "solved"


def build_system(P, q, C, l, u, tol: float, max_bandwidth: int):  # noqa: E741
    """Check the data and build the :class:`BandSystem`; returns it, or the outcome of a
    problem that needs no iteration (bad data, ``l > u``, no variables, too wide a band).

    Raises
    ------
    ValueError
        When the shapes do not agree.
    """
    P = sp.csr_matrix(P, dtype=float)
    C = sp.csr_matrix(C, dtype=float, copy=True)  # canonicalised in place below
    q = np.asarray(q, dtype=float).ravel()
    l = np.asarray(l, dtype=float).ravel()  # noqa: E741
    u = np.asarray(u, dtype=float).ravel()
    n = P.shape[0]
    if P.shape != (n, n) or q.shape != (n,) or C.shape[1] != n or l.shape != u.shape:
        raise ValueError("solve_banded: inconsistent shapes")
    if l.shape != (C.shape[0],):
        raise ValueError("solve_banded: l and u must have one entry per row of C")
    if np.isnan(l).any() or np.isnan(u).any() or not np.isfinite(q).all():
        return False, None, 0, "numerical"
    if not (np.isfinite(P.data).all() and np.isfinite(C.data).all()):
        return False, None, 0, "numerical"
    if np.any(l > u + tol):
        return False, None, 0, "infeasible?"
    if n == 0:
        return True, np.zeros(0), 0, "solved"
    # one-sided unit rows sorted by length; empty rows are checked and dropped
    G, h, nrm, bad = _one_sided(C, l, u, tol)
    if bad:
        return False, None, 0, "infeasible?"
    m = G.shape[0]
    # ordering and band structure (once)
    P = (0.5 * (P + P.T)).tocoo()
    perm = reverse_cuthill_mckee(_pattern(G, P, n), symmetric_mode=True).astype(np.int64)
    itype = np.int32 if n < 2**31 else np.int64
    iperm = np.empty(n, dtype=itype)
    iperm[perm] = np.arange(n, dtype=itype)
    Gp = sp.csr_matrix((G.data, iperm[G.indices], G.indptr), shape=(m, n))
    Gp.sort_indices()
    Pr, Pc = iperm[P.row], iperm[P.col]
    low = Pr >= Pc
    k = int(np.max(Pr[low] - Pc[low], initial=0))
    for _, _, cols, _ in _row_blocks(Gp):
        k = max(k, int(np.max(cols[:, -1] - cols[:, 0])))
    if k > max_bandwidth:
        return False, None, 0, "bandwidth"
    # M @ w (a CSC view of the map) is one scatter pass: 0.8 ms against 4.8 ms for the
    # equivalent np.bincount(idx, w[row] * g_i g_j) (measured on the 10 501-cell corridor PWB
    # QP: 42 002 variables, 143 508 rows, 806 740 pairs)
    M = _band_map(Gp, n, k).T
    Pband = np.bincount(
        Pc[low] * (k + 1) + Pr[low] - Pc[low], weights=P.data[low], minlength=(k + 1) * n
    ).reshape(k + 1, n, order="F")
    Pp = sp.csr_matrix((P.data, (Pr, Pc)), shape=(n, n))
    return BandSystem(Pp, Pband, q, Gp, h, nrm, perm, M)
