"""The independent check of the robot's body along a planned curve, with shapely.

The poses are sampled along the curve, the heading of each is the tangent times the gear
(``curve.directions``: in reverse the body faces against the tangent), and the footprint
polygon placed at each pose is measured against the obstacles and the bounds with shapely. No
code of the planner (FCL, the corridors, the erosion) is used, so this check can overrule
whatever built the curve.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import box

from ..curves import bezier_points
from ..world.model import World

__all__ = [
    "curve_poses",
    "footprint_polygons",
    "footprint_clearances",
    "body_clearance",
    "smallest_clearance",
]


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _bezier_at(seg: np.ndarray, t: np.ndarray, direction: int) -> np.ndarray:
    """Poses ``(len(t), 3)`` of one segment at parameters ``t``, heading tangent x gear."""
    t = t[:, None]
    a, b = seg[1] - seg[0], seg[-1] - seg[-2]
    if len(seg) == 3:
        xy = (1 - t) ** 2 * seg[0] + 2 * (1 - t) * t * seg[1] + t**2 * seg[2]
        tan = 2 * ((1 - t) * a + t * b)
    else:  # degree n: the Bernstein form (its end tangents' limits are the end legs too)
        ts = np.broadcast_to(t[:, 0], (1, len(t)))
        xy, tan = bezier_points(seg[None], ts, 0)[0], bezier_points(seg[None], ts, 1)[0]
    # where a leg has zero length the tangent vanishes at that end; its limit direction is the
    # other leg's (B'(t) = 2 t b near t = 0 when a = 0, 2 (1 - t) a near t = 1 when b = 0)
    small = np.linalg.norm(tan, axis=1) <= 1e-9 * (1.0 + np.abs(seg).max())
    if small.any():
        tan[small] = np.where(t[small] < 0.5, b, a)
    heading = direction * _unit(tan)
    return np.column_stack([xy, np.arctan2(heading[:, 1], heading[:, 0])])


def subdivide(t: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The parameters ``t`` (N,) with interval ``j`` cut into ``k[j]`` (N - 1,) equal parts:
    the same floats as ``np.linspace(t[j], t[j + 1], k[j] + 1)[:-1]`` for each ``j``, then
    ``t[-1]`` (the step ``(t[j + 1] - t[j]) / k[j]`` times the index, plus ``t[j]``)."""
    k = np.asarray(k, dtype=int)
    j = np.repeat(np.arange(len(k)), k)
    i = np.arange(len(j)) - np.repeat(np.cumsum(k) - k, k)
    step = (t[1:] - t[:-1]) / k
    return np.concatenate([i * step[j] + t[j], t[-1:]])


def _bezier_poses(curve, spacing: float, reach: float) -> np.ndarray:
    out = []
    for i, seg in enumerate(curve.control_points):
        d = int(curve.directions[i])
        t = np.linspace(0.0, 1.0, 65)
        for _ in range(3):  # refine until a body vertex moves at most `spacing` per step
            pose = _bezier_at(seg, t, d)
            turn = np.abs(np.remainder(np.diff(pose[:, 2]) + np.pi, 2 * np.pi) - np.pi)
            step = np.linalg.norm(np.diff(pose[:, :2], axis=0), axis=1) + reach * turn
            k = np.ceil(step / spacing).astype(int)
            if k.max() <= 1:
                break
            t = subdivide(t, np.minimum(k, 2000))
        out.append(_bezier_at(seg, t, d))
    return np.vstack(out)


def _polyline_poses(curve, spacing: float) -> np.ndarray:
    out = []
    for i in range(curve.n_segments):
        A, B = curve.points[i], curve.points[i + 1]
        d = curve.directions[i] * (B - A)
        n = int(np.clip(np.ceil(np.linalg.norm(B - A) / spacing), 1, 20000))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        xy = (1 - t) * A + t * B
        out.append(np.column_stack([xy, np.full(len(xy), np.arctan2(d[1], d[0]))]))
    return np.vstack(out)


