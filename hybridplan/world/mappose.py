"""The start and goal of a map world, judged by the grid itself.

A pose is accepted when the robot there keeps the required distance from every blocked pixel
square and from the edge of the map (the world's bounds): a disc of ``safety_margin +
radius`` about the point, or, with a footprint and a yaw, the footprint placed at the pose
keeping ``safety_margin``. The obstacle polygons are conservative (they may reach up to
``max_growth`` pixels beyond the pixels, :mod:`hybridplan.world.gridpoly`), so a pose close to
a wall can be fine in the grid and swallowed by a polygon; :func:`open_about` then replaces
the polygons in a pixel-aligned window about the pose by the exact blocked squares, so that
the pose keeps its clearance from the polygons too, and the planner can leave it. Every
blocked square stays inside the polygons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, box

from ..geometry import convex_pieces, polygons_of
from .maps import OccupancyGrid
from .poses import footprint_at

__all__ = ["Body", "Gap", "body_of", "grid_gap", "open_about", "OPEN_PAD"]

#: Extra width [pixels] of the window opened about a pose, beyond the reach of its body.
OPEN_PAD = 3


@dataclass(frozen=True)
class Body:
    """What must keep a distance at a pose: ``shape`` (a point or the placed footprint, [m])
    and ``need`` [m], the distance it must keep; ``terms`` names it in messages."""

    shape: object
    need: float
    terms: str


@dataclass(frozen=True)
class Gap:
    """Distance [m] from a body to the nearest blocked square or the map's edge, with that
    square's ``(row, column)`` (None when the edge is nearer or nothing is within reach)."""

    distance: float
    pixel: tuple[int, int] | None


def body_of(world_like, pose) -> Body:
    """The body of ``world_like`` (``robot``, ``safety_margin``, ``clearance``) at ``pose``."""
    fp = world_like.robot.footprint
    if fp is not None and pose.yaw is not None:
        return Body(
            footprint_at(fp, pose.x, pose.y, pose.yaw),
            world_like.safety_margin,
            "the footprint at this pose",
        )
    return Body(Point(pose.x, pose.y), world_like.clearance, "the robot's centre")


def _squares(grid: OccupancyGrid, window: tuple[float, float, float, float]):
    """Rows, columns and boxes [m] of the blocked pixels that meet ``window`` [m]."""
    h, w = grid.blocked.shape
    res = grid.resolution
    x0, y0 = grid.origin
    c0 = max(0, int(math.floor((window[0] - x0) / res)))
    c1 = min(w, int(math.floor((window[2] - x0) / res)) + 1)
    j0 = max(0, int(math.floor((window[1] - y0) / res)))
    j1 = min(h, int(math.floor((window[3] - y0) / res)) + 1)
    if c0 >= c1 or j0 >= j1:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, dtype=object)
    rr, cc = np.nonzero(grid.blocked[h - j1 : h - j0, c0:c1])
    rr, cc = rr + h - j1, cc + c0
    xs, ys = x0 + cc * res, y0 + (h - 1 - rr) * res
    return rr, cc, shapely.box(xs, ys, xs + res, ys + res)


def grid_gap(grid: OccupancyGrid, body: Body, bounds) -> Gap:
    """Exact distance [m] from ``body`` to the blocked pixel squares within ``body.need`` plus a
    pixel of it, and to the edge of ``bounds`` [m] (negative outside them); ``inf`` when
    nothing is that close."""
    shape = body.shape
    reach = body.need + grid.resolution
    bx = shape.bounds
    rr, cc, sq = _squares(grid, (bx[0] - reach, bx[1] - reach, bx[2] + reach, bx[3] + reach))
    best = Gap(math.inf, None)
    if len(sq):
        d = shapely.distance(sq, shape)
        k = int(np.argmin(d))
        best = Gap(float(d[k]), (int(rr[k]), int(cc[k])))
    frame = box(*bounds)
    edge = float(shapely.distance(frame.exterior, shape))
    if not frame.contains(shape):
        edge = -max(edge, 1e-12)
    return Gap(edge, None) if edge < best.distance else best


def _pixel_window(grid: OccupancyGrid, bounds4) -> tuple[float, float, float, float]:
    """``bounds4`` [m] widened to whole pixels of the grid."""
    res = grid.resolution
    x0, y0 = grid.origin
    return (
        x0 + math.floor((bounds4[0] - x0) / res) * res,
        y0 + math.floor((bounds4[1] - y0) / res) * res,
        x0 + math.ceil((bounds4[2] - x0) / res) * res,
        y0 + math.ceil((bounds4[3] - y0) / res) * res,
    )


def open_about(
    grid: OccupancyGrid, pieces: list, region, body: Body, bounds
) -> tuple[list, object]:
    """The obstacle pieces and region with the polygons in a pixel-aligned window about
    ``body`` (its reach plus :data:`OPEN_PAD` pixels) replaced by the exact blocked squares.

    Parameters
    ----------
    grid : OccupancyGrid
    pieces : list of numpy.ndarray
        Convex pieces [m] with disjoint interiors (from
        :func:`~hybridplan.world.gridpoly.grid_obstacles`).
    region : shapely geometry
        Their union [m].
    body : Body
    bounds : tuple
        ``(xmin, ymin, xmax, ymax)`` [m] of the world.

    Returns
    -------
    pieces, region
        As given outside the window; inside it, the blocked squares (clipped to the bounds).
    """
    pad = body.need + OPEN_PAD * grid.resolution
    bx = body.shape.bounds
    win = box(*_pixel_window(grid, (bx[0] - pad, bx[1] - pad, bx[2] + pad, bx[3] + pad)))
    q = grid.resolution / 4  # the squares inside the window, not those touching it
    wb = win.bounds
    _, _, sq = _squares(grid, (wb[0] + q, wb[1] + q, wb[2] - q, wb[3] - q))
    inner = _areas(shapely.union_all(sq).intersection(box(*bounds)))
    wx0, wy0, wx1, wy1 = win.bounds
    near = [
        i
        for i, p in enumerate(pieces)
        if p[:, 0].min() <= wx1
        and p[:, 0].max() >= wx0
        and p[:, 1].min() <= wy1
        and p[:, 1].max() >= wy0
    ]
    cand = np.array([shapely.Polygon(pieces[i]) for i in near], dtype=object)
    hit = shapely.intersects(cand, win) if len(cand) else np.zeros(0, bool)
    drop = {i for i, h in zip(near, hit, strict=True) if h}
    kept = [p for i, p in enumerate(pieces) if i not in drop]
    local = shapely.union_all(cand[hit]).difference(win) if hit.any() else shapely.Polygon()
    local = _areas(shapely.union_all([local, inner]))
    for poly in polygons_of(local):
        poly = shapely.set_precision(poly, 1e-9) if not poly.is_valid else poly
        for q in polygons_of(poly):
            kept.extend(convex_pieces(q))
    return kept, _areas(shapely.union_all([_areas(region.difference(win)), inner]))


def _areas(geom):
    """The polygons of ``geom`` as one geometry (lines and points of a touching dropped)."""
    parts = polygons_of(geom)
    return parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)
