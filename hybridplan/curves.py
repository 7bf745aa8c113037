"""Planar paths: piece-wise quadratic Bezier curves (PWB) and polylines (PWL).

A :class:`BezierCurve` with ``M`` segments is parametrised by ``s`` in ``[0, M]``: segment
``i = floor(s)`` at local parameter ``t = s - i``. A :class:`Polyline` with ``N`` points is
parametrised by ``s`` in ``[0, N - 1]`` in the same way.
"""

from __future__ import annotations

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
    """A piece-wise quadratic Bezier curve.

    Attributes
    ----------
    control_points : numpy.ndarray
        ``(M, 3, 2)``: ``P0, P1, P2`` of each segment [m].
    directions : numpy.ndarray
        ``(M,)``: +1 where the segment is driven forward, -1 in reverse (default all +1). At
        a cusp (a change of direction) the two segments share the joint and their tangent
        legs are anti-parallel; the robot's heading is the tangent times the direction.
    """

    control_points: np.ndarray
    directions: np.ndarray | None = None

    def __post_init__(self) -> None:
        P = np.asarray(self.control_points, dtype=float)
        if P.ndim != 3 or P.shape[1:] != (3, 2) or len(P) == 0:
            raise ValueError(f"control_points must have shape (M, 3, 2), got {P.shape}")
        object.__setattr__(self, "control_points", P)
        object.__setattr__(self, "directions", _directions(self.directions, len(P)))

    @property
    def n_cusps(self) -> int:
        """Number of changes of direction (cusps)."""
        return int(np.count_nonzero(np.diff(self.directions)))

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
        """Position (order 0) or derivative d^k B / ds^k (order 1, 2) at parameter(s) ``s``."""
        i, t = self._split(s)
        P = self.control_points[i]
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
        return quad_bezier_length(self.control_points)

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self.segment_lengths.sum())

    @property
    def max_curvature(self) -> float:
        """Exact peak curvature [1/m] over the curve."""
        return float(np.max(quad_bezier_max_curvature(self.control_points)))

    def continuity_residuals(self) -> tuple[float, float]:
        """Largest C0 and C1 joint residuals [m].

        C0: ``|P2^i - P0^{i+1}|``. C1, where the gear stays: the leg mismatch
        ``|(P2^i - P1^i) - (P1^{i+1} - P0^{i+1})|``; at a cusp (the direction changes) the
        legs must be anti-parallel instead: the outgoing leg's distance from the incoming
        tangent line (its whole length when it points the same way).
        """
        P = self.control_points
        if len(P) < 2:
            return 0.0, 0.0
        c0 = np.linalg.norm(P[:-1, 2] - P[1:, 0], axis=1).max()
        a_in = P[:-1, 2] - P[:-1, 1]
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
        """``{"type": "pwb", "control_points": [...], "directions": [+1 | -1, ...]}``."""
        return {
            "type": "pwb",
            "control_points": self.control_points.tolist(),
            "directions": self.directions.tolist(),
        }


@dataclass(frozen=True, eq=False)
class Polyline:
    """A piece-wise linear path through ``points`` ``(N, 2)`` [m].

    ``directions`` ``(N - 1,)``: +1 for an edge driven forward, -1 in reverse (default all +1).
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
