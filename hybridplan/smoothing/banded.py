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

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from .bandsystem import BandSystem, build_system

__all__ = ["solve_banded"]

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


def _max_step(v: np.ndarray, dv: np.ndarray) -> float:
    """Largest ``a`` with ``v + a dv >= 0`` for ``v > 0`` (``inf`` when ``dv >= 0``)."""
    r = float(np.min(dv / v))
    return np.inf if r >= 0 else -1.0 / r


def _unconstrained(sy: BandSystem, tol: float):
    """Outcome of a problem without rows: ``P x = -q``."""
    cf = sy.factor(sy.Pband)
    if cf is None:
        return False, None, 0, "numerical"
    x = sy.band_solve(cf, sy.Pband, -sy.qp, 0.1 * tol * max(1.0, sy.qn))
    Px = sy.Pp @ x
    if float(np.max(np.abs(Px + sy.qp))) <= tol * max(1.0, sy.qn, float(np.max(np.abs(Px)))):
        return sy.answer(x, 0)
    return False, None, 0, "unbounded?"


def _start_point(sy: BandSystem):
    """``(x, s, z)`` to start from (as CVXOPT's), or None on a breakdown of the factor.

    ``x`` minimises ``1/2 x'Px + q'x + rho/2 ||Gx - h||^2`` with rho the scale of P, whose
    multipliers ``z = rho (Gx - h)`` make the dual residual zero; s and z are then shifted
    positive (the shift of z in the units of z).
    """
    rho = sy.pscale
    band = sy.band(np.full(sy.m, rho))
    cf = sy.factor(band)
    if cf is None:
        return None
    x = sy.band_solve(cf, band, rho * (sy.GT @ sy.h) - sy.qp, np.inf)
    s = sy.h - sy.Gp @ x
    z = -rho * s
    s += max(0.0, 1.0 - float(s.min()))
    z += max(0.0, rho - float(z.min()))
    return x, s, z


class _Residuals(NamedTuple):
    """Residuals and objectives of an iterate (see :func:`_residuals`)."""

    rp: np.ndarray  # primal residual G x + s - h
    rd: np.ndarray  # dual residual P x + q + G'z
    rdn: float  # max |rd|
    sz: float  # complementarity s'z
    hz: float  # h'z
    xn1: float  # ||x||_1
    pobj: float
    dobj: float
    dscale: float  # scale of the dual residual
    gscale: float  # scale of the gap


def _residuals(sy: BandSystem, x, s, z, Gx, Px, GTz) -> _Residuals:
    """Residuals of the iterate ``(x, s, z)`` from the products ``Gx``, ``Px``, ``G'z``."""
    rp = Gx - sy.h
    rp += s
    rd = Px + sy.qp + GTz
    xPx = float(x @ Px)
    pobj = 0.5 * xPx + float(sy.qp @ x)
    hz = float(sy.h @ z)
    dobj = -0.5 * xPx - hz
    dscale = max(1.0, sy.qn, float(np.max(np.abs(Px))), float(np.max(np.abs(GTz))))
    gscale = max(1.0, min(abs(pobj), abs(dobj)))
    rdn = float(np.max(np.abs(rd)))
    xn1 = float(np.sum(np.abs(x)))
    return _Residuals(rp, rd, rdn, float(s @ z), hz, xn1, pobj, dobj, dscale, gscale)


def _accepted(sy: BandSystem, r: _Residuals, Gx: np.ndarray, tol: float) -> bool:
    """The acceptance test: complementarity, gap, dual residual (relative) and the primal
    violation in the units of the original rows (absolute), all within ``tol``."""
    return (
        r.sz <= tol * r.gscale
        and abs(r.pobj - r.dobj) <= tol * r.gscale
        and r.rdn <= tol * r.dscale
        and float(np.max((Gx - sy.h) * sy.nrm, initial=0.0)) <= tol
    )


def _stuck(r: _Residuals, GTz: np.ndarray, hist: list[float], tol: float) -> str | None:
    """Why to give up at this iterate (``"infeasible?"``, ``"stalled"``) or None.

    The residuals (which fall with every full step) made no progress: a stuck primal residual
    is the usual sign of an infeasible problem. Or primal infeasibility: a nearly dual-feasible
    ``z >= 0`` with ``h'z < 0`` and ``G'z`` so small that every point with ``G x <= h`` has
    ``||x||_1 >= -h'z / ||G'z||_inf``, beyond ``_FAR`` times the current ``||x||_1`` (the dual
    objective runs away while x stays put). Appends the larger residual to ``hist``.
    """
    rpn = float(np.max(np.abs(r.rp))) / tol
    hist.append(max(rpn, r.rdn / (tol * r.dscale)))
    if len(hist) > _STALL and hist[-1] > 1.0 and min(hist[-_STALL:]) > 0.5 * min(hist[:-_STALL]):
        return "infeasible?" if rpn >= hist[-1] else "stalled"
    if (
        r.hz < 0
        and r.rdn <= 1e-3 * r.dscale
        and float(np.max(np.abs(GTz))) * _FAR * max(1.0, r.xn1) < -r.hz
    ):
        return "infeasible?"
    return None


