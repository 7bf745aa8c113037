"""A linear-time primal-dual interior-point solver for large QPs of banded structure.

Problems are ``min 1/2 x'Px + q'x  s.t.  l <= C x <= u`` (as in :class:`.qp.QProblem`, without
equality rows). The two-sided rows become one-sided ones ``G x <= h`` (infinite sides dropped,
every row scaled to unit length) and a Mehrotra predictor-corrector method runs on slacks
``s > 0`` and duals ``z > 0`` of ``G x + s = h``. Each iteration factors the reduced normal
matrix ``P + G' D G`` with ``D = 1 / max(s/z, delta)`` once (LAPACK banded Cholesky), in a
reverse Cuthill-McKee order computed once from the pattern of ``P + G'G``. On the cell-corridor
PWB QPs every row touches the variables of one or two neighbouring control points, so the
bandwidth stays small (4 for the plain problem, 9 with the curvature variables) whatever the
length of the corridor, and assembly, factor and solves are all linear in the size.

The normal matrix is assembled without a loop over rows: the lower-triangle column pairs
``(i, j)`` of every row are mapped once to their positions in the flat band storage, as a sparse
matrix ``M`` from row weights to band entries, so each iteration's band is ``M @ D`` plus the
(precomputed) band of ``P``. The bound ``D <= 1/delta`` keeps the factor accurate when rows
become active (``z/s`` passes 1e16 otherwise); the corrector step is then refined on the exact
system ``[P G'; G -S/Z]``, so the regularisation changes no step beyond the refinement tolerance.

The answer is accepted only on its KKT residuals, recomputed from scratch: primal violation
``max(C x - u, l - C x)`` at most ``tol`` (absolute, in the units of the rows), dual residual
``||Px + q + G'z||`` at most ``tol`` relative to ``max(1, ||q||, ||Px||, ||G'z||)``, and
complementarity ``s'z`` and duality gap at most ``tol`` relative to ``max(1, |objective|)``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, blas, cho_solve_banded, cholesky_banded
from scipy.sparse.csgraph import reverse_cuthill_mckee

__all__ = ["solve_banded"]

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

#: Fraction of the step to the boundary of the positive orthant that is taken.
_STEP = 0.99

#: A direction counts as an unboundedness certificate at this normalised accuracy.
_CERT = 1e-9

#: Infeasibility is reported when a feasible point would have to be this many times farther
#: out (in 1-norm) than the current iterate (see the loop); the caller confirms it.
_FAR = 10.0

#: The run stops ("stalled") when the larger residual (relative to its tolerance) has not
#: fallen below half its earlier best within this many iterations.
_STALL = 10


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


def _max_step(v: np.ndarray, dv: np.ndarray) -> float:
    """Largest ``a`` with ``v + a dv >= 0`` for ``v > 0`` (``inf`` when ``dv >= 0``)."""
    r = float(np.min(dv / v))
    return np.inf if r >= 0 else -1.0 / r


def solve_banded(
    P: sp.spmatrix,
    q: np.ndarray,
    C: sp.spmatrix,
    l: np.ndarray,  # noqa: E741
    u: np.ndarray,
    tol: float = 1e-9,
    max_iter: int = 80,
    max_bandwidth: int = 64,
) -> tuple[bool, np.ndarray | None, int, str]:
    """Solve ``min 1/2 x'Px + q'x`` s.t. ``l <= C x <= u`` by a banded interior-point method.

    Parameters
    ----------
    P : scipy.sparse matrix
        ``(n, n)`` symmetric positive semi-definite Hessian.
    q : numpy.ndarray
        ``(n,)`` linear term.
    C : scipy.sparse matrix
        ``(m, n)`` constraint rows.
    l, u : numpy.ndarray
        ``(m,)`` lower and upper bounds; ``-inf`` / ``inf`` where a side is absent.
    tol : float
        Largest accepted primal violation (absolute) and relative dual residual and gap.
    max_iter : int
        Interior-point iterations before giving up.
    max_bandwidth : int
        Largest lower bandwidth of the permuted ``P + G'G`` that is factored.

    Returns
    -------
    ok : bool
        True only when ``x`` satisfies the KKT conditions within ``tol``.
    x : numpy.ndarray or None
        ``(n,)`` solution in the original variable order (None unless ``ok``).
    iterations : int
        Interior-point iterations taken.
    status : str
        ``"solved"``; ``"bandwidth"`` (the permuted bandwidth exceeds ``max_bandwidth``);
        ``"infeasible?"`` (an approximate Farkas certificate, a violated empty row or
        ``l > u``, or a primal residual that stopped falling) and ``"unbounded?"`` (an
        approximate direction of unbounded descent): confirm them independently, e.g. with an
        LP; ``"stalled"`` (the dual residual stopped falling); ``"max_iter"``; ``"numerical"``
        (non-finite data or iterates, or a breakdown of the factorisation).

    Raises
    ------
    ValueError
        When the shapes of ``P``, ``q``, ``C``, ``l`` and ``u`` do not agree.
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

    # --- one-sided unit rows sorted by length; empty rows are checked and dropped ---------
    G, h, nrm, bad = _one_sided(C, l, u, tol)
    if bad:
        return False, None, 0, "infeasible?"
    m = G.shape[0]

    # --- ordering and band structure (once) -----------------------------------------------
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
    GT = Gp.T
    Pp = sp.csr_matrix((P.data, (Pr, Pc)), shape=(n, n))
    qp = q[perm]
    qn = float(np.max(np.abs(qp)))
    pscale = max(1.0, float(np.max(np.abs(Pband[0]))))
    reg = _REG * pscale
    delta = _DELTA / pscale

    def factor(band):
        """Cholesky factor of ``band`` plus regularisation (raised on a breakdown), or None."""
        for r in (reg, 1e2 * reg, 1e4 * reg, 1e6 * reg):
            ab = band.copy(order="F")
            ab[0] += r
            try:
                return cholesky_banded(ab, overwrite_ab=True, lower=True, check_finite=False)
            except (LinAlgError, ValueError):
                continue
        return None

    def band_solve(cf, band, r, atol):
        """``band^{-1} r`` by the regularised factor and up to two refinement steps (none for
        ``atol = inf``)."""
        x = cho_solve_banded((cf, True), r, check_finite=False)
        for _ in range(2 if np.isfinite(atol) else 0):
            res = r - blas.dsbmv(k, 1.0, band, x, lower=1)
            if float(np.max(np.abs(res))) <= atol:
                break
            x += cho_solve_banded((cf, True), res, check_finite=False)
        return x

    def answer(x, it):
        out = np.empty(n)
        out[perm] = x
        return True, out, it, "solved"

    if m == 0:  # unconstrained: P x = -q
        cf = factor(Pband)
        if cf is None:
            return False, None, 0, "numerical"
        x = band_solve(cf, Pband, -qp, 0.1 * tol * max(1.0, qn))
        Px = Pp @ x
        if float(np.max(np.abs(Px + qp))) <= tol * max(1.0, qn, float(np.max(np.abs(Px)))):
            return answer(x, 0)
        return False, None, 0, "unbounded?"

    # --- start point (as CVXOPT's): min 1/2 x'Px + q'x + rho/2 ||Gx - h||^2 with rho the
    # scale of P, whose multipliers z = rho (Gx - h) make the dual residual zero; s and z are
    # then shifted positive (the shift of z in the units of z)
    rho = pscale
    band = Pband + (M @ np.full(m, rho)).reshape(k + 1, n, order="F")
    cf = factor(band)
    if cf is None:
        return False, None, 0, "numerical"
    x = band_solve(cf, band, rho * (GT @ h) - qp, np.inf)
    s = h - Gp @ x
    z = -rho * s
    s += max(0.0, 1.0 - float(s.min()))
    z += max(0.0, rho - float(z.min()))

    def kkt_solve(cf, D, winv, r1, r2, atol1, atol2, steps):
        """``[P G'; G -W^-1] [dx; dz] = [r1; r2]`` through the factor of ``P + G' D G`` with
        ``D = 1 / max(W^-1, delta)``, refined on the exact system (at most ``steps`` times)
        until the block residuals are at most ``atol1`` and ``atol2``. Returns ``dx``, ``dz``,
        ``G dx``, ``P dx`` and ``G' dz`` (the last two None when not computed)."""
        dx = cho_solve_banded((cf, True), r1 + GT @ (D * r2), check_finite=False)
        Gdx = Gp @ dx
        dz = D * (Gdx - r2)
        Pdx = GTdz = None
        for i in range(steps + 1 if steps else 0):
            Pdx, GTdz = Pp @ dx, GT @ dz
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

    Gx, Px, GTz = Gp @ x, Pp @ x, GT @ z
    exact = True  # Gx, Px, GTz recomputed (not updated along the steps)
    hist: list[float] = []  # larger residual over its tolerance, per iteration
    it = 0
    while True:
        rp = Gx - h
        rp += s
        rd = Px + qp + GTz
        xPx = float(x @ Px)
        xn1 = float(np.sum(np.abs(x)))
        pobj = 0.5 * xPx + float(qp @ x)
        hz = float(h @ z)
        dobj = -0.5 * xPx - hz
        sz = float(s @ z)
        if not (np.isfinite(pobj) and np.isfinite(dobj) and np.isfinite(sz)):
            return False, None, it, "numerical"
        dscale = max(1.0, qn, float(np.max(np.abs(Px))), float(np.max(np.abs(GTz))))
        gscale = max(1.0, min(abs(pobj), abs(dobj)))
        rdn = float(np.max(np.abs(rd)))
        if (
            sz <= tol * gscale
            and abs(pobj - dobj) <= tol * gscale
            and rdn <= tol * dscale
            and float(np.max((Gx - h) * nrm, initial=0.0)) <= tol
        ):
            if exact:
                return answer(x, it)
            Gx, Px, GTz = Gp @ x, Pp @ x, GT @ z  # confirm on exact products
            exact = True
            continue
        if it == max_iter:
            break
        # the residuals (which fall with every full step) made no progress: give up; a stuck
        # primal residual is the usual sign of an infeasible problem
        rpn = float(np.max(np.abs(rp))) / tol
        hist.append(max(rpn, rdn / (tol * dscale)))
        if (
            len(hist) > _STALL
            and hist[-1] > 1.0
            and min(hist[-_STALL:]) > 0.5 * min(hist[:-_STALL])
        ):
            return False, None, it, "infeasible?" if rpn >= hist[-1] else "stalled"
        # primal infeasibility: a nearly dual-feasible z >= 0 with h'z < 0 and G'z so small
        # that every point with G x <= h has ||x||_1 >= -h'z / ||G'z||_inf, beyond _FAR times
        # the current ||x||_1 (the dual objective runs away while x stays put)
        if (
            hz < 0
            and rdn <= 1e-3 * dscale
            and float(np.max(np.abs(GTz))) * _FAR * max(1.0, xn1) < -hz
        ):
            return False, None, it, "infeasible?"
        it += 1

        winv = s / z
        D = 1.0 / np.maximum(winv, delta)
        band = Pband + (M @ D).reshape(k + 1, n, order="F")
        cf = factor(band)
        if cf is None:
            return False, None, it, "numerical"
        # predictor (affine scaling): Z ds + S dz = -S z
        dx, dz, Gdx, _, _ = kkt_solve(cf, D, winv, -rd, s - rp, np.inf, np.inf, 0)
        ds = -s - winv * dz
        a = min(1.0, _max_step(s, ds), _max_step(z, dz))
        mu = sz / m
        mu_aff = (sz + a * float(s @ dz + ds @ z) + a * a * float(ds @ dz)) / m
        sigma = min(1.0, max(0.0, mu_aff / mu) ** 3)
        # corrector: Z ds + S dz = -rc; the step's residuals are the solve's residuals
        rc = s * z
        rc += ds * dz
        rc -= sigma * mu
        atol1 = max(0.1 * tol * dscale, 1e-2 * float(np.max(np.abs(rd))))
        atol2 = max(0.1 * tol, 1e-2 * float(np.max(np.abs(rp))))
        dx, dz, Gdx, Pdx, GTdz = kkt_solve(cf, D, winv, -rd, rc / z - rp, atol1, atol2, 3)
        ds = -(rc + s * dz) / z
        # dual infeasibility: a direction with P d ~ 0, G d <= 0 and q'd < 0 (unit ||d||)
        dxn = float(np.max(np.abs(dx)))
        if dxn > 0 and float(qp @ dx) < -_CERT * max(1.0, qn) * dxn:
            if float(np.max(Gdx)) <= _CERT * dxn:
                if float(np.max(np.abs(Pdx))) <= _CERT * pscale * dxn:
                    return False, None, it, "unbounded?"
        a = min(1.0, _STEP * min(_max_step(s, ds), _max_step(z, dz)))
        x += a * dx
        s += a * ds
        z += a * dz
        Gx += a * Gdx
        Px += a * Pdx
        GTz += a * GTdz
        exact = False
    return False, None, it, "max_iter"
