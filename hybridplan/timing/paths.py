"""toppra geometric-path adapters for a :class:`~hybridplan.curves.BezierCurve` or
:class:`~hybridplan.curves.Polyline`, and the TOPPRA grid along them.

The adapters implement toppra's geometric-path interface (``path(s, order)``,
``path_interval``, ``dof``, ``waypoints``; see ``toppra.interpolator.AbstractGeometricPath``)
without importing toppra. Besides that interface they evaluate one given segment
(:meth:`BezierPath.eval_in_segment`: one-sided limits at a joint) and map their parameter back
to the curve's (:meth:`BezierPath.to_curve_param`). A Bezier curve is parametrised by its own
parameter ``s`` in ``[0, M]``; a polyline by arc length [m].

The grid (:func:`gridpoints`) is aligned with the joints, so that every grid interval lies in
one segment (:func:`interval_segments`), where the path is a single polynomial.
"""

from __future__ import annotations

import math

import numpy as np

from ..curves import BezierCurve, Polyline, bezier_points
from ..errors import TimingError

__all__ = [
    "BezierPath",
    "PolylinePath",
    "gridpoints",
    "interval_lengths",
    "interval_segments",
    "toppra_path",
]

_GL3_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL3_W = np.array([5.0, 8.0, 5.0]) / 9.0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


class _Evaluations:
    """toppra's ``eval``, ``evald``, ``evaldd``: ``__call__`` with order 0, 1, 2."""

    def eval(self, ss: float | np.ndarray) -> np.ndarray:
        """Position [m]."""
        return self(ss, 0)

    def evald(self, ss: float | np.ndarray) -> np.ndarray:
        """First derivative (for a polyline by arc length: the unit tangent)."""
        return self(ss, 1)

    def evaldd(self, ss: float | np.ndarray) -> np.ndarray:
        """Second derivative (for a polyline by arc length: zero)."""
        return self(ss, 2)


