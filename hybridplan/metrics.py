"""Path-following metrics: how far a driven path strays from the planned curve, and more.

:func:`distance_to_curve` is the true Euclidean distance to the curve, not to its nearest
sample: exact point-segment distances for a polyline; for each quadratic Bezier segment the
stationary points of the squared distance (roots of a cubic in the local parameter) are
bracketed on a 16-interval grid and refined by safeguarded Newton steps, and compared with the
segment's end points.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .curves import BezierCurve, Polyline
from .errors import HybridPlanError
from .tracking.pure_pursuit import path_heading
from .world import Robot

if TYPE_CHECKING:
    from .tracking.pure_pursuit import Tracking

__all__ = ["distance_to_curve", "tracking_metrics", "METRIC_KEYS"]

#: The keys of :func:`tracking_metrics`, in order.
METRIC_KEYS = (
    "execution_time",
    "max_deviation",
    "mean_deviation",
    "max_driven_curvature",
    "steering_saturation",
    "final_position_error",
    "final_heading_error",
    "min_footprint_clearance",
    "reached_goal",
    "timed_out",
)

_N_BRACKET = 16  # sub-intervals per Bezier segment for bracketing the stationary points
_CHUNK = 200_000  # (point, segment) pairs per block


def _polyline_distance(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    A, B = P[:-1], P[1:]
    AB = B - A
    ll = np.einsum("ij,ij->i", AB, AB)
    out = np.empty(len(X))
    step = max(1, _CHUNK // max(len(A), 1))
    for k in range(0, len(X), step):
        x = X[k : k + step, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(ll > 0, np.einsum("nmj,mj->nm", x - A, AB) / ll, 0.0)
        t = np.clip(t, 0.0, 1.0)
        q = A + t[..., None] * AB
        out[k : k + step] = np.sqrt(np.min(np.sum((x - q) ** 2, axis=-1), axis=1))
    return out


def _bezier_distance(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    # B(t) = P0 + 2 t a + t^2 d, and g(t) = (B(t) - x).B'(t) / 2 = c3 t^3 + c2 t^2 + c1 t + c0
    a = P[:, 1] - P[:, 0]
    d = P[:, 2] - 2.0 * P[:, 1] + P[:, 0]
    c3 = np.einsum("ij,ij->i", d, d)
    c2 = 3.0 * np.einsum("ij,ij->i", a, d)
    c1a = 2.0 * np.einsum("ij,ij->i", a, a)
    tg = np.linspace(0.0, 1.0, _N_BRACKET + 1)
    M = len(P)
    out = np.empty(len(X))
    step = max(1, _CHUNK // (M * (_N_BRACKET + 1)))
    for k in range(0, len(X), step):
        x = X[k : k + step]
        w = P[None, :, 0, :] - x[:, None, :]  # (n, M, 2): P0 - x
        c1 = c1a + np.einsum("nmj,mj->nm", w, d)
        c0 = np.einsum("nmj,mj->nm", w, a)
        # squared distance and g on the bracketing grid: (n, M, 17)
        q = w[..., None, :] + 2.0 * tg[:, None] * a[:, None, :] + (tg**2)[:, None] * d[:, None, :]
        best = np.sum(q**2, axis=-1).min(axis=2)
        tt = tg[None, None, :]
        gv = ((c3[:, None] * tt + c2[:, None]) * tt + c1[..., None]) * tt + c0[..., None]
        # a local minimum of the squared distance lies where g changes sign from - to +
        ni, mi, ji = np.nonzero((gv[..., :-1] < 0) & (gv[..., 1:] >= 0))
        if len(ni):
            C3, C2, C1, C0 = c3[mi], c2[mi], c1[ni, mi], c0[ni, mi]
            lo, hi = tg[ji], tg[ji + 1]
            t = 0.5 * (lo + hi)
            for _ in range(40):  # safeguarded Newton (bisection when a step leaves the bracket)
                gt = ((C3 * t + C2) * t + C1) * t + C0
                neg = gt < 0
                lo = np.where(neg, t, lo)
                hi = np.where(neg, hi, t)
                slope = (3.0 * C3 * t + 2.0 * C2) * t + C1
                with np.errstate(divide="ignore", invalid="ignore"):
                    tn = t - gt / slope
                t_new = np.where((slope > 0) & (tn > lo) & (tn < hi), tn, 0.5 * (lo + hi))
                done = np.max(np.abs(t_new - t)) < 1e-15
                t = t_new
                if done:
                    break
            r = w[ni, mi] + 2.0 * t[:, None] * a[mi] + (t**2)[:, None] * d[mi]
            np.minimum.at(best, (ni, mi), np.sum(r**2, axis=1))
        out[k : k + step] = np.sqrt(best.min(axis=1))
    return out


def distance_to_curve(curve: BezierCurve | Polyline, points: np.ndarray) -> np.ndarray:
    """Euclidean distance [m] from each point to the curve.

    Parameters
    ----------
    curve : BezierCurve or Polyline
    points : numpy.ndarray
        ``(N, 2)`` [m] (or ``(N, k >= 2)``: the first two columns are used, e.g. poses).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` distances [m], accurate to ~1e-12 m relative to the path size.
    """
    X = np.asarray(points, dtype=float)
    X = X.reshape(1, -1) if X.ndim == 1 else X
    if X.ndim != 2 or X.shape[1] < 2:
        raise HybridPlanError(f"points must have shape (N, 2), got {np.shape(points)}")
    X = X[:, :2]
    if len(X) == 0:
        return np.zeros(0)
    if isinstance(curve, Polyline):
        return _polyline_distance(curve.points, X)
    if isinstance(curve, BezierCurve):
        return _bezier_distance(curve.control_points, X)
    raise HybridPlanError(f"expected a BezierCurve or Polyline, got {type(curve).__name__}")


def tracking_metrics(
    curve: BezierCurve | Polyline,
    tracking: Tracking,
    robot: Robot,
    clearance_fn: Callable[[np.ndarray], np.ndarray] | None = None,
) -> dict[str, Any]:
    """Metrics of a pure-pursuit run against the planned curve (the paper's Table II and more).

    Parameters
    ----------
    curve : BezierCurve or Polyline
        The planned path.
    tracking : Tracking
        The run (:func:`hybridplan.tracking.pure_pursuit.track`).
    robot : Robot
        For the wheelbase and the steering limit.
    clearance_fn : callable, optional
        ``clearance_fn(poses (N, 3)) -> (N,)`` signed footprint clearances [m], e.g.
        ``FootprintChecker(world).clearances``.

    Returns
    -------
    dict
        ``execution_time`` [s]: time of the last sample; ``max_deviation``,
        ``mean_deviation`` [m]: distance of the driven positions from the curve (mean over
        the samples, i.e. over time); ``max_driven_curvature`` [1/m]: largest
        ``|tan(steer)| / L``; ``steering_saturation``: share of the time with ``|steer|`` at
        the limit; ``final_position_error`` [m]: distance to the curve's end;
        ``final_heading_error`` [rad]: ``|yaw - end tangent|`` wrapped to [0, pi];
        ``min_footprint_clearance`` [m] or None without ``clearance_fn``; ``reached_goal``,
        ``timed_out`` (bool).
    """
    P = np.column_stack([tracking.x, tracking.y])
    dev = distance_to_curve(curve, P)
    steer = np.asarray(tracking.steer, dtype=float)
    dts = np.diff(tracking.t)
    applied = steer[:-1] if len(steer) > 1 else steer
    at_limit = np.abs(applied) >= robot.max_steering * (1.0 - 1e-9)
    if len(dts) and dts.sum() > 0:
        saturation = float(np.sum(dts * at_limit) / dts.sum())
    else:
        saturation = 0.0
    end = curve(curve.s_max)
    heading_err = abs(
        math.remainder(float(tracking.yaw[-1]) - path_heading(curve, curve.s_max), math.tau)
    )
    clearance = None
    if clearance_fn is not None:
        clearance = float(np.min(clearance_fn(tracking.poses)))
    out = {
        "execution_time": float(tracking.t[-1]),
        "max_deviation": float(dev.max()),
        "mean_deviation": float(dev.mean()),
        "max_driven_curvature": float(np.max(np.abs(np.tan(applied))) / robot.wheelbase),
        "steering_saturation": saturation,
        "final_position_error": float(np.linalg.norm(P[-1] - end)),
        "final_heading_error": heading_err,
        "min_footprint_clearance": clearance,
        "reached_goal": bool(tracking.reached_goal),
        "timed_out": bool(tracking.timed_out),
    }
    return {k: out[k] for k in METRIC_KEYS}
