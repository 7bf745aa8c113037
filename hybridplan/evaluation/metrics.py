"""Path-following metrics: how far a driven path strays from the planned curve, and more.

:func:`distance_to_curve` is the true Euclidean distance to the curve, not to its nearest
sample: exact point-segment distances for a polyline; for each quadratic Bezier segment the
stationary points of the squared distance (roots of a cubic in the local parameter) are
bracketed on a 16-interval grid and refined by safeguarded Newton steps, and compared with the
segment's end points. Only the segments that can hold a point's nearest curve point are
evaluated (a convex-hull lower bound against the nearest joint: exact, 4 times faster).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from itertools import chain
from typing import TYPE_CHECKING, Any

import numpy as np

from ..curves import BezierCurve, Polyline, bezier_points
from ..errors import HybridPlanError
from ..tracking.pure_pursuit import body_heading
from ..world.model import Robot

if TYPE_CHECKING:
    from ..tracking.pure_pursuit import Tracking

__all__ = [
    "distance_to_curve",
    "tracking_metrics",
    "smoothness_metrics",
    "METRIC_KEYS",
    "SMOOTHNESS_KEYS",
]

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

#: The keys of :func:`smoothness_metrics`, in order.
SMOOTHNESS_KEYS = (
    "kappa_sign_changes_per_10m",
    "max_kappa_jump",
    "mean_kappa_jump",
    "integral_kappa2",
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


def _bezier_candidates(P: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point, segment) pairs that can hold a point's nearest curve point, sorted by point
    then segment.

    A segment lies in the disc around the mean of its control points through the farthest of
    them (convex hull property), so ``|x - c| - r`` bounds its distance from below; the joints
    and the end lie on the curve, so the nearest of them bounds the distance from above. Only
    the segments whose lower bound does not exceed that are kept: the answer is unchanged.
    Both searches use k-d trees (the nearest joint; the discs' centres within the upper bound
    plus the largest radius), so the cost grows as ``N log M``, not ``N M``.
    """
    from scipy.spatial import cKDTree

    cen = P.mean(axis=1)
    rad = np.max(np.linalg.norm(P - cen[:, None, :], axis=2), axis=1)
    on = np.vstack([P[:, 0], P[-1:, -1]])  # points of the curve
    _, k = cKDTree(on).query(X)
    ub = np.sqrt(np.sum((X - on[k]) ** 2, axis=-1))
    bound = ub * (1 + 1e-12) + 1e-12
    reach = bound + float(rad.max()) * (1 + 1e-9) + 1e-9
    lists = cKDTree(cen).query_ball_point(X, reach, return_sorted=True)
    counts = np.fromiter(map(len, lists), dtype=np.intp, count=len(lists))
    mi = np.fromiter(chain.from_iterable(lists), dtype=np.intp, count=int(counts.sum()))
    ni = np.repeat(np.arange(len(X)), counts)
    lb = np.linalg.norm(X[ni] - cen[mi], axis=-1) - rad[mi]
    keep = lb <= bound[ni]
    return ni[keep], mi[keep]