def curve_poses(curve, footprint: np.ndarray, spacing: float = 0.01) -> np.ndarray:
    """Poses ``(N, 3)`` (x [m], y [m], yaw [rad]) of the body along ``curve``.

    Parameters
    ----------
    curve : BezierCurve or Polyline
    footprint : numpy.ndarray
        ``(K, 2)`` footprint [m] about the reference point (sets how far a vertex swings).
    spacing : float
        Largest distance [m] a footprint vertex moves between consecutive samples of a
        Bezier segment (positions ``spacing`` apart along a polyline edge; both headings at
        a polyline vertex).
    """
    if hasattr(curve, "control_points"):
        reach = float(np.max(np.linalg.norm(footprint, axis=1)))
        return _bezier_poses(curve, spacing, reach)
    return _polyline_poses(curve, spacing)


def footprint_polygons(footprint: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """shapely polygons of ``footprint`` ``(K, 2)`` placed at ``poses`` ``(N, 3)``."""
    F = np.asarray(footprint, dtype=float)
    P = np.asarray(poses, dtype=float).reshape(-1, 3)
    c, s = np.cos(P[:, 2])[:, None], np.sin(P[:, 2])[:, None]
    x = P[:, :1] + c * F[:, 0] - s * F[:, 1]
    y = P[:, 1:2] + s * F[:, 0] + c * F[:, 1]
    return shapely.polygons(np.stack([x, y], axis=-1))


def footprint_clearances(world: World, poses: np.ndarray) -> np.ndarray:
    """Signed distance [m] of the footprint at each pose to the obstacles and the bounds.

    Parameters
    ----------
    world : World
        Its robot must have a footprint. In a map world the obstacle polygons are used; they
        hold every blocked pixel, so the distance is never larger than the grid's.
    poses : numpy.ndarray
        ``(N, 3)`` poses (x [m], y [m], yaw [rad]).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` distances [m]; negative where the body overlaps an obstacle or leaves the
        bounds (minus the depth of its deepest vertex there, at least 1e-9).
    """
    F = world.robot.footprint
    polys = footprint_polygons(F, poses)
    bnd = box(*world.bounds)
    inside = shapely.within(polys, bnd)
    d = shapely.distance(polys, bnd.exterior)
    d = np.where(inside, d, -np.maximum(d, 1e-9))
    if world.obstacles:
        region = world.obstacle_region
        shapely.prepare(region)
        d_obs = shapely.distance(polys, region)
        hit = shapely.intersects(polys, region)
        if hit.any():
            verts = shapely.get_coordinates(polys[hit]).reshape(int(hit.sum()), -1, 2)
            pts = shapely.points(verts)
            depth = np.where(
                shapely.intersects(pts, region), shapely.distance(pts, region.boundary), 0.0
            ).max(axis=1)
            d_obs[hit] = -np.maximum(depth, 1e-9)
        d = np.minimum(d, d_obs)
    return d


def body_clearance(world: World, curve, spacing: float = 0.01) -> tuple[float, np.ndarray]:
    """Smallest signed distance [m] of the body along ``curve`` and the pose where it is.

    Returns ``(clearance, pose (3,))``; the robot must have a footprint. The smallest of
    :func:`footprint_clearances` at every pose of :func:`curve_poses` and the first pose
    where it occurs (:func:`smallest_clearance`).
    """
    poses = curve_poses(curve, world.robot.footprint, spacing)
    d, k = smallest_clearance(world, poses)
    return d, poses[k]


def smallest_clearance(world: World, poses: np.ndarray) -> tuple[float, int]:
    """The smallest of :func:`footprint_clearances` at consecutive ``poses`` ``(N, 3)`` and
    the first pose that holds it (``numpy.argmin``'s), from far fewer distance queries: the
    clearance moves by at most ``|dxy| + R |dyaw|`` between two poses (``R`` the footprint's
    reach), which :func:`~hybridplan.evaluation.verify.strided_argmin` uses to skip the
    poses that cannot hold the minimum (slack 1e-8 m, above the 1e-9 m floor of an
    overlap's depth)."""
    from .verify import strided_argmin

    P = np.asarray(poses, dtype=float).reshape(-1, 3)
    reach = float(np.max(np.linalg.norm(world.robot.footprint, axis=1)))

    def gap(i, j):
        turn = np.abs(np.remainder(P[i, 2] - P[j, 2] + np.pi, 2 * np.pi) - np.pi)
        return np.linalg.norm(P[i, :2] - P[j, :2], axis=1) + reach * turn

    return strided_argmin(lambda i: footprint_clearances(world, P[i]), gap, len(P), slack=1e-8)
