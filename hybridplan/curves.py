"""Planar paths: piece-wise Bezier curves (PWB, quadratic by default, any degree n >= 2) and
polylines (PWL).

A :class:`BezierCurve` with ``M`` segments is parametrised by ``s`` in ``[0, M]``: segment
``i = floor(s)`` at local parameter ``t = s - i``. A :class:`Polyline` with ``N`` points is
parametrised by ``s`` in ``[0, N - 1]`` in the same way.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BezierCurve",
    "Polyline",
    "GearPiece",
    "body_yaw",
    "gear_runs",
    "split_gears",
    "quad_bezier_max_curvature",
    "quad_bezier_length",
    "bezier_points",
    "bezier_derivative_points",
    "bezier_length",
    "bezier_curvature_bound",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def quad_bezier_max_curvature(P: np.ndarray) -> np.ndarray:
    """Exact maximum curvature [1/m] of each quadratic Bezier segment ``P`` ``(M, 3, 2)``.

    With legs ``a = P1 - P0`` and ``b = P2 - P1`` the curvature is
    ``|a x b| / (2 |(1 - t) a + t b|^3)``; it peaks where ``|(1 - t) a + t b|`` is smallest.
    A segment with a zero-length hodograph point has infinite curvature (``inf``); a straight
    one has 0.
    """
    P = np.asarray(P, dtype=float).reshape(-1, 3, 2)
    a = P[:, 1] - P[:, 0]
    b = P[:, 2] - P[:, 1]
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dd > 1e-300, -np.einsum("ij,ij->i", a, d) / dd, 0.0)
    t = np.clip(t, 0.0, 1.0)
    v = (1 - t)[:, None] * a + t[:, None] * b
    num = np.abs(_cross(a, b))
    den = 2.0 * np.linalg.norm(v, axis=1) ** 3
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(num <= 1e-300, 0.0, num / den)
    return np.where(np.isnan(k), np.inf, k)


def quad_bezier_length(P: np.ndarray) -> np.ndarray:
    """Arc length [m] of each quadratic Bezier segment ``(M, 3, 2)``.

    Gauss-Legendre (16 points) on each side of the hodograph's minimum, where the speed
    ``|B'(t)|`` has its only kink, so the rule stays accurate near cusps.
    """
    P = np.asarray(P, dtype=float).reshape(-1, 3, 2)
    a = P[:, 1] - P[:, 0]
    b = P[:, 2] - P[:, 1]
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(dd > 1e-300, -np.einsum("ij,ij->i", a, d) / dd, 0.5)
    ts = np.clip(ts, 0.0, 1.0)
    x = 0.5 * (_GL_X + 1.0)
    total = np.zeros(len(P))
    for lo, hi in ((np.zeros_like(ts), ts), (ts, np.ones_like(ts))):
        t = lo[:, None] + (hi - lo)[:, None] * x[None, :]
        v = 2.0 * ((1 - t)[..., None] * a[:, None, :] + t[..., None] * b[:, None, :])
        total += 0.5 * (hi - lo) * (np.linalg.norm(v, axis=2) @ _GL_W)
    return total


def _bernstein(n: int, t: np.ndarray) -> np.ndarray:
    """Bernstein basis ``(..., n + 1)`` of degree ``n`` at ``t``."""
    t = np.asarray(t, dtype=float)[..., None]
    k = np.arange(n + 1)
    binom = np.array([math.comb(n, j) for j in k], dtype=float)
    return binom * t**k * (1.0 - t) ** (n - k)


def bezier_derivative_points(P: np.ndarray, order: int) -> np.ndarray:
    """Control points ``(M, n + 1 - order, 2)`` of the ``order``-th derivative of each
    degree-n segment ``P`` ``(M, n + 1, 2)`` (its hodograph for ``order`` 1):
    ``n! / (n - order)!`` times the ``order``-th forward differences of the control points."""
    P = np.asarray(P, dtype=float)
    n = P.shape[1] - 1
    if order > n:
        return np.zeros((len(P), 1, 2))
    return math.perm(n, order) * np.diff(P, n=order, axis=1)


def bezier_points(P: np.ndarray, t: np.ndarray, order: int = 0) -> np.ndarray:
    """Derivative ``order`` of the degree-n segments ``P`` ``(..., n + 1, 2)`` at local
    parameters ``t`` (same leading shape), by the Bernstein basis of the derivative."""
    P = np.asarray(P, dtype=float)
    Q = bezier_derivative_points(P.reshape(-1, *P.shape[-2:]), order).reshape(*P.shape[:-2], -1, 2)
    B = _bernstein(Q.shape[-2] - 1, t)
    return np.einsum("...k,...kd->...d", B, Q)


def bezier_length(P: np.ndarray, pieces: int = 8) -> np.ndarray:
    """Arc length [m] of each degree-n segment ``(M, n + 1, 2)``: Gauss-Legendre (16 points)
    on ``pieces`` equal parts of ``[0, 1]`` (about 1e-12 relative on smooth segments, 1e-5
    where the speed has a kink: a cusp inside the segment)."""
    P = np.asarray(P, dtype=float)
    x = 0.5 * (_GL_X + 1.0)
    t = ((np.arange(pieces)[:, None] + x[None, :]) / pieces).reshape(-1)
    w = np.tile(_GL_W, pieces) / (2.0 * pieces)
    speed = np.linalg.norm(bezier_points(P[:, None], t[None, :], 1), axis=-1)
    return speed @ w


def _bernstein_on_pieces(coef: np.ndarray, pieces: int) -> np.ndarray:
    """Bernstein coefficients ``(M, pieces, d + 1)`` of the polynomials ``coef`` ``(M, d + 1)``
    (power basis, lowest degree first) on ``pieces`` equal parts of ``[0, 1]``, each part
    mapped to ``[0, 1]``: the values at ``d + 1`` nodes, mapped by the inverse collocation
    matrix."""
    d = coef.shape[1] - 1
    u = np.linspace(0.0, 1.0, d + 1)
    t = (np.arange(pieces)[:, None] + u[None, :]) / pieces  # (pieces, d + 1)
    vals = np.einsum("mi,pji->mpj", coef, t[..., None] ** np.arange(d + 1))
    Binv = np.linalg.inv(_bernstein(d, u))
    return np.einsum("kj,mpj->mpk", Binv, vals)


def _power(Q: np.ndarray, magnitude: bool = False) -> np.ndarray:
    """Power-basis coefficients ``(M, k + 1, 2)`` of the Bezier polynomials ``Q``
    ``(M, k + 1, 2)`` (degree k); with ``magnitude``, the same sums of the terms' magnitudes
    (what bounds the rounding of each coefficient)."""
    A = _power_matrix(Q.shape[1] - 1)
    if magnitude:
        return np.einsum("ij,mjd->mid", np.abs(A), np.abs(Q))
    return np.einsum("ij,mjd->mid", A, Q)


@functools.lru_cache(maxsize=16)
def _power_matrix(k: int) -> np.ndarray:
    """``A[i, j]``: the coefficient of ``t^i`` in the ``j``-th Bernstein polynomial of degree
    ``k`` (integers; cached per degree, read-only)."""
    A = np.zeros((k + 1, k + 1))
    for j in range(k + 1):
        for i in range(j, k + 1):
            A[i, j] = math.comb(k, j) * math.comb(k - j, i - j) * (-1) ** (i - j)
    A.flags.writeable = False
    return A


@functools.lru_cache(maxsize=16)
def _collocation_spread(degree: int) -> float:
    """The largest row sum of magnitudes of the inverse collocation matrix of
    :func:`_bernstein_on_pieces` for polynomials of ``degree``."""
    u = np.linspace(0.0, 1.0, degree + 1)
    return float(np.abs(np.linalg.inv(_bernstein(degree, u))).sum(axis=1).max())


def _rounding(magnitudes: np.ndarray, degree: int) -> np.ndarray:
    """A bound ``(M, 1)`` on the rounding error of the Bernstein coefficients that
    :func:`_bernstein_on_pieces` computes for polynomials of ``degree`` whose coefficients'
    terms have the sums of magnitudes ``magnitudes`` ``(M, degree + 1)`` (every value on
    ``[0, 1]`` is at most their sum; the collocation inverse's row sums and a generous count
    of the operations on the way, ``16 (degree + 2)^2``, scale the unit roundoff)."""
    spread = _collocation_spread(degree)
    ops = 16 * (degree + 2) ** 2
    gamma = ops * np.finfo(float).eps / (1.0 - ops * np.finfo(float).eps)
    return gamma * spread * magnitudes.sum(axis=1, keepdims=True)


def _polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise products of power-basis polynomials ``(M, p)`` and ``(M, q)``."""
    out = np.zeros((len(a), a.shape[1] + b.shape[1] - 1))
    for i in range(a.shape[1]):
        out[:, i : i + b.shape[1]] += a[:, i : i + 1] * b
    return out


