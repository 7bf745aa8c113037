"""The robot's limits as TOPPRA constraints, and the bounds they are built from.

With ``x = sdot^2`` and ``u = sddot``:

* speed ``|p'(s)| sdot <= v_max`` (a bound on the norm, not per axis):
  ``x <= v_max^2 / |p'|^2``;
* lateral acceleration ``v^2 |kappa| <= a_lat``: ``x <= a_lat / (|p'|^2 |kappa|)``;
* steering rate ``|d delta / dt| <= rate`` with ``delta = atan(L kappa)``:
  ``x <= rate^2 / (d delta / ds)^2``;
* longitudinal (tangential) acceleration ``|dv/dt| = | |p'| u + (p'.p''/|p'|) x | <= a_max``,
  imposed at both ends of every grid interval (TOPPRA's interpolation scheme).

The three ``x`` bounds are evaluated at 5 points of every grid interval
(:func:`pointwise_bounds`). The output is constant-acceleration (``x`` linear in ``s`` between
gridpoints), so both end bounds of an interval are scaled down until the straight line between
them stays below the bound at the 5 points (:func:`x_limits`): the limits then hold between
gridpoints too, not only at them (to ~1e-5 relative near extreme curvature peaks). Intervals
across which the bound varies by more than 1.5x (short legs, sharp peaks, as in QP output) are
bisected first, up to 6 times (:func:`refine_grid`); the joints always stay gridpoints.

A C1 quadratic spline has a curvature jump at every joint, which no finite steering rate can
follow. With a steering-rate limit the jump ``J`` is assumed to be spread over ``blend``
metres of travel centred on the joint: there the speed is kept below ``rate * blend / J``.

A polyline corner (a finite turn at a vertex) is, with ``corners="arc"``, a minimum-radius arc
``1 / kappa_max`` centred on the vertex, where the lateral-acceleration (and steering-rate)
limits apply; with ``corners="stop"`` the speed bound at the vertex is zero.

The toppra constraint objects (:func:`toppra_constraints`) are built on demand, so that this
module does not import toppra.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import TimingError
from ..world.model import Robot
from .paths import BezierPath, PolylinePath, _cross, interval_lengths, interval_segments

__all__ = [
    "Limits",
    "accel_coefficients",
    "pointwise_bounds",
    "refine_grid",
    "toppra_constraints",
    "x_limits",
]

_SUB = np.linspace(0.0, 1.0, 5)  # sub-samples of a grid interval for the x bounds
_BIG = 1e8  # "no bound" on x = sdot^2
_CAP = 4.0  # largest ratio of x bounds within one grid interval
_REFINE_RATIO = 1.5  # grid intervals where the x bound varies more are bisected ...
_REFINE_LEVELS = 6  # ... at most this many times


@dataclass
class Limits:
    """Bounds on ``x = sdot^2`` at the gridpoints, and what :func:`x_limits` derived them from.

    Attributes
    ----------
    x_upper : numpy.ndarray
        Upper bound on ``sdot^2`` at each gridpoint, shape (N+1,).
    zones : list of (numpy.ndarray, float, float)
        Steering-jump zones ``(interval mask (N,), jump [rad], blend [m])``: the grid intervals
        where a jump in steering angle is spread over ``blend`` metres of travel.
    corner_kappa : numpy.ndarray or None
        Curvature [1/m] assumed on each grid interval for the lateral acceleration, shape (N,):
        ``kappa_max`` on a polyline's corner arcs, 0 elsewhere; None for a Bezier curve.
    """

    x_upper: np.ndarray  # (N+1,) bound on sdot^2
    zones: list[tuple[np.ndarray, float, float]]  # (interval mask, jump [rad], blend [m])
    corner_kappa: np.ndarray | None  # (N,) curvature used for lateral accel (polyline arcs)


def pointwise_bounds(
    path: BezierPath | PolylinePath, grid: np.ndarray, seg: np.ndarray, robot: Robot
) -> tuple[np.ndarray, np.ndarray]:
    """Bound on ``x = sdot^2`` from speed, lateral accel and steering rate at 5 sub-samples of
    every grid interval, and ``|p'|`` there.

    Parameters
    ----------
    path : BezierPath or PolylinePath
    grid : numpy.ndarray
        Increasing gridpoints, shape (N+1,).
    seg : numpy.ndarray
        Segment of each interval, shape (N,), from
        :func:`~hybridplan.timing.paths.interval_segments`.
    robot : Robot
        Gives ``max_speed`` and, when set, ``max_lat_accel`` and ``max_steering_rate`` (the
        latter only on a Bezier curve; a polyline is straight between its vertices).

    Returns
    -------
    bound : numpy.ndarray
        Bound on ``x`` [(path parameter / s)^2], shape (N, 5), in ``[0, 1e8]`` (1e8: none);
        0 at a cusp (``|p'| = 0`` with non-zero curvature), where the robot must stop.
    speed_factor : numpy.ndarray
        ``|p'|`` at the same points, shape (N, 5).
    """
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
            if path.curve.degree > 2:  # c = B' x B'' varies: d kappa / dt gains c' / n^3
                dk = dk + _cross(d1, path.eval_in_segment(s, seg[:, None], 3)) / n**3
            dd = L * dk / (1.0 + (L * kap) ** 2)
            sr = np.where(np.abs(dd) > 0, robot.max_steering_rate**2 / dd**2, _BIG)
            sr = np.where(np.abs(c) > 0, np.where(n > 0, sr, 0.0), _BIG)
            bound = np.minimum(bound, sr)
    return np.clip(np.nan_to_num(bound, nan=0.0, posinf=_BIG), 0.0, _BIG), n


def refine_grid(path: BezierPath | PolylinePath, grid: np.ndarray, robot: Robot) -> np.ndarray:
    """Bisect the grid intervals where the pointwise bound on ``x`` varies too much.

    An interval is bisected while its largest :func:`pointwise_bounds` value exceeds 1.5 times
    its smallest (near short legs, sharp curvature peaks), up to 6 times; the joints stay
    gridpoints. A polyline's grid is returned unchanged (its bounds are constant per piece).

    Parameters
    ----------
    path : BezierPath or PolylinePath
    grid : numpy.ndarray
        Increasing gridpoints, shape (N+1,), e.g. from
        :func:`~hybridplan.timing.paths.gridpoints`.
    robot : Robot

    Returns
    -------
    numpy.ndarray
        The refined grid: increasing, containing every point of ``grid``.
    """
    if isinstance(path, PolylinePath):
        return grid
    for _ in range(_REFINE_LEVELS):
        g, _ = pointwise_bounds(path, grid, interval_segments(path, grid), robot)
        g = np.maximum(g, 1e-12)
        bad = g.max(axis=1) > _REFINE_RATIO * g.min(axis=1)
        if not bad.any():
            break
        grid = np.sort(np.concatenate([grid, 0.5 * (grid[:-1] + grid[1:])[bad]]))
    return grid


def x_limits(
    path: BezierPath | PolylinePath,
    grid: np.ndarray,
    seg: np.ndarray,
    robot: Robot,
    corners: str,
    blend: float,
) -> Limits:
    """Upper bounds on ``x = sdot^2`` at the gridpoints from speed, lateral accel, steering rate.

    The pointwise bounds are lowered in the steering-jump zones (Bezier joints, entries of
    polyline corner arcs) and on corner arcs, then scaled so that the linear interpolation of
    ``x`` between gridpoints stays below them at every sub-sample.

    Parameters
    ----------
    path : BezierPath or PolylinePath
    grid : numpy.ndarray
        Increasing gridpoints, shape (N+1,).
    seg : numpy.ndarray
        Segment of each interval, shape (N,).
    robot : Robot
    corners : {"arc", "stop"}
        Polyline corners: a minimum-radius arc or a stop at each vertex.
    blend : float
        Travel [m] over which a steering jump is spread (used with ``max_steering_rate``).

    Returns
    -------
    Limits
    """
    L = robot.wheelbase
    g, n = pointwise_bounds(path, grid, seg, robot)
    lengths = interval_lengths(path, grid, seg)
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
    return Limits(x_upper, zones, corner_kappa)


def accel_coefficients(
    path: BezierPath | PolylinePath, grid: np.ndarray, seg: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients of the tangential acceleration ``dv/dt = A u + B x`` at both interval ends.

    Parameters
    ----------
    path : BezierPath or PolylinePath
    grid : numpy.ndarray
        Increasing gridpoints, shape (N+1,).
    seg : numpy.ndarray
        Segment of each interval, shape (N,); the values at a joint are one-sided.

    Returns
    -------
    A : numpy.ndarray
        ``|p'|`` at the start and end of each interval, shape (N, 2).
    B : numpy.ndarray
        ``p'.p'' / |p'|`` there, shape (N, 2) (0 where ``|p'| = 0``).
    d : numpy.ndarray
        Interval widths in the path parameter, shape (N,).
    """
    ends = np.stack([grid[:-1], grid[1:]], axis=1)  # (N, 2)
    d1 = path.eval_in_segment(ends, seg[:, None], 1)
    d2 = path.eval_in_segment(ends, seg[:, None], 2)
    A = np.linalg.norm(d1, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        B = np.where(A > 0, np.einsum("...i,...i->...", d1, d2) / A, 0.0)
    return A, B, np.diff(grid)


def toppra_constraints(x_upper: np.ndarray, accel: tuple | None, a_max: float | None) -> list:
    """The toppra constraint objects: the path-velocity bound and, optionally, the tangential
    acceleration bound (imports toppra).

    Parameters
    ----------
    x_upper : numpy.ndarray
        Upper bound on ``sdot^2`` at each gridpoint, shape (N+1,) (:attr:`Limits.x_upper`).
    accel : tuple of numpy.ndarray, optional
        ``(A, B, d)`` from :func:`accel_coefficients`; None for no acceleration limit.
    a_max : float, optional
        Longitudinal acceleration limit [m/s^2], used with ``accel``.

    Returns
    -------
    list of toppra.constraint.LinearConstraint
        A ``PathVelocityBound`` and, when ``accel`` is given, a ``TangentialAccel``.

    Raises
    ------
    TimingError
        From the velocity bound, when toppra's gridpoints are not the ones ``x_upper`` was
        computed on.
    """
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
