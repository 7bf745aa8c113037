"""Independent checks of a returned path, using shapely (not the code that built the path).

Clearance is measured by sampling the curve densely and taking exact point-to-polygon
distances (in a map world, exact distances to the blocked pixel squares of the grid itself);
C0/C1 residuals and end points are checked from the control points; for segments of degree
3 or more also the C2 residual and a rigorous bound of the peak curvature (Bernstein bounds of
the hodographs' polynomials, :func:`hybridplan.curves.bezier_curvature_bound`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..world.model import World

__all__ = [
    "check_path",
    "sample_density",
    "grid_clearance",
    "min_obstacle_distance",
    "strided_min",
    "strided_argmin",
]


def sample_density(curve, spacing: float = 0.01) -> int:
    """Samples per segment so that consecutive samples are about ``spacing`` [m] apart."""
    per = curve.length / max(curve.n_segments, 1) / spacing
    return int(np.clip(np.ceil(per), 8, 400))


def _end_tangent(curve, at_start: bool) -> np.ndarray:
    """Direction in which the curve leaves its start (or reaches its end).

    For a quadratic Bezier whose first leg ``P1 - P0`` has (numerically) zero length the
    tangent at ``t = 0`` vanishes and the limit direction is the second leg's; a polyline's is
    its first (last) piece's.
    """
    if hasattr(curve, "control_points"):
        P = curve.control_points[0] if at_start else curve.control_points[-1][::-1]
        a, b = P[1] - P[0], P[2] - P[1]
        scale = 1e-9 * (1.0 + np.abs(P).max())
        t = a if np.linalg.norm(a) > scale else b
        return t if at_start else -t
    pts = curve.points
    return pts[1] - pts[0] if at_start else pts[-1] - pts[-2]


def grid_clearance(world: World, points: np.ndarray) -> float:
    """Smallest distance [m] from ``points`` ``(N, 2)`` to a blocked pixel square of the
    world's grid or to its bounds, from the grid itself (not from the obstacle polygons made
    from it); negative when a point is on a blocked pixel or outside the bounds."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    xmin, ymin, xmax, ymax = world.bounds
    d_bounds = np.min([p[:, 0] - xmin, xmax - p[:, 0], p[:, 1] - ymin, ymax - p[:, 1]], axis=0)
    d_grid, _ = world.grid.min_distance(p, near=world.clearance + 2 * world.grid.resolution)
    return float(min(d_grid, d_bounds.min()))


def strided_min(
    measure: Callable[[np.ndarray], np.ndarray],
    gap: Callable[[np.ndarray, np.ndarray], np.ndarray],
    n: int,
    strides: tuple[int, ...] = (64, 16, 4, 1),
    slack: float = 1e-9,
) -> float:
    """The smallest of ``n`` values of a Lipschitz sequence, measuring far fewer of them.

    Every ``strides[0]``-th item (and the last) is measured first (``measure(idx)`` gives the
    values of the items ``idx``); the smallest value so far, ``U``, bounds the answer from
    above. ``gap(i, j)`` bounds ``|value(i) - value(j)|``, so an item ``p`` between two items
    ``q`` of the previous (coarser) stride cannot be smaller than ``max(L(q) - gap(p, q))``,
    with ``L(q)`` the measured value of ``q`` or its own lower bound. At each finer stride
    only the items whose bound does not exceed ``U + slack`` are measured, so the item that
    holds the minimum is always measured and every skipped item is larger.
    """
    return strided_argmin(measure, gap, n, strides, slack)[0]