def _bezier_distance_n(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Distances of ``X`` to degree-n segments ``P``: the nearest of 65 samples of each
    candidate segment, refined by a golden-section search on its two neighbouring intervals
    (accurate to ~1e-10 m when the nearest point is unique in that bracket)."""
    NI, MI = _bezier_candidates(P, X)
    out = np.full(len(X), np.inf)
    tg = np.linspace(0.0, 1.0, 65)
    g = (np.sqrt(5.0) - 1.0) / 2.0
    step = max(1, _CHUNK // len(tg))
    for k in range(0, len(NI), step):
        ni, mi = NI[k : k + step], MI[k : k + step]
        Q, x = P[mi], X[ni]

        def dist(t, Q=Q, x=x):
            return np.linalg.norm(bezier_points(Q[:, None], t, 0) - x[:, None], axis=-1)

        d = dist(np.broadcast_to(tg, (len(mi), len(tg))))
        j = np.argmin(d, axis=1)
        lo, hi = tg[np.maximum(j - 1, 0)], tg[np.minimum(j + 1, len(tg) - 1)]
        for _ in range(48):
            ab = np.column_stack([hi - g * (hi - lo), lo + g * (hi - lo)])
            dd = dist(ab)
            left = dd[:, 0] < dd[:, 1]
            lo, hi = np.where(left, lo, ab[:, 0]), np.where(left, ab[:, 1], hi)
        best = np.minimum(d.min(axis=1), dist((0.5 * (lo + hi))[:, None])[:, 0])
        np.minimum.at(out, ni, best)
    return out


def _bezier_distance(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    if P.shape[1] != 3:
        return _bezier_distance_n(P, X)
    # B(t) = P0 + 2 t a + t^2 d, and g(t) = (B(t) - x).B'(t) / 2 = c3 t^3 + c2 t^2 + c1 t + c0
    a = P[:, 1] - P[:, 0]
    d = P[:, 2] - 2.0 * P[:, 1] + P[:, 0]
    c3 = np.einsum("ij,ij->i", d, d)
    c2 = 3.0 * np.einsum("ij,ij->i", a, d)
    c1a = 2.0 * np.einsum("ij,ij->i", a, a)
    tg = np.linspace(0.0, 1.0, _N_BRACKET + 1)
    tg2, tgs = 2.0 * tg, tg**2
    out = np.full(len(X), np.inf)
    NI, MI = _bezier_candidates(P, X)
    step = max(1, _CHUNK // (_N_BRACKET + 1))
    for k in range(0, len(NI), step):
        ni, mi = NI[k : k + step], MI[k : k + step]
        w = P[mi, 0] - X[ni]  # (K, 2): P0 - x
        c1 = c1a[mi] + np.einsum("kj,kj->k", w, d[mi])
        c0 = np.einsum("kj,kj->k", w, a[mi])
        # squared distance and g on the bracketing grid: (K, 17), one coordinate at a time
        # (w + 2 t a + t^2 d, then the sum of the squares, as on (K, 17, 2) arrays)
        am, dm = a[mi], d[mi]
        qx = w[:, :1] + tg2[None, :] * am[:, :1] + tgs[None, :] * dm[:, :1]
        qy = w[:, 1:] + tg2[None, :] * am[:, 1:] + tgs[None, :] * dm[:, 1:]
        best = (qx * qx + qy * qy).min(axis=1)
        tt = tg[None, :]
        C3, C2 = c3[mi][:, None], c2[mi][:, None]
        gv = ((C3 * tt + C2) * tt + c1[:, None]) * tt + c0[:, None]
        # a local minimum of the squared distance lies where g changes sign from - to +
        pi, ji = np.nonzero((gv[:, :-1] < 0) & (gv[:, 1:] >= 0))
        if len(pi):
            C3, C2, C1, C0 = c3[mi[pi]], c2[mi[pi]], c1[pi], c0[pi]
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
            r = w[pi] + 2.0 * t[:, None] * am[pi] + (t**2)[:, None] * dm[pi]
            np.minimum.at(best, pi, np.sum(r**2, axis=1))
        np.minimum.at(out, ni, best)
    return np.sqrt(out)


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
        the samples, i.e. over time; on reverse segments too, the distance to the path);
        ``max_driven_curvature`` [1/m]: largest
        ``|tan(steer)| / L``; ``steering_saturation``: share of the time with ``|steer|`` at
        the limit; ``final_position_error`` [m]: distance to the curve's end;
        ``final_heading_error`` [rad]: ``|yaw - end heading|`` wrapped to [0, pi] (the end
        heading is the tangent turned by pi when the last segment is driven in reverse);
        ``min_footprint_clearance`` [m] or None without ``clearance_fn``; ``reached_goal``,
        ``timed_out`` (bool).

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> res = hp.solve(world, route="graph", track=False)
    >>> drive = hp.track(res.curve, world.robot, hp.time_parameterize(res.curve, world.robot))
    >>> m = hp.tracking_metrics(res.curve, drive, world.robot)
    >>> round(m["max_deviation"], 3), m["reached_goal"]
    (0.068, True)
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
        math.remainder(float(tracking.yaw[-1]) - body_heading(curve, curve.s_max), math.tau)
    )
    clearance = None
    if clearance_fn is not None:
        clearance = min_pose_clearance(clearance_fn, tracking.poses, robot.circumradius)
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


def min_pose_clearance(
    clearance_fn: Callable[[np.ndarray], np.ndarray], poses: np.ndarray, radius: float
) -> float:
    """``min(clearance_fn(poses))`` [m] for consecutive poses ``(N, 3)`` of a run, measuring
    few of them: between two poses every point of a body within ``radius`` [m] of the
    reference point moves by at most ``|dxy| + radius |dyaw|`` (``dyaw`` wrapped to
    [-pi, pi]), a bound on the change of its clearance while it is not negative
    (:func:`hybridplan.evaluation.verify.strided_min`, slack 1e-6 m for the distance
    queries' accuracy). A negative minimum (a collision, where the signed clearance need not
    be continuous) is taken over all the poses. The same value as the full minimum."""
    from .verify import strided_min

    Q = np.asarray(poses, dtype=float)
    if len(Q) == 0:
        return float(np.min(clearance_fn(Q)))

    def gap(i, j):
        turn = np.abs(np.remainder(Q[i, 2] - Q[j, 2] + np.pi, 2.0 * np.pi) - np.pi)
        return np.linalg.norm(Q[i, :2] - Q[j, :2], axis=1) + radius * turn

    low = strided_min(lambda i: clearance_fn(Q[i]), gap, len(Q), slack=1e-6)
    return low if low >= 0.0 else float(np.min(clearance_fn(Q)))


#: Curvature samples per block in :func:`smoothness_metrics` (the arrays of a 1000-gate path's
#: 1.6 million samples no longer fit in cache: 100 -> 300 gates took 4.7 times as long).
SMOOTHNESS_BLOCK = 20_000


def smoothness_metrics(
    curve: BezierCurve | Polyline, samples: int = 200, threshold: float = 0.05
) -> dict[str, float | None]:
    """How smooth the curvature of a path is, as a driver feels it (the steering wheel).

    The curvature is sampled at ``samples`` uniform local parameters per segment (both ends
    included) and signed as the steering sees it: the geometric curvature times the segment's
    direction (+1 forward, -1 reverse; equal to the geometric curvature on forward paths).

    Parameters
    ----------
    curve : BezierCurve or Polyline
        A Polyline's curvature is concentrated at its corners: every value is None.
    samples : int
        Samples per segment (at least 2).
    threshold : float
        Curvature [1/m] below which a sample is treated as straight when counting sign
        changes.

    Returns
    -------
    dict
        ``kappa_sign_changes_per_10m``: changes of sign between consecutive samples with
        ``|kappa| > threshold`` (samples below it are skipped), per 10 m of path length;
        ``max_kappa_jump``, ``mean_kappa_jump`` [1/m]: ``|kappa_{i+1}(0) - kappa_i(1)|`` over
        the joints (0 for one segment); ``integral_kappa2`` [1/m]: ``int kappa^2 ds`` by the
        trapezoidal rule on the samples (``ds = |B'(t)| dt``). A zero-length hodograph makes
        the curvature infinite there.
    """
    keys = SMOOTHNESS_KEYS
    if isinstance(curve, Polyline):
        return dict.fromkeys(keys)
    if not isinstance(curve, BezierCurve):
        raise HybridPlanError(f"expected a BezierCurve or Polyline, got {type(curve).__name__}")
    if samples < 2:
        raise HybridPlanError(f"samples must be at least 2 per segment, got {samples}")
    P = curve.control_points
    M = len(P)
    t = np.linspace(0.0, 1.0, samples)[None, :, None]
    ends = np.empty((M, 2))  # each segment's first and last curvature
    trap = np.empty((M, samples - 1))  # the trapezoids of int kappa^2 ds
    signs = []
    # segment blocks of about SMOOTHNESS_BLOCK samples: the same operations on every sample
    # as on the whole array at once (the same floats), with temporaries that stay in cache
    step = max(1, SMOOTHNESS_BLOCK // samples)
    for lo in range(0, M, step):
        Q = P[lo : lo + step]
        if curve.degree == 2:
            a = (Q[:, 1] - Q[:, 0])[:, None, :]
            b = (Q[:, 2] - Q[:, 1])[:, None, :]
            d1 = 2.0 * ((1.0 - t) * a + t * b)  # (m, samples, 2)
            d2 = 2.0 * (b - a)
        else:
            tt = np.broadcast_to(t[..., 0], (len(Q), samples))
            d1, d2 = bezier_points(Q[:, None], tt, 1), bezier_points(Q[:, None], tt, 2)
        speed = np.linalg.norm(d1, axis=2)
        cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = cross / speed**3
        kappa = np.where(np.isnan(kappa), np.inf, kappa) * curve.directions[lo : lo + step, None]
        seq = kappa.ravel()
        signs.append(np.sign(seq[np.abs(seq) > threshold]))
        ends[lo : lo + step] = kappa[:, [0, -1]]
        with np.errstate(invalid="ignore"):
            f = kappa**2 * speed
            trap[lo : lo + step] = 0.5 * (f[:, 1:] + f[:, :-1])
    sg = np.concatenate(signs)
    changes = int(np.count_nonzero(sg[1:] != sg[:-1]))
    length = curve.length
    jumps = np.abs(ends[1:, 0] - ends[:-1, 1])
    with np.errstate(invalid="ignore"):
        integral = float(np.sum(trap)) / (samples - 1)
    return {
        "kappa_sign_changes_per_10m": 10.0 * changes / length if length > 0 else 0.0,
        "max_kappa_jump": float(jumps.max()) if jumps.size else 0.0,
        "mean_kappa_jump": float(jumps.mean()) if jumps.size else 0.0,
        "integral_kappa2": integral if np.isfinite(integral) else float("inf"),
    }