def bezier_curvature_bound(P: np.ndarray, pieces: int = 64) -> np.ndarray:
    """A rigorous upper bound [1/m] of the peak curvature of each degree-n segment ``P``
    ``(M, n + 1, 2)`` (``inf`` where the speed may vanish).

    The curvature is ``c(t) / w(t)^(3/2)`` with the polynomials ``c = B' x B''`` and
    ``w = |B'|^2``. On each of ``pieces`` equal parts of ``[0, 1]`` both are written in the
    Bernstein basis of that part: ``|c|`` is at most its largest coefficient's magnitude and
    ``w`` at least its smallest coefficient (convex hull property), so the ratio bounds the
    curvature there; the bound tends to the peak as the parts shrink (by ``pieces^-2``). The
    coefficients are computed in floating point: each is moved by a bound on its rounding
    (:func:`_rounding`, from the magnitudes of the terms that make it), ``|c|`` up and ``w``
    down, so that a speed near zero, whose ``w`` is all cancellation, gives ``inf``."""
    P = np.asarray(P, dtype=float)
    Q1, Q2 = bezier_derivative_points(P, 1), bezier_derivative_points(P, 2)
    d1, d2 = _power(Q1), _power(Q2)
    a1, a2 = _power(Q1, magnitude=True), _power(Q2, magnitude=True)
    c = _polymul(d1[..., 0], d2[..., 1]) - _polymul(d1[..., 1], d2[..., 0])
    w = _polymul(d1[..., 0], d1[..., 0]) + _polymul(d1[..., 1], d1[..., 1])
    c_mag = _polymul(a1[..., 0], a2[..., 1]) + _polymul(a1[..., 1], a2[..., 0])
    w_mag = _polymul(a1[..., 0], a1[..., 0]) + _polymul(a1[..., 1], a1[..., 1])
    cb = np.abs(_bernstein_on_pieces(c, pieces)).max(axis=2)
    wb = _bernstein_on_pieces(w, pieces).min(axis=2)
    straight = cb <= 1e-300
    cb = cb + _rounding(c_mag, c.shape[1] - 1)
    wb = wb - _rounding(w_mag, w.shape[1] - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(wb > 0.0, cb / np.maximum(wb, 1e-300) ** 1.5, np.inf)
    k = np.where(straight, 0.0, k)  # a straight part (or a stop on it) does not turn
    return k.max(axis=1)


#: Points per round and rounds of the refinement of a sampled peak (:func:`_sampled_peak`):
#: each round narrows the bracket 16 times, six from 1/64 to about 1e-9 of the parameter.
_REFINE_POINTS = 33
_REFINE_ROUNDS = 6


def _sampled_peak(P: np.ndarray, samples: int = 129) -> np.ndarray:
    """Peak curvature [1/m] of each degree-n segment from ``samples`` samples refined around
    the largest by rounds of samples of the bracket (a lower bound, accurate to ~1e-9
    relative). Rounds rather than a golden-section search: each of its 32 steps cost as much
    as a round of 33 points (on random cubic segments the rounds' peak was never lower than
    the search's by more than 3e-13 relative, and up to 4e-7 higher)."""
    Q1 = bezier_derivative_points(P, 1)
    Q2 = bezier_derivative_points(P, 2)
    n1, n2 = Q1.shape[1] - 1, Q2.shape[1] - 1
    A1, A2 = _power(Q1), _power(Q2)  # the derivatives in the power basis, for the search

    def curvature(d1, d2):
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.abs(_cross(d1, d2)) / np.linalg.norm(d1, axis=-1) ** 3
        return np.where(np.isnan(k), np.inf, k)

    def kap(tt):  # tt (M, k): the derivatives by their Horner scheme
        return curvature(_horner(A1, tt), _horner(A2, tt))

    t = np.linspace(0.0, 1.0, samples)
    tt = np.broadcast_to(t, (len(P), samples))
    K = curvature(
        np.einsum("mkj,mjd->mkd", _bernstein(n1, tt), Q1),
        np.einsum("mkj,mjd->mkd", _bernstein(n2, tt), Q2),
    )
    j = np.argmax(K, axis=1)
    lo = t[np.maximum(j - 1, 0)]
    hi = t[np.minimum(j + 1, samples - 1)]
    best = K.max(axis=1)
    u = np.linspace(0.0, 1.0, _REFINE_POINTS)
    rows = np.arange(len(P))
    for _ in range(_REFINE_ROUNDS):  # each round samples the bracket and keeps 2 of its steps
        tt = lo[:, None] + (hi - lo)[:, None] * u[None, :]
        kk = kap(tt)
        i = np.argmax(kk, axis=1)
        best = np.maximum(best, kk[rows, i])
        step = (hi - lo) / (_REFINE_POINTS - 1)
        lo, hi = np.maximum(tt[rows, i] - step, lo), np.minimum(tt[rows, i] + step, hi)
    return best


def _horner(A: np.ndarray, tt: np.ndarray) -> np.ndarray:
    """``(M, k, 2)`` values at ``tt`` ``(M, k)`` of the power-basis polynomials ``A``
    ``(M, d + 1, 2)`` (lowest degree first)."""
    out = np.repeat(A[:, -1:, :], tt.shape[1], axis=1)
    for i in range(A.shape[1] - 2, -1, -1):
        out = out * tt[..., None] + A[:, i : i + 1, :]
    return out


def _directions(d, n: int) -> np.ndarray:
    """``d`` as an ``(n,)`` array of +1 / -1 (all +1 when ``d`` is None)."""
    if d is None:
        return np.ones(n, dtype=int)
    d = np.asarray(d, dtype=int).reshape(-1)
    if d.shape != (n,) or not np.all(np.abs(d) == 1):
        raise ValueError(f"directions must be {n} values of +1 or -1, got {d.tolist()}")
    return d


def gear_runs(directions: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs of equal direction: ``(first, stop, direction)`` with pieces
    ``first .. stop - 1`` driven forward (+1) or in reverse (-1)."""
    d = np.asarray(directions, dtype=int)
    cut = np.flatnonzero(np.diff(d)) + 1
    edges = [0, *cut.tolist(), len(d)]
    return [(a, b, int(d[a])) for a, b in zip(edges[:-1], edges[1:], strict=True)]


@dataclass(frozen=True, eq=False)
class BezierCurve:
    """A piece-wise Bezier curve of degree n (quadratic, the paper's, by default).

    Attributes
    ----------
    control_points : numpy.ndarray
        ``(M, n + 1, 2)``: ``P0, ..., Pn`` of each segment [m] (``(M, 3, 2)``: quadratic).
    directions : numpy.ndarray
        ``(M,)``: +1 where the segment is driven forward, -1 in reverse (default all +1). At
        a cusp (a change of direction) the two segments share the joint and their tangent
        legs are anti-parallel; the robot's heading is the tangent times the direction.

    Examples
    --------
    >>> import numpy as np
    >>> from hybridplan import BezierCurve
    >>> arc = BezierCurve(np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]]))
    >>> arc(np.array([0.0, 0.5, 1.0])).tolist()     # points at parameters 0, 0.5, 1
    [[0.0, 0.0], [0.75, 0.25], [1.0, 1.0]]
    >>> round(arc.max_curvature, 3)                   # [1/m], exact for quadratic segments
    1.414
    """

    control_points: np.ndarray
    directions: np.ndarray | None = None

    def __post_init__(self) -> None:
        P = np.asarray(self.control_points, dtype=float)
        if P.ndim != 3 or P.shape[2] != 2 or P.shape[1] < 3 or len(P) == 0:
            raise ValueError(
                f"control_points must have shape (M, n + 1, 2) with degree n >= 2, got {P.shape}"
            )
        object.__setattr__(self, "control_points", P)
        object.__setattr__(self, "directions", _directions(self.directions, len(P)))

    @property
    def n_cusps(self) -> int:
        """Number of changes of direction (cusps)."""
        return int(np.count_nonzero(np.diff(self.directions)))

    @property
    def degree(self) -> int:
        """Degree n of the segments (2: quadratic)."""
        return self.control_points.shape[1] - 1

    @property
    def n_segments(self) -> int:
        """Number of segments M."""
        return len(self.control_points)

    @property
    def s_max(self) -> float:
        """Upper end of the parameter range ``[0, M]``."""
        return float(self.n_segments)

    def _split(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.s_max)
        i = np.minimum(np.floor(s).astype(int), self.n_segments - 1)
        return i, s - i

    def __call__(self, s, order: int = 0) -> np.ndarray:
        """Position (order 0) or derivative d^k B / ds^k (order 1, 2, ...) at parameter(s)
        ``s``."""
        i, t = self._split(s)
        P = self.control_points[i]
        if self.degree != 2:
            return bezier_points(P, t, order)
        t = t[..., None]
        if order == 0:
            return (
                (1 - t) ** 2 * P[..., 0, :] + 2 * (1 - t) * t * P[..., 1, :] + t**2 * P[..., 2, :]
            )
        if order == 1:
            return 2 * ((1 - t) * (P[..., 1, :] - P[..., 0, :]) + t * (P[..., 2, :] - P[..., 1, :]))
        if order == 2:
            return np.broadcast_to(
                2 * (P[..., 2, :] - 2 * P[..., 1, :] + P[..., 0, :]), np.shape(t)[:-1] + (2,)
            ).copy()
        return np.zeros(np.shape(t)[:-1] + (2,))

    def sample(self, per_segment: int = 50) -> np.ndarray:
        """Points ``(M * per_segment + 1, 2)`` at uniform local parameters (joints included)."""
        return self(self.sample_params(per_segment))

    def sample_params(self, per_segment: int = 50) -> np.ndarray:
        """Parameters ``s`` of :meth:`sample`."""
        return np.linspace(0.0, self.s_max, self.n_segments * per_segment + 1)

    def curvature(self, s) -> np.ndarray:
        """Signed curvature [1/m] at parameter(s) ``s`` (positive turning left)."""
        d1 = self(s, 1)
        d2 = self(s, 2)
        n = np.linalg.norm(d1, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return _cross(d1, d2) / n**3

    @property
    def segment_lengths(self) -> np.ndarray:
        """Arc length [m] of each segment."""
        if self.degree != 2:
            return bezier_length(self.control_points)
        return quad_bezier_length(self.control_points)

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self.segment_lengths.sum())

    @property
    def max_curvature(self) -> float:
        """Peak curvature [1/m] over the curve: exact for quadratic segments; for higher
        degrees sampled and refined (see :attr:`curvature_bound` for a rigorous bound)."""
        return float(np.max(self.segment_max_curvature))

    @property
    def segment_max_curvature(self) -> np.ndarray:
        """Peak curvature [1/m] of each segment (as :attr:`max_curvature`)."""
        if self.degree != 2:
            return _sampled_peak(self.control_points)
        return quad_bezier_max_curvature(self.control_points)

    @property
    def curvature_bound(self) -> float:
        """A rigorous upper bound [1/m] of the peak curvature (:func:`bezier_curvature_bound`
        on 256 parts of each segment; the exact peak for quadratic segments)."""
        if self.degree == 2:
            return self.max_curvature
        return float(np.max(bezier_curvature_bound(self.control_points, 256)))

    def curvature_jumps(self) -> np.ndarray:
        """``|kappa_{i+1}(0) - kappa_i(1)|`` [1/m] at each joint (``(M - 1,)``; signs by the
        gear, as the robot steers)."""
        P = self.control_points
        if len(P) < 2:
            return np.zeros(0)
        ends = []
        for t in (0.0, 1.0):
            d1 = bezier_points(P, np.full(len(P), t), 1)
            d2 = bezier_points(P, np.full(len(P), t), 2)
            with np.errstate(divide="ignore", invalid="ignore"):
                ends.append(_cross(d1, d2) / np.linalg.norm(d1, axis=1) ** 3 * self.directions)
        return np.abs(ends[0][1:] - ends[1][:-1])

    def c2_residual(self) -> float:
        """Largest jump [m] of the second derivative ``d^2 B / ds^2`` across the joints where
        the gear stays (0 for one segment)."""
        P = self.control_points
        keep = self.directions[:-1] == self.directions[1:]
        if len(P) < 2 or not keep.any():
            return 0.0
        n = self.degree
        d_out = n * (n - 1) * (P[1:, 2] - 2 * P[1:, 1] + P[1:, 0])
        d_in = n * (n - 1) * (P[:-1, -1] - 2 * P[:-1, -2] + P[:-1, -3])
        return float(np.linalg.norm((d_out - d_in)[keep], axis=1).max())

    def continuity_residuals(self) -> tuple[float, float]:
        """Largest C0 and C1 joint residuals [m].

        C0: ``|Pn^i - P0^{i+1}|``. C1, where the gear stays: the leg mismatch
        ``|(Pn^i - P(n-1)^i) - (P1^{i+1} - P0^{i+1})|`` (quadratic: ``n = 2``); at a cusp
        (the direction changes) the legs must be anti-parallel instead: the outgoing leg's
        distance from the incoming tangent line (its whole length when it points the same
        way).
        """
        P = self.control_points
        if len(P) < 2:
            return 0.0, 0.0
        c0 = np.linalg.norm(P[:-1, -1] - P[1:, 0], axis=1).max()
        a_in = P[:-1, -1] - P[:-1, -2]
        b_out = P[1:, 1] - P[1:, 0]
        res = np.linalg.norm(a_in - b_out, axis=1)
        cusp = self.directions[:-1] != self.directions[1:]
        if cusp.any():
            a, b = a_in[cusp], b_out[cusp]
            na = np.maximum(np.linalg.norm(a, axis=1), 1e-300)
            off = np.abs(_cross(a, b)) / na
            same_way = np.einsum("ij,ij->i", a, b) > 0
            res[cusp] = np.where(same_way, np.linalg.norm(b, axis=1), off)
        return float(c0), float(res.max())

    def to_dict(self) -> dict:
        """``{"type": "pwb", "control_points": [...], "directions": [+1 | -1, ...]}``, with
        ``"degree": n`` for segments of degree other than 2 (absent: quadratic)."""
        d = {
            "type": "pwb",
            "control_points": self.control_points.tolist(),
            "directions": self.directions.tolist(),
        }
        if self.degree != 2:
            d["degree"] = self.degree
        return d


@dataclass(frozen=True, eq=False)
class Polyline:
    """A piece-wise linear path through ``points`` ``(N, 2)`` [m].

    Parameters
    ----------
    points : numpy.ndarray
        ``(N >= 2, 2)`` vertices [m].
    directions : numpy.ndarray, optional
        ``(N - 1,)``: +1 for an edge driven forward, -1 in reverse (default all +1).

    Examples
    --------
    >>> from hybridplan import Polyline
    >>> path = Polyline([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    >>> path.n_segments, path.n_cusps
    (2, 0)
    """

    points: np.ndarray
    directions: np.ndarray | None = None

    def __post_init__(self) -> None:
        P = np.asarray(self.points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 2 or len(P) < 2:
            raise ValueError(f"points must have shape (N >= 2, 2), got {P.shape}")
        object.__setattr__(self, "points", P)
        object.__setattr__(self, "directions", _directions(self.directions, len(P) - 1))

    @property
    def n_cusps(self) -> int:
        """Number of changes of direction (cusps)."""
        return int(np.count_nonzero(np.diff(self.directions)))

    @property
    def n_segments(self) -> int:
        """Number of straight pieces N - 1."""
        return len(self.points) - 1

    @property
    def s_max(self) -> float:
        """Upper end of the parameter range ``[0, N - 1]``."""
        return float(self.n_segments)

    def __call__(self, s, order: int = 0) -> np.ndarray:
        """Position (order 0) or derivative (order 1; 0 for order 2) at parameter(s) ``s``."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.s_max)
        i = np.minimum(np.floor(s).astype(int), self.n_segments - 1)
        t = (s - i)[..., None]
        A, B = self.points[i], self.points[i + 1]
        if order == 0:
            return (1 - t) * A + t * B
        if order == 1:
            return B - A
        return np.zeros_like(A)

    def sample(self, per_segment: int = 50) -> np.ndarray:
        """Points ``(n_segments * per_segment + 1, 2)`` along the polyline."""
        return self(np.linspace(0.0, self.s_max, self.n_segments * per_segment + 1))

    @property
    def length(self) -> float:
        """Total length [m]."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    @property
    def max_curvature(self) -> float:
        """``inf`` when the polyline turns anywhere, else 0 [1/m]."""
        d = np.diff(self.points, axis=0)
        if len(d) < 2:
            return 0.0
        turn = np.abs(_cross(d[:-1], d[1:])) > 1e-12 * np.linalg.norm(d[:-1], axis=1).max() ** 2
        return float("inf") if np.any(turn) else 0.0

    def to_dict(self) -> dict:
        """``{"type": "pwl", "points": [...], "directions": [+1 | -1, ...]}`` (one per edge)."""
        return {
            "type": "pwl",
            "points": self.points.tolist(),
            "directions": self.directions.tolist(),
        }


# --- gear segments: the maximal runs driven in one direction, as curves of their own.
# Timing and driving handle each run on its own: the robot stops at every cusp and switches
# gear; its heading is the tangent times the direction.


@dataclass(frozen=True, eq=False)
class GearPiece:
    """One gear segment of a path.

    Attributes
    ----------
    curve : BezierCurve or Polyline
        The run's segments (or edges) as a curve of their own, all directions +1: it is
        parametrised in the direction of travel of the original curve (tangent along it).
    first : int
        Index of its first segment in the original curve: original parameter = ``first + s``.
    direction : int
        +1 forward, -1 reverse.
    """

    curve: BezierCurve | Polyline
    first: int
    direction: int

    @property
    def reverse(self) -> bool:
        """True when the run is driven backwards."""
        return self.direction < 0


def split_gears(curve: BezierCurve | Polyline) -> list[GearPiece]:
    """The gear segments of ``curve`` in order (one piece when it never changes direction).

    A forward-only curve gives one piece holding ``curve`` itself.
    """
    runs = gear_runs(curve.directions)
    if len(runs) == 1 and runs[0][2] > 0:
        return [GearPiece(curve, 0, 1)]
    out = []
    for a, b, d in runs:
        if isinstance(curve, BezierCurve):
            sub: BezierCurve | Polyline = BezierCurve(curve.control_points[a:b])
        else:
            sub = Polyline(curve.points[a : b + 1])
        out.append(GearPiece(sub, a, d))
    return out


def body_yaw(tangent_yaw: float, direction: int) -> float:
    """Heading [rad] of the robot body on a segment of ``direction`` whose path tangent (in the
    direction of the curve's parameter) has angle ``tangent_yaw`` [rad]."""
    return tangent_yaw if direction > 0 else tangent_yaw + math.pi