def _step(sy: BandSystem, s, z, r: _Residuals, tol: float):
    """One Mehrotra predictor-corrector step from ``(s, z)``: ``(a, dx, ds, dz, G dx, P dx,
    G' dz)`` with the step length ``a``, or ``"numerical"`` / ``"unbounded?"``."""
    winv = s / z
    D = 1.0 / np.maximum(winv, sy.delta)
    cf = sy.factor(sy.band(D))
    if cf is None:
        return "numerical"
    rd, rp = r.rd, r.rp
    # predictor (affine scaling): Z ds + S dz = -S z
    dx, dz, Gdx, _, _ = sy.kkt_solve(cf, D, winv, -rd, s - rp, np.inf, np.inf, 0)
    ds = -s - winv * dz
    a = min(1.0, _max_step(s, ds), _max_step(z, dz))
    mu = r.sz / sy.m
    mu_aff = (r.sz + a * float(s @ dz + ds @ z) + a * a * float(ds @ dz)) / sy.m
    sigma = min(1.0, max(0.0, mu_aff / mu) ** 3)
    # corrector: Z ds + S dz = -rc; the step's residuals are the solve's residuals
    rc = s * z
    rc += ds * dz
    rc -= sigma * mu
    atol1 = max(0.1 * tol * r.dscale, 1e-2 * float(np.max(np.abs(rd))))
    atol2 = max(0.1 * tol, 1e-2 * float(np.max(np.abs(rp))))
    dx, dz, Gdx, Pdx, GTdz = sy.kkt_solve(cf, D, winv, -rd, rc / z - rp, atol1, atol2, 3)
    ds = -(rc + s * dz) / z
    # dual infeasibility: a direction with P d ~ 0, G d <= 0 and q'd < 0 (unit ||d||)
    dxn = float(np.max(np.abs(dx)))
    if dxn > 0 and float(sy.qp @ dx) < -_CERT * max(1.0, sy.qn) * dxn:
        if float(np.max(Gdx)) <= _CERT * dxn:
            if float(np.max(np.abs(Pdx))) <= _CERT * sy.pscale * dxn:
                return "unbounded?"
    a = min(1.0, _STEP * min(_max_step(s, ds), _max_step(z, dz)))
    return a, dx, ds, dz, Gdx, Pdx, GTdz


def _iterate(sy: BandSystem, x, s, z, tol: float, max_iter: int):
    """The interior-point iteration from ``(x, s, z)`` until :func:`_accepted` on exact
    products, :func:`_stuck`, a failed :func:`_step` or ``max_iter`` iterations."""
    Gx, Px, GTz = sy.Gp @ x, sy.Pp @ x, sy.GT @ z
    exact = True  # Gx, Px, GTz recomputed (not updated along the steps)
    hist: list[float] = []  # larger residual over its tolerance, per iteration
    it = 0
    while True:
        r = _residuals(sy, x, s, z, Gx, Px, GTz)
        if not (np.isfinite(r.pobj) and np.isfinite(r.dobj) and np.isfinite(r.sz)):
            return False, None, it, "numerical"
        if _accepted(sy, r, Gx, tol):
            if exact:
                return sy.answer(x, it)
            Gx, Px, GTz = sy.Gp @ x, sy.Pp @ x, sy.GT @ z  # confirm on exact products
            exact = True
            continue
        if it == max_iter:
            break
        why = _stuck(r, GTz, hist, tol)
        if why is not None:
            return False, None, it, why
        it += 1
        step = _step(sy, s, z, r, tol)
        if isinstance(step, str):
            return False, None, it, step
        a, dx, ds, dz, Gdx, Pdx, GTdz = step
        x += a * dx
        s += a * ds
        z += a * dz
        Gx += a * Gdx
        Px += a * Pdx
        GTz += a * GTdz
        exact = False
    return False, None, it, "max_iter"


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
    sy = build_system(P, q, C, l, u, tol, max_bandwidth)
    if not isinstance(sy, BandSystem):
        return sy
    if sy.m == 0:
        return _unconstrained(sy, tol)
    start = _start_point(sy)
    if start is None:
        return False, None, 0, "numerical"
    return _iterate(sy, *start, tol, max_iter)