class BezierPath(_Evaluations):
    """toppra geometric path for a :class:`~hybridplan.curves.BezierCurve`, ``s`` in ``[0, M]``.

    Implements the interface of ``toppra.interpolator.AbstractGeometricPath``. At a joint
    (integer ``s``) :meth:`__call__` returns the right-hand segment's value;
    :meth:`eval_in_segment` evaluates a given segment (one-sided limits).
    """

    def __init__(self, curve: BezierCurve) -> None:
        self.curve = curve
        self._P = curve.control_points

    def __call__(self, path_positions: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Position [m] or derivative ``d^k p / ds^k`` (``order`` 0, 1, 2), shape (N, 2) or (2,)."""
        return self.curve(path_positions, order)

    @property
    def dof(self) -> int:
        """Degrees of freedom of the path (2: x and y)."""
        return 2

    @property
    def path_interval(self) -> np.ndarray:
        """``[0, M]``."""
        return np.array([0.0, self.curve.s_max])

    @property
    def breakpoints(self) -> np.ndarray:
        """Segment joints ``0, 1, ..., M`` (where the second derivative jumps)."""
        return np.arange(self.curve.n_segments + 1, dtype=float)

    @property
    def waypoints(self) -> tuple[np.ndarray, np.ndarray]:
        """``(s, p(s))`` at the joints."""
        s = self.breakpoints
        return s, self.curve(s)

    def eval_in_segment(self, s: np.ndarray, seg: np.ndarray, order: int) -> np.ndarray:
        """Derivative ``order`` (0, 1, 2) at ``s`` of segment ``seg`` (same shape as ``s``)."""
        P = self._P[seg]
        if self.curve.degree != 2:
            return bezier_points(P, np.asarray(s, dtype=float) - seg, order)
        t = (np.asarray(s, dtype=float) - seg)[..., None]
        if order == 0:
            P0, P1, P2 = P[..., 0, :], P[..., 1, :], P[..., 2, :]
            return (1 - t) ** 2 * P0 + 2 * (1 - t) * t * P1 + t**2 * P2
        if order == 1:
            return 2 * ((1 - t) * (P[..., 1, :] - P[..., 0, :]) + t * (P[..., 2, :] - P[..., 1, :]))
        d2 = 2 * (P[..., 2, :] - 2 * P[..., 1, :] + P[..., 0, :])
        return np.broadcast_to(d2, np.shape(t)[:-1] + (2,)).copy()

    def to_curve_param(self, s: np.ndarray) -> np.ndarray:
        """Curve parameter of adapter parameter ``s`` (the identity here)."""
        return np.asarray(s, dtype=float)


class PolylinePath(_Evaluations):
    """toppra geometric path for a :class:`~hybridplan.curves.Polyline`, by arc length [m].

    The polyline's own parameter (vertex index) would make ``|p'|`` jump at every vertex, hence
    a jump in speed at a constant ``sdot``; arc length keeps ``|p'| = 1``. Repeated points are
    dropped. :meth:`to_curve_param` maps back to the polyline's parameter.
    """

    def __init__(self, curve: Polyline) -> None:
        self.curve = curve
        P = curve.points
        d = np.linalg.norm(np.diff(P, axis=0), axis=1)
        scale = max(float(d.max(initial=0.0)), 1.0)
        keep = np.concatenate([[True], d > 1e-12 * scale])
        if keep.sum() < 2:
            raise TimingError("the polyline has zero length: all its points coincide")
        self._index = np.flatnonzero(keep).astype(float)  # curve parameter of kept vertices
        self._P = P[keep]
        seg = np.diff(self._P, axis=0)
        self._len = np.linalg.norm(seg, axis=1)
        self._u = seg / self._len[:, None]
        self._cum = np.concatenate([[0.0], np.cumsum(self._len)])

    @property
    def dof(self) -> int:
        """Degrees of freedom of the path (2: x and y)."""
        return 2

    @property
    def path_interval(self) -> np.ndarray:
        """``[0, length]`` [m]."""
        return np.array([0.0, float(self._cum[-1])])

    @property
    def breakpoints(self) -> np.ndarray:
        """Arc length [m] of the (distinct) vertices."""
        return self._cum.copy()

    @property
    def waypoints(self) -> tuple[np.ndarray, np.ndarray]:
        """``(arc length, vertex)`` of the distinct vertices."""
        return self._cum.copy(), self._P.copy()

    @property
    def turn_angles(self) -> np.ndarray:
        """Signed heading change [rad] at each interior vertex (positive: left)."""
        u = self._u
        return np.arctan2(_cross(u[:-1], u[1:]), np.einsum("ij,ij->i", u[:-1], u[1:]))

    def segment_of(self, s: np.ndarray) -> np.ndarray:
        """Index of the straight piece containing arc length ``s`` (right-hand at vertices)."""
        i = np.searchsorted(self._cum, np.asarray(s, dtype=float), side="right") - 1
        return np.clip(i, 0, len(self._len) - 1)

    def eval_in_segment(self, s: np.ndarray, seg: np.ndarray, order: int) -> np.ndarray:
        """Derivative ``order`` at arc length ``s`` [m] of piece ``seg``."""
        s = np.asarray(s, dtype=float)
        if order == 0:
            return self._P[seg] + (s - self._cum[seg])[..., None] * self._u[seg]
        if order == 1:
            return np.broadcast_to(self._u[seg], s.shape + (2,)).copy()
        return np.zeros(s.shape + (2,))

    def __call__(self, path_positions: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Position [m] or derivative (order 1: unit tangent; order 2: 0) at arc length(s)."""
        s = np.clip(np.asarray(path_positions, dtype=float), 0.0, self._cum[-1])
        return self.eval_in_segment(s, self.segment_of(s), order)

    def to_curve_param(self, s: np.ndarray) -> np.ndarray:
        """Polyline parameter (vertex index based) of arc length ``s`` [m]."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self._cum[-1])
        seg = self.segment_of(s)
        frac = (s - self._cum[seg]) / self._len[seg]
        # dropped points repeat the previous kept one: the moving piece ends at a kept vertex
        return self._index[seg + 1] - 1.0 + frac


def toppra_path(curve: BezierCurve | Polyline) -> BezierPath | PolylinePath:
    """The toppra path adapter of ``curve``.

    Raises
    ------
    TimingError
        When ``curve`` is neither a BezierCurve nor a Polyline, or has zero length.
    """
    if isinstance(curve, BezierCurve):
        return BezierPath(curve)
    if isinstance(curve, Polyline):
        return PolylinePath(curve)
    raise TimingError(f"cannot time a {type(curve).__name__}: expected BezierCurve or Polyline")


def gridpoints(path: BezierPath | PolylinePath, n_per_segment=20) -> np.ndarray:
    """TOPPRA gridpoints: ``n_per_segment`` equal intervals in every segment, joints included.

    Aligning the grid with the joints keeps every grid interval inside one segment, where the
    path is a single polynomial (its second derivative jumps at the joints).

    Parameters
    ----------
    path : BezierPath or PolylinePath
    n_per_segment : int or array of int
        Grid intervals per segment (>= 1): one count for all, or one per segment.

    Returns
    -------
    numpy.ndarray
        Increasing path parameters, starting and ending exactly at ``path.path_interval``.
    """
    b = path.breakpoints
    given = np.asarray(n_per_segment)
    if given.ndim > 1 or (given.ndim == 1 and given.shape != (len(b) - 1,)):
        raise TimingError(f"n_per_segment must be one count or one per segment ({len(b) - 1})")
    if given.min(initial=1) < 1:
        raise TimingError(f"n_per_segment must be >= 1, got {n_per_segment}")
    counts = np.broadcast_to(given.astype(int), (len(b) - 1,))
    seg = np.repeat(np.arange(len(counts)), counts)
    tau = (np.arange(len(seg)) - np.repeat(np.cumsum(counts) - counts, counts)) / counts[seg]
    g = b[seg] + np.diff(b)[seg] * tau
    g = np.append(g, b[-1])
    g[0], g[-1] = path.path_interval
    return g


def interval_segments(path: BezierPath | PolylinePath, grid: np.ndarray) -> np.ndarray:
    """Segment (Bezier segment or polyline piece) containing each grid interval.

    Parameters
    ----------
    path : BezierPath or PolylinePath
    grid : numpy.ndarray
        Increasing gridpoints, shape (N+1,), aligned with the joints (:func:`gridpoints`).

    Returns
    -------
    numpy.ndarray
        Segment index of each interval, shape (N,) (int), taken at the interval's midpoint.
    """
    mid = 0.5 * (grid[:-1] + grid[1:])
    if isinstance(path, BezierPath):
        return np.minimum(np.floor(mid).astype(int), path.curve.n_segments - 1)
    return path.segment_of(mid)


def interval_lengths(
    path: BezierPath | PolylinePath, grid: np.ndarray, seg: np.ndarray
) -> np.ndarray:
    """Arc length [m] of each grid interval (3-point Gauss-Legendre quadrature of ``|p'|``).

    Parameters
    ----------
    path : BezierPath or PolylinePath
    grid : numpy.ndarray
        Increasing gridpoints, shape (N+1,).
    seg : numpy.ndarray
        Segment of each interval, shape (N,), from :func:`interval_segments`.

    Returns
    -------
    numpy.ndarray
        Length of each interval [m], shape (N,) (exact where ``|p'|`` is constant, as on a
        polyline piece).
    """
    d = np.diff(grid)
    s = 0.5 * (grid[:-1] + grid[1:])[:, None] + 0.5 * d[:, None] * _GL3_X[None, :]
    n = np.linalg.norm(path.eval_in_segment(s, seg[:, None], 1), axis=-1)
    return 0.5 * d * (n @ _GL3_W)