def strided_argmin(
    measure: Callable[[np.ndarray], np.ndarray],
    gap: Callable[[np.ndarray, np.ndarray], np.ndarray],
    n: int,
    strides: tuple[int, ...] = (64, 16, 4, 1),
    slack: float = 1e-9,
) -> tuple[float, int]:
    """:func:`strided_min` and the first item that holds it (``numpy.argmin`` of all the
    values): an item is skipped only when its lower bound exceeds the minimum by more than
    ``slack``, so every item equal to the minimum is measured."""
    if n <= 4 * strides[0]:
        v = measure(np.arange(n))
        k = int(np.argmin(v))
        return float(v[k]), k
    L = np.full(n, -np.inf)  # lower bounds; exact where measured
    measured = np.zeros(n, dtype=bool)
    first = np.unique(np.append(np.arange(0, n, strides[0]), n - 1))
    L[first] = measure(first)
    measured[first] = True
    upper = float(L[first].min())
    for t, s in zip(strides[:-1], strides[1:], strict=True):
        idx = np.arange(0, n - 1, s)
        idx = idx[idx % t != 0]
        lo = idx // t * t
        hi = np.minimum(lo + t, n - 1)
        L[idx] = np.maximum(L[lo] - gap(idx, lo), L[hi] - gap(idx, hi))
        m = idx[L[idx] <= upper + slack]
        if len(m):
            L[m] = measure(m)
            measured[m] = True
            upper = min(upper, float(L[m].min()))
    return upper, int(np.flatnonzero(measured & (L == upper))[0])


#: Consecutive points that share one candidate query in :func:`local_distances`. Smaller
#: blocks have fewer candidates per point (the radius ``d0 + 2 R`` shrinks with the block);
#: the centre queries are one vectorised call however many. Measured on the curves of
#: ``solve``, same values: 8 instead of 64 took 10 ms instead of 86 on a 1000-obstacle grid,
#: 30 instead of 210 on 3000, 49 instead of 72 on a 300-gate slalom (4 and 2: slower on the
#: slalom).
BLOCK = 8


