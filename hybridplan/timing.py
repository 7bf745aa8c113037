"""Time-parameterisation of a planned path with TOPPRA under the robot's limits.

The path is handed to TOPPRA through a small adapter implementing toppra's geometric-path
interface (``path(s, order)``, ``path_interval``, ``dof``, ``waypoints``; see
``toppra.interpolator.AbstractGeometricPath``). With ``x = sdot^2`` and ``u = sddot``:

* speed ``|p'(s)| sdot <= v_max`` (a bound on the norm, not per axis):
  ``x <= v_max^2 / |p'|^2``;
* lateral acceleration ``v^2 |kappa| <= a_lat``: ``x <= a_lat / (|p'|^2 |kappa|)``;
* steering rate ``|d delta / dt| <= rate`` with ``delta = atan(L kappa)``:
  ``x <= rate^2 / (d delta / ds)^2``;
* longitudinal (tangential) acceleration ``|dv/dt| = | |p'| u + (p'.p''/|p'|) x | <= a_max``,
  imposed at both ends of every grid interval (TOPPRA's interpolation scheme).

The three ``x`` bounds are evaluated at 5 points of every grid interval. The output is
constant-acceleration (``x`` linear in ``s`` between gridpoints), so both end bounds of an
interval are scaled down until the straight line between them stays below the bound at the 5
points: the limits then hold between gridpoints too, not only at them (to ~1e-5 relative near
extreme curvature peaks). Intervals across which the bound varies by more than 1.5x (short
legs, sharp peaks, as in QP output) are bisected first, up to 6 times; the joints always stay
gridpoints.

A C1 quadratic spline has a curvature jump at every joint, which no finite steering rate can
follow. With a steering-rate limit the jump ``J`` is assumed to be spread over
``blend_length`` metres of travel centred on the joint: there the speed is kept below
``rate * blend_length / J``.

A polyline turns by a finite angle at each vertex (infinite curvature): an Ackermann robot can
follow it neither at speed nor by stopping (it cannot turn in place). By default
(``corners="arc"``) each corner is treated as a minimum-radius arc ``1 / kappa_max`` centred
on the vertex, where the lateral-acceleration (and steering-rate) limits apply; with
``corners="stop"`` the robot comes to rest at each vertex (the differential-drive reading). In
both cases every corner is reported in :attr:`Trajectory.curvature_violations` with
``kappa = +-inf``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .curves import BezierCurve, Polyline
from .errors import TimingError
from .world import Robot

__all__ = [
    "BezierPath",
    "PolylinePath",
    "Trajectory",
    "gridpoints",
    "time_parameterize",
    "toppra_path",
]

_SUB = np.linspace(0.0, 1.0, 5)  # sub-samples of a grid interval for the x bounds
_BIG = 1e8  # "no bound" on x = sdot^2
_CAP = 4.0  # largest ratio of x bounds within one grid interval
_REFINE_RATIO = 1.5  # grid intervals where the x bound varies more are bisected ...
_REFINE_LEVELS = 6  # ... at most this many times
_GL3_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL3_W = np.array([5.0, 8.0, 5.0]) / 9.0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


# --------------------------------------------------------------------------- path adapters


class BezierPath:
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

    def eval(self, ss: float | np.ndarray) -> np.ndarray:
        """Position [m]."""
        return self(ss, 0)

    def evald(self, ss: float | np.ndarray) -> np.ndarray:
        """First derivative [m]."""
        return self(ss, 1)

    def evaldd(self, ss: float | np.ndarray) -> np.ndarray:
        """Second derivative [m]."""
        return self(ss, 2)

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


class PolylinePath:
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

    def eval(self, ss: float | np.ndarray) -> np.ndarray:
        """Position [m]."""
        return self(ss, 0)

    def evald(self, ss: float | np.ndarray) -> np.ndarray:
        """Unit tangent."""
        return self(ss, 1)

    def evaldd(self, ss: float | np.ndarray) -> np.ndarray:
        """Zero."""
        return self(ss, 2)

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


def gridpoints(path: BezierPath | PolylinePath, n_per_segment: int = 20) -> np.ndarray:
    """TOPPRA gridpoints: ``n_per_segment`` equal intervals in every segment, joints included.

    Aligning the grid with the joints keeps every grid interval inside one segment, where the
    path is a single polynomial (its second derivative jumps at the joints).

    Parameters
    ----------
    path : BezierPath or PolylinePath
    n_per_segment : int
        Grid intervals per segment (>= 1).

    Returns
    -------
    numpy.ndarray
        Increasing path parameters, starting and ending exactly at ``path.path_interval``.
    """
    if int(n_per_segment) < 1:
        raise TimingError(f"n_per_segment must be >= 1, got {n_per_segment}")
    b = path.breakpoints
    n = int(n_per_segment)
    tau = np.arange(n) / n
    g = (b[:-1, None] + np.diff(b)[:, None] * tau[None, :]).ravel()
    g = np.append(g, b[-1])
    g[0], g[-1] = path.path_interval
    return g


# --------------------------------------------------------------------------- result


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A timed path, sampled uniformly in time.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], from 0 to ``duration``.
    x, y : numpy.ndarray
        Position of the reference point (rear axle) [m].
    yaw : numpy.ndarray
        Heading [rad], the path tangent's angle, unwrapped (continuous).
    v : numpy.ndarray
        Speed, the norm of the velocity [m/s].
    kappa : numpy.ndarray
        Signed path curvature [1/m] (0 on a polyline's straight pieces).
    s : numpy.ndarray
        Curve parameter at each sample (``curve(s)`` gives ``x, y``).
    duration : float
        Total time [s].
    curvature_violations : list of (float, float)
        ``(s, kappa)``: where the path's curvature exceeds ``robot.kappa_max``, sorted by
        ``s``: the peak of each offending Bezier segment, and with ``kappa = +-inf`` each
        polyline corner and each Bezier joint where the tangent direction jumps (not C1;
        the timing does not slow down there).
    limit_ratios : dict
        Largest value / limit on the TOPPRA grid for ``"speed"``, ``"lat_accel"``, ``"accel"``,
        ``"steering_rate"`` (within segments) and ``"steering_jump"`` (joint blends); only the
        limits the robot gives. Values up to 1 (plus round-off) mean the limit holds.
    solve_time : float
        Wall time [s] of grid refinement, constraint set-up and TOPPRA (not the import of
        toppra, ~0.5 to 1 s on first use, nor the sampling of the arrays).
    n_gridpoints : int
        Number of TOPPRA gridpoints.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    kappa: np.ndarray
    s: np.ndarray
    duration: float
    curvature_violations: list[tuple[float, float]] = field(default_factory=list)
    limit_ratios: dict[str, float] = field(default_factory=dict)
    solve_time: float = 0.0
    n_gridpoints: int = 0

    def speed_at_time(self, t: float | np.ndarray) -> np.ndarray:
        """Speed [m/s] at time(s) ``t`` [s] (linear interpolation; 0 outside the trajectory)."""
        return np.interp(t, self.t, self.v, left=0.0, right=0.0)

    def to_dict(self) -> dict[str, list[float]]:
        """``{"t", "x", "y", "yaw", "v", "kappa"}`` as lists (JSON-ready)."""
        return {k: getattr(self, k).tolist() for k in ("t", "x", "y", "yaw", "v", "kappa")}


# --------------------------------------------------------------------------- constraints


def _interval_segments(path: BezierPath | PolylinePath, grid: np.ndarray) -> np.ndarray:
    mid = 0.5 * (grid[:-1] + grid[1:])
    if isinstance(path, BezierPath):
        return np.minimum(np.floor(mid).astype(int), path.curve.n_segments - 1)
    return path.segment_of(mid)


def _interval_lengths(path: BezierPath | PolylinePath, grid: np.ndarray, seg: np.ndarray):
    d = np.diff(grid)
    s = 0.5 * (grid[:-1] + grid[1:])[:, None] + 0.5 * d[:, None] * _GL3_X[None, :]
    n = np.linalg.norm(path.eval_in_segment(s, seg[:, None], 1), axis=-1)
    return 0.5 * d * (n @ _GL3_W)


@dataclass
class _Limits:
    x_upper: np.ndarray  # (N+1,) bound on sdot^2
    zones: list[tuple[np.ndarray, float, float]]  # (interval mask, jump [rad], blend [m])
    corner_kappa: np.ndarray | None  # (N,) curvature used for lateral accel (polyline arcs)


def _pointwise_bounds(path, grid, seg, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Bound on ``x = sdot^2`` from speed, lateral accel and steering rate at 5 sub-samples of
    every grid interval, and ``|p'|`` there: two ``(N, 5)`` arrays."""
    L = robot.wheelbase
    s = grid[:-1, None] + np.diff(grid)[:, None] * _SUB[None, :]
    d1 = path.eval_in_segment(s, seg[:, None], 1)
    d2 = path.eval_in_segment(s, seg[:, None], 2)
    n = np.linalg.norm(d1, axis=-1)
    c = _cross(d1, d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(n > 0, robot.max_speed**2 / n**2, _BIG)
        # c = 0: straight (or a zero-length segment): no bound; n = 0 with c != 0: a cusp,
        # where the curvature is infinite and the robot must stop
        if robot.max_lat_accel is not None:
            lat = np.where(np.abs(c) > 0, robot.max_lat_accel * n / np.abs(c), _BIG)
            bound = np.minimum(bound, lat)
        if robot.max_steering_rate is not None and isinstance(path, BezierPath):
            kap = c / n**3
            dk = -3.0 * c * np.einsum("...i,...i->...", d1, d2) / n**5
            dd = L * dk / (1.0 + (L * kap) ** 2)
            sr = np.where(np.abs(dd) > 0, robot.max_steering_rate**2 / dd**2, _BIG)
            sr = np.where(np.abs(c) > 0, np.where(n > 0, sr, 0.0), _BIG)
            bound = np.minimum(bound, sr)
    return np.clip(np.nan_to_num(bound, nan=0.0, posinf=_BIG), 0.0, _BIG), n


def _refine(path, grid: np.ndarray, robot: Robot) -> np.ndarray:
    """Bisect the grid intervals (joints stay gridpoints) where the pointwise bound varies by
    more than ``_REFINE_RATIO`` (near short legs, sharp curvature peaks), up to
    ``_REFINE_LEVELS`` times."""
    if isinstance(path, PolylinePath):
        return grid
    for _ in range(_REFINE_LEVELS):
        g, _ = _pointwise_bounds(path, grid, _interval_segments(path, grid), robot)
        g = np.maximum(g, 1e-12)
        bad = g.max(axis=1) > _REFINE_RATIO * g.min(axis=1)
        if not bad.any():
            break
        grid = np.sort(np.concatenate([grid, 0.5 * (grid[:-1] + grid[1:])[bad]]))
    return grid


def _x_limits(path, grid, seg, robot: Robot, corners: str, blend: float) -> _Limits:
    """Upper bounds on ``x = sdot^2`` at the gridpoints from speed, lateral accel, steering rate."""
    L = robot.wheelbase
    g, n = _pointwise_bounds(path, grid, seg, robot)
    lengths = _interval_lengths(path, grid, seg)
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    zones: list[tuple[np.ndarray, float, float]] = []
    corner_kappa = None
    rate = robot.max_steering_rate

    def in_zone(a: float, b: float) -> np.ndarray:
        return (arc[1:] > a) & (arc[:-1] < b)

    if isinstance(path, BezierPath) and rate is not None:
        P = path.curve
        for k in range(1, P.n_segments):
            kl = float(P.curvature(k - 1e-12))
            kr = float(P.curvature(float(k)))
            jump = abs(math.atan(L * kr) - math.atan(L * kl)) if np.isfinite(kl + kr) else math.pi
            if jump < 1e-9:
                continue
            ak = float(np.interp(k, grid, arc))
            mask = in_zone(ak - 0.5 * blend, ak + 0.5 * blend)
            v_b = rate * blend / jump
            with np.errstate(divide="ignore"):
                g[mask] = np.minimum(g[mask], v_b**2 / n[mask] ** 2)
            zones.append((mask, jump, blend))
    if isinstance(path, PolylinePath):
        corner_kappa = np.zeros(len(seg))
        kmax = robot.kappa_max
        for a_k, theta in zip(path.breakpoints[1:-1], np.abs(path.turn_angles), strict=True):
            if theta < 1e-9 or corners != "arc":
                continue
            h = 0.5 * theta / kmax  # half the length of the minimum-radius arc
            mask = in_zone(a_k - h, a_k + h)
            corner_kappa[mask] = kmax
            if robot.max_lat_accel is not None:
                g[mask] = np.minimum(g[mask], robot.max_lat_accel / kmax)
            if rate is not None:
                mask_r = in_zone(a_k - h - 0.5 * blend, a_k + h + 0.5 * blend)
                g[mask_r] = np.minimum(g[mask_r], (rate * blend / robot.max_steering) ** 2)
                zones.append((mask_r, robot.max_steering, blend))
    # Near a zero-length leg (|p'| -> 0) g grows without bound; cap it on each interval at
    # _CAP x its smallest positive value there (only lowers bounds), so that the chord test
    # below is not ruined by one huge end value.
    pos = np.where(g > 0, g, np.inf).min(axis=1, keepdims=True)
    g = np.where(g > 0, np.minimum(g, _CAP * pos), 0.0)
    # x is linear in s on each interval (constant sddot): scale both end bounds of an interval
    # by r so that the chord r * (g0 (1 - tau) + g4 tau) stays below g at every sub-sample.
    chord = g[:, :1] * (1.0 - _SUB) + g[:, -1:] * _SUB
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(chord > 0, g / chord, 1.0).min(axis=1)
    r = np.clip(np.nan_to_num(r, nan=0.0), 0.0, 1.0)
    x_upper = np.empty(len(grid))
    x_upper[:-1] = r * g[:, 0]
    x_upper[-1] = r[-1] * g[-1, -1]
    x_upper[1:-1] = np.minimum(x_upper[1:-1], r[:-1] * g[:-1, -1])
    if isinstance(path, PolylinePath) and corners == "stop":
        idx = np.searchsorted(grid, path.breakpoints[1:-1])
        turning = np.abs(path.turn_angles) >= 1e-9
        x_upper[idx[turning]] = 0.0
    return _Limits(x_upper, zones, corner_kappa)


def _accel_coefficients(path, grid, seg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A = |p'|`` and ``B = p'.p''/|p'|`` at both ends of each interval (one-sided)."""
    ends = np.stack([grid[:-1], grid[1:]], axis=1)  # (N, 2)
    d1 = path.eval_in_segment(ends, seg[:, None], 1)
    d2 = path.eval_in_segment(ends, seg[:, None], 2)
    A = np.linalg.norm(d1, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        B = np.where(A > 0, np.einsum("...i,...i->...", d1, d2) / A, 0.0)
    return A, B, np.diff(grid)


def _toppra_constraints(x_upper: np.ndarray, accel: tuple | None, a_max: float | None):
    from toppra.constraint import DiscretizationType, LinearConstraint

    class PathVelocityBound(LinearConstraint):
        """``0 <= sdot^2 <= x_upper`` at each gridpoint (speed, lateral, steering-rate bounds)."""

        def __init__(self) -> None:
            super().__init__()
            self.dof = 2
            self._format_string = "    path-velocity bound from speed norm, lat. accel, rate\n"

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            if len(gridpoints) != len(x_upper):
                raise TimingError("gridpoints changed between set-up and solve")
            xb = np.stack([np.zeros_like(x_upper), x_upper], axis=1)
            return None, None, None, None, None, None, xb

    class TangentialAccel(LinearConstraint):
        """``|dv/dt| <= a_max`` at both ends of each interval with the interval's ``u``."""

        def __init__(self) -> None:
            super().__init__()
            self.dof = 2
            self.identical = True
            self.set_discretization_type(DiscretizationType.Interpolation)
            self._format_string = "    tangential acceleration bound\n"

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            A, B, d = accel
            N = len(d)
            a = np.zeros((N + 1, 2))
            b = np.zeros((N + 1, 2))
            a[:-1, 0], a[:-1, 1] = A[:, 0], A[:, 1] + 2.0 * d * B[:, 1]
            b[:-1, 0], b[:-1, 1] = B[:, 0], B[:, 1]
            a[-1], b[-1] = A[-1, 1], B[-1, 1]
            F = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
            g = np.full(4, float(a_max))
            return a, b, np.zeros((N + 1, 2)), F, g, None, None

    out = [PathVelocityBound()]
    if accel is not None:
        out.append(TangentialAccel())
    return out


# --------------------------------------------------------------------------- main entry


def time_parameterize(
    curve: BezierCurve | Polyline,
    robot: Robot,
    n_per_segment: int = 20,
    dt: float = 0.01,
    corners: Literal["arc", "stop"] = "arc",
    blend_length: float | None = None,
) -> Trajectory:
    """Time-optimal speed profile along ``curve`` under ``robot``'s limits (TOPPRA).

    The robot starts and ends at rest. The limits used are ``robot.max_speed`` (on the norm of
    the velocity) and, when given, ``max_accel`` (longitudinal), ``max_lat_accel`` and
    ``max_steering_rate``. The steering-angle limit is geometric: where the curvature exceeds
    ``robot.kappa_max`` it is reported in ``curvature_violations``, not fixed.

    Parameters
    ----------
    curve : BezierCurve or Polyline
        The path; a polyline is timed by arc length.
    robot : Robot
    n_per_segment : int
        TOPPRA grid intervals per segment (>= 1); the grid is aligned with the joints.
    dt : float
        Sampling period of the returned arrays [s].
    corners : {"arc", "stop"}
        Polyline corners: a minimum-radius arc (default) or a stop at each vertex.
    blend_length : float, optional
        Travel [m] over which a steering jump (curvature jump at a joint, or entering a
        polyline corner arc) is spread when ``max_steering_rate`` is given; default the
        wheelbase.

    Returns
    -------
    Trajectory

    Raises
    ------
    TimingError
        On invalid parameters, or when TOPPRA finds no parameterisation.
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise TimingError(f"dt must be a positive number of seconds, got {dt}")
    if corners not in ("arc", "stop"):
        raise TimingError(f"corners must be 'arc' or 'stop', got {corners!r}")
    blend = robot.wheelbase if blend_length is None else float(blend_length)
    if not blend > 0:
        raise TimingError(f"blend_length must be > 0 [m], got {blend_length}")
    path = toppra_path(curve)
    try:
        import toppra.algorithm as ta
    except ImportError as e:  # pragma: no cover - toppra is a dependency
        raise TimingError(f"toppra is not importable: {e}") from e
    t0 = time.perf_counter()
    grid = _refine(path, gridpoints(path, n_per_segment), robot)
    seg = _interval_segments(path, grid)
    lim = _x_limits(path, grid, seg, robot, corners, blend)
    accel = _accel_coefficients(path, grid, seg)
    try:
        constraints = _toppra_constraints(
            lim.x_upper, accel if robot.max_accel is not None else None, robot.max_accel
        )
        instance = ta.TOPPRA(
            constraints,
            path,
            gridpoints=grid,
            solver_wrapper="seidel",
            parametrizer="ParametrizeConstAccel",
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            out = instance.compute_trajectory(0.0, 0.0)
    except TimingError:
        raise
    except Exception as e:  # toppra raises assorted types; none may leak
        raise TimingError(f"TOPPRA failed on a {len(grid)}-point grid: {e}") from e
    if out is None:
        code = instance.problem_data.return_code
        raise TimingError(
            f"TOPPRA found no time-parameterisation (return code {code}) on a {len(grid)}-point"
            " grid; the limits may be inconsistent, e.g. a zero speed bound along an interval"
        )
    sd = np.asarray(instance.problem_data.sd_vec, dtype=float)
    solve_time = time.perf_counter() - t0
    if np.any(sd[:-1] + sd[1:] <= 0):
        i = int(np.flatnonzero(sd[:-1] + sd[1:] <= 0)[0])
        raise TimingError(
            f"the robot would have to stay at rest on the interval s in [{grid[i]:.4g}, "
            f"{grid[i + 1]:.4g}] (zero speed bound at both ends): no finite duration"
        )
    ratios = _limit_ratios(path, grid, seg, sd, robot, lim, accel)
    return _sample(path, curve, grid, sd, dt, robot, ratios, solve_time)


def _limit_ratios(path, grid, seg, sd, robot: Robot, lim: _Limits, accel) -> dict[str, float]:
    """Largest value / limit on the grid (both one-sided values at joints)."""
    A, B, d = accel
    x = sd**2
    xe = np.stack([x[:-1], x[1:]], axis=1)  # (N, 2) at interval ends
    speed = A * np.sqrt(xe)
    ratios = {"speed": float(speed.max() / robot.max_speed)}
    ends = np.stack([grid[:-1], grid[1:]], axis=1)
    d1 = path.eval_in_segment(ends, seg[:, None], 1)
    d2 = path.eval_in_segment(ends, seg[:, None], 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kap = np.nan_to_num(_cross(d1, d2) / A**3)
    if lim.corner_kappa is not None:
        kap = np.maximum(np.abs(kap), lim.corner_kappa[:, None])
    if robot.max_lat_accel is not None:
        ratios["lat_accel"] = float((speed**2 * np.abs(kap)).max() / robot.max_lat_accel)
    if robot.max_accel is not None:
        u = (x[1:] - x[:-1]) / (2.0 * d)
        a_t = A * u[:, None] + B * xe
        ratios["accel"] = float(np.abs(a_t).max() / robot.max_accel)
    if robot.max_steering_rate is not None:
        dt_i = 2.0 * d / (sd[:-1] + sd[1:])
        delta = np.arctan(robot.wheelbase * kap)
        if isinstance(path, BezierPath):
            rate = np.abs(delta[:, 1] - delta[:, 0]) / dt_i
            ratios["steering_rate"] = float(rate.max() / robot.max_steering_rate)
        jump = 0.0
        for mask, j, blend in lim.zones:
            v_zone = float(speed[mask].max())
            jump = max(jump, j * v_zone / (robot.max_steering_rate * blend))
        ratios["steering_jump"] = jump
    return ratios


def _heading_jumps(P: np.ndarray) -> list[tuple[float, float]]:
    """Joints where the tangent direction jumps (a curve that is not C1): ``(s, +-inf)``."""
    scale = max(float(np.abs(P).max()), 1.0) * 1e-12

    def first(*vs: np.ndarray) -> np.ndarray | None:
        return next((v for v in vs if np.linalg.norm(v) > scale), None)

    out = []
    prev = None  # end tangent of the last segment of non-zero length
    for i, (P0, P1, P2) in enumerate(P):
        start, end = first(P1 - P0, P2 - P0), first(P2 - P1, P2 - P0)
        if start is None or end is None:
            continue
        if prev is not None:
            ang = math.atan2(float(_cross(prev, start)), float(np.dot(prev, start)))
            if abs(ang) > 1e-6:
                out.append((float(i), math.copysign(math.inf, ang)))
        prev = end
    return out


def _curvature_violations(path, curve, robot: Robot) -> list[tuple[float, float]]:
    kmax = robot.kappa_max
    out: list[tuple[float, float]] = []
    if isinstance(path, BezierPath):
        P = curve.control_points
        a = P[:, 1] - P[:, 0]
        dd = P[:, 2] - 2 * P[:, 1] + P[:, 0]
        den = np.einsum("ij,ij->i", dd, dd)
        with np.errstate(divide="ignore", invalid="ignore"):
            tpk = np.where(den > 1e-300, -np.einsum("ij,ij->i", a, dd) / den, 0.0)
        s_pk = np.arange(len(P)) + np.clip(tpk, 0.0, 1.0)
        d1 = path.eval_in_segment(s_pk, np.arange(len(P)), 1)
        d2 = path.eval_in_segment(s_pk, np.arange(len(P)), 2)
        n = np.linalg.norm(d1, axis=1)
        c = _cross(d1, d2)
        with np.errstate(divide="ignore", invalid="ignore"):
            k_pk = np.where(n > 0, c / n**3, np.sign(c) * np.inf)
        for s, k in zip(s_pk, k_pk, strict=True):
            if abs(k) > kmax * (1 + 1e-9):
                out.append((float(s), float(k)))
        out.extend(_heading_jumps(P))
        out.sort()
    else:
        idx = path._index[1:-1]
        for s, th in zip(idx, path.turn_angles, strict=True):
            if abs(th) >= 1e-9:
                out.append((float(s), math.copysign(math.inf, th)))
    return out


def _heading(path, s, seg, d1, n) -> np.ndarray:
    """Tangent angle [rad]; where ``|p'|`` (nearly) vanishes, the direction of a short chord
    inside the segment (the limit direction); on a zero-length piece, the previous heading."""
    yaw = np.arctan2(d1[:, 1], d1[:, 0])
    small = n <= 1e-7 * max(float(n.max()), 1e-300)
    if not small.any():
        return yaw
    if isinstance(path, BezierPath):
        lo = np.maximum(s[small] - 1e-4, seg[small])
        hi = np.minimum(s[small] + 1e-4, seg[small] + 1)
        ch = path.eval_in_segment(hi, seg[small], 0) - path.eval_in_segment(lo, seg[small], 0)
        yaw[small] = np.arctan2(ch[:, 1], ch[:, 0])
        nc = np.linalg.norm(ch, axis=1)
        still = np.zeros(len(n), dtype=bool)
        still[np.flatnonzero(small)[nc <= 1e-12 * max(float(n.max()), 1e-300)]] = True
    else:
        still = small
    if still.any() and not still.all():
        idx = np.arange(len(n))
        last = np.maximum.accumulate(np.where(still, 0, idx))
        first = int(np.flatnonzero(~still)[0])
        yaw = yaw[np.where(still & (idx < first), first, last)]
    return yaw


def _sample(path, curve, grid, sd, dt, robot, ratios, solve_time) -> Trajectory:
    x = sd**2
    d = np.diff(grid)
    u = (x[1:] - x[:-1]) / (2.0 * d)
    ts = np.concatenate([[0.0], np.cumsum(2.0 * d / (sd[:-1] + sd[1:]))])
    T = float(ts[-1])
    t = np.arange(0.0, T, dt)
    if T - t[-1] > 1e-9 * max(T, 1.0):
        t = np.append(t, T)
    else:
        t[-1] = T
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(d) - 1)
    tau = t - ts[i]
    sdot = np.maximum(sd[i] + u[i] * tau, 0.0)
    s = np.clip(grid[i] + sd[i] * tau + 0.5 * u[i] * tau**2, grid[i], grid[i + 1])
    seg = _interval_segments(path, grid)[i]
    p = path.eval_in_segment(s, seg, 0)
    d1 = path.eval_in_segment(s, seg, 1)
    d2 = path.eval_in_segment(s, seg, 2)
    n = np.linalg.norm(d1, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.nan_to_num(_cross(d1, d2) / n**3, nan=0.0)
    yaw = np.unwrap(_heading(path, s, seg, d1, n))
    return Trajectory(
        t=t,
        x=p[:, 0].copy(),
        y=p[:, 1].copy(),
        yaw=yaw,
        v=n * sdot,
        kappa=kappa,
        s=path.to_curve_param(s),
        duration=T,
        curvature_violations=_curvature_violations(path, curve, robot),
        limit_ratios=ratios,
        solve_time=solve_time,
        n_gridpoints=len(grid),
    )