def local_distances(world: World, points: np.ndarray) -> np.ndarray:
    """``world.distance_to_obstacles(points)``, the same values, from a few candidate obstacles
    per block of :data:`BLOCK` consecutive points instead of a nearest-obstacle search per point
    (whose cost grows with the number of obstacles).

    A block with centre ``c`` and radius ``R`` (its farthest point from ``c``), whose centre is
    ``d0`` from the nearest obstacle: every point ``p`` of it has an obstacle within ``d0 + R``,
    and every obstacle within ``d0 + R`` of ``p`` is within ``d0 + 2 R`` of ``c``; those are the
    candidates, so the nearest one of every point is among them. Exact for any points, fast
    for consecutive samples of a path.
    """
    import shapely

    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    if not world.obstacles or len(xy) <= BLOCK:
        return world.distance_to_obstacles(xy)
    tree = world.obstacle_tree
    nb = -(-len(xy) // BLOCK)
    blk = np.arange(len(xy)) // BLOCK
    centre = np.stack([np.bincount(blk, xy[:, k]) for k in (0, 1)], 1) / np.bincount(blk)[:, None]
    radius = np.zeros(nb)
    np.maximum.at(radius, blk, np.linalg.norm(xy - centre[blk], axis=1))
    cpts = shapely.points(centre)
    _, d0 = tree.query_nearest(cpts, return_distance=True, all_matches=False)
    b_i, o_i = tree.query(cpts, predicate="dwithin", distance=d0 + 2 * radius + 1e-9)
    # every (point, candidate) pair: the points of block b with each candidate of b
    starts = np.searchsorted(b_i, np.arange(nb))
    counts = np.bincount(b_i, minlength=nb)
    per_pt = counts[blk]
    pt_of = np.repeat(np.arange(len(xy)), per_pt)
    first = np.repeat(starts[blk], per_pt)
    within = np.arange(len(pt_of)) - np.repeat(np.cumsum(per_pt) - per_pt, per_pt)
    cand = o_i[first + within]
    pts = shapely.points(xy)
    d_obs = np.full(len(xy), np.inf)
    np.minimum.at(d_obs, pt_of, shapely.distance(pts[pt_of], tree.geometries.take(cand)))
    return world.distance_to_obstacles(xy, d_obs)


def min_obstacle_distance(
    world: World, points: np.ndarray, strides: tuple[int, ...] = (64, 16, 4, 1)
) -> float:
    """Smallest signed distance [m] from ``points`` ``(N, 2)`` (consecutive samples of a
    path) to the obstacles and bounds: the same value as
    ``world.distance_to_obstacles(points).min()``, with far fewer distance queries
    (:func:`strided_min`: the distance is 1-Lipschitz, ``gap`` the points' distance, slack
    1e-9 m for rounding).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    return strided_min(
        lambda i: local_distances(world, P[i]),
        lambda i, j: np.linalg.norm(P[i] - P[j], axis=1),
        len(P),
        strides,
    )


def check_path(world: World, curve, spacing: float = 0.01) -> dict:
    """Clearance, continuity and end-point residuals of ``curve`` in ``world``.

    The independent check behind a result's ``ok``: it samples the curve densely and measures
    it against the world itself (shapely; the grid of a map world), not against the cells
    the smoother used.

    Parameters
    ----------
    world : World
    curve : BezierCurve or Polyline
        The path [m].
    spacing : float
        Largest distance between two samples along the curve [m].

    Returns
    -------
    dict
        ``min_clearance`` [m] (sampled; shapely, or the grid in a map world),
        ``clearance_ok`` (>= the world's effective margin minus 1e-6), ``c0``/``c1``
        residuals [m], ``start_error``/``goal_error`` [m],
        ``start_heading_error``/``goal_heading_error`` [rad] (None without a yaw). With a
        footprint also ``min_footprint_clearance_planned`` [m] (the body at poses sampled
        along the curve, heading the tangent times the gear, shapely), ``footprint_ok``
        (>= ``safety_margin`` minus 1e-6) and ``footprint_worst_pose`` (x, y, yaw). For a
        Bezier curve of degree n > 2 also ``c2`` (the largest jump of ``d^2 B / ds^2`` at a
        joint) and ``curvature_bound`` [1/m] (a rigorous upper bound of the peak curvature).
        (>= ``safety_margin`` minus 1e-6) and ``footprint_worst_pose`` (x, y, yaw).

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> res = hp.solve(world, route="graph", track=False)
    >>> report = hp.check_path(world, res.curve)
    >>> report["clearance_ok"], round(report["min_clearance"], 2), report["required_clearance"]
    (True, 0.36, 0.2)
    """
    pts = curve.sample(sample_density(curve, spacing))
    if getattr(world, "grid", None) is not None:
        dmin = grid_clearance(world, pts)
    else:
        dmin = min_obstacle_distance(world, pts)
    out: dict = {"min_clearance": dmin, "required_clearance": world.clearance}
    out["clearance_ok"] = bool(dmin >= world.clearance - 1e-6)
    if world.robot.footprint is not None:
        from .footprint import body_clearance

        body, pose = body_clearance(world, curve, spacing)
        out["min_footprint_clearance_planned"] = body
        out["footprint_ok"] = bool(body >= world.safety_margin - 1e-6)
        out["footprint_worst_pose"] = tuple(float(v) for v in pose)
    if hasattr(curve, "continuity_residuals"):
        out["c0"], out["c1"] = curve.continuity_residuals()
        if curve.degree != 2:  # curvature continuous: C2 joints, and the peak's bound
            out["c2"] = curve.c2_residual()
            out["curvature_bound"] = curve.curvature_bound
    else:
        out["c0"], out["c1"] = 0.0, None
    out["start_error"] = float(np.linalg.norm(pts[0] - world.start.xy))
    out["goal_error"] = float(np.linalg.norm(pts[-1] - world.goal.xy))
    for key, pose in (("start", world.start), ("goal", world.goal)):
        if pose.yaw is None:
            out[f"{key}_heading_error"] = None
            continue
        # the body's heading is the tangent times the gear (reverse: the tangent turned by pi)
        gear = curve.directions[0 if key == "start" else -1]
        t = gear * _end_tangent(curve, key == "start")
        ang = np.arctan2(t[1], t[0])
        out[f"{key}_heading_error"] = float(
            abs(np.remainder(ang - pose.yaw + np.pi, 2 * np.pi) - np.pi)
        )
    return out
