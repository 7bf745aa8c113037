"""Occupancy-grid maps in the ROS map_server format: a YAML file next to a PGM or PNG image.

:func:`load_map` reads the YAML (``image``, ``resolution``, ``origin``, ``negate``,
``occupied_thresh``, ``free_thresh``, optional ``mode``: trinary / scale / raw) and the image,
and classifies every pixel as map_server does (``occ = 1 - shade``, or ``shade`` with
``negate``; occupied above ``occupied_thresh``, free below ``free_thresh``, unknown otherwise;
in scale mode a pixel with alpha < 255 is unknown; in raw mode the grey value is the
occupancy in percent and values above 100 are unknown). Ties at a threshold go to the more
cautious class. Unknown pixels are obstacles unless the world says ``unknown: free``.
Pixels between the thresholds in scale and raw mode are treated as unknown.

Pixel ``(row r, column c)`` (row 0 is the top of the image) covers
``x in origin_x + [c, c + 1] * res`` and ``y in origin_y + [H - 1 - r, H - r] * res``.

The obstacle polygons of a map (:func:`grid_obstacles`, in :mod:`hybridplan.world.gridpoly`)
are conservative: every blocked pixel square lies inside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import WorldError
from .images import MAX_PIXELS, read_image, read_pgm
from .yamlsafe import load_strict

__all__ = ["OccupancyGrid", "load_map", "read_pgm", "MAX_PIXELS", "MODES"]

#: Largest map YAML file accepted [bytes].
MAX_YAML_BYTES = 1_000_000
MODES = ("trinary", "scale", "raw")
_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A classified occupancy grid.

    Attributes
    ----------
    blocked : numpy.ndarray
        ``(H, W)`` bool, True where a pixel is an obstacle (occupied, or unknown unless the
        world says ``unknown: free``); row 0 is the top of the map (image order).
    resolution : float
        Pixel size [m].
    origin : tuple of float
        ``(x, y)`` [m] of the lower-left corner of the lower-left pixel (row ``H - 1``, column 0).
    source : str
        The map YAML file (or "<array>").
    unknown : numpy.ndarray or None
        ``(H, W)`` bool, True where a pixel is unknown (for plots and messages).
    """

    blocked: np.ndarray
    resolution: float
    origin: tuple[float, float]
    source: str = "<array>"
    unknown: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` [pixels]."""
        return self.blocked.shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` [m] of the whole image."""
        h, w = self.blocked.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + w * self.resolution, y0 + h * self.resolution)

    def pixel_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of the pixel holding each point ``(N, 2)`` [m] (may be off the grid)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        h = self.blocked.shape[0]
        c = np.floor((p[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        r = h - 1 - np.floor((p[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return r, c

    @cached_property
    def _feature_transform(self):
        """Distance [pixels] from each pixel centre to the nearest blocked centre, and its
        row and column (scipy's exact Euclidean distance transform; computed once)."""
        from scipy.ndimage import distance_transform_edt

        return distance_transform_edt(~self.blocked, return_indices=True)

    def _window_min(self, p: np.ndarray, near: float):
        """``(distance, index)`` of the smallest point-to-blocked-square distance when it is at
        most ``near`` [m] (every pixel within ``near`` of each point searched), else None.

        The points' distinct pixels whose window holds no blocked pixel are skipped with a
        summed-area table; the others list their blocked squares, and only those distances
        are computed."""
        B = self.blocked
        h, w = B.shape
        k = int(math.ceil(near / self.resolution)) + 1
        r, c = self.pixel_of(p)
        if np.any(
            (r >= 0) & (r < h) & (c >= 0) & (c < w) & B[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)]
        ):
            return None  # a point on a blocked pixel: the general path signs it
        keys, inv = np.unique(r * (w + 2 * k + 1) + c, return_inverse=True)
        ur, uc = self.pixel_of(p[np.unique(inv, return_index=True)[1]])
        r0, c0 = max(0, int(ur.min()) - k), max(0, int(uc.min()) - k)
        r1, c1 = min(h, int(ur.max()) + k + 1), min(w, int(uc.max()) + k + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        S = np.zeros((r1 - r0 + 1, c1 - c0 + 1), dtype=np.int64)
        S[1:, 1:] = B[r0:r1, c0:c1].cumsum(0).cumsum(1)
        a0 = np.clip(ur - k - r0, 0, r1 - r0)
        a1 = np.clip(ur + k + 1 - r0, 0, r1 - r0)
        b0 = np.clip(uc - k - c0, 0, c1 - c0)
        b1 = np.clip(uc + k + 1 - c0, 0, c1 - c0)
        has = (S[a1, b1] - S[a0, b1] - S[a1, b0] + S[a0, b0]) > 0
        if not has.any():
            return None
        dr, dc = (g.ravel() for g in np.mgrid[-k : k + 1, -k : k + 1])
        hu = np.nonzero(has)[0]
        rr, cc = ur[hu, None] + dr[None], uc[hu, None] + dc[None]
        on = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        blk = np.zeros(rr.shape, dtype=bool)
        blk[on] = B[rr[on], cc[on]]
        ui, oi = np.nonzero(blk)  # blocked squares near each listed pixel, grouped by pixel
        # a pixel's points are within res * hypot(|dr|, |dc|) of a square |dr|, |dc| pixels
        # off and no closer than res * hypot(|dr| - 1, |dc| - 1) (clipped at 0): the pairs
        # whose lower bound exceeds the smallest upper bound cannot hold the minimum (the
        # kept pairs keep their order, so the same distance and point are found)
        ar, ac = np.abs(dr[oi]), np.abs(dc[oi])
        upper = float(np.hypot(ar, ac).min()) * self.resolution
        lower = np.hypot(np.maximum(ar - 1, 0), np.maximum(ac - 1, 0)) * self.resolution
        keep = lower <= upper * (1.0 + 1e-9) + 1e-9 * self.resolution
        ui, oi = ui[keep], oi[keep]
        count = np.zeros(len(keys), dtype=np.int64)
        count[hu] = np.bincount(ui, minlength=len(hu))
        start = np.zeros(len(keys), dtype=np.int64)
        start[hu] = np.searchsorted(ui, np.arange(len(hu)))
        n = count[inv]
        pts = np.nonzero(n)[0]
        rep = np.repeat(pts, n[pts])
        off = np.arange(len(rep)) - np.repeat(np.cumsum(n[pts]) - n[pts], n[pts])
        j = start[inv[rep]] + off
        d = _square_distance(self, p[rep], rr[ui[j], oi[j]], cc[ui[j], oi[j]])
        m = int(np.argmin(d))
        return (float(d[m]), int(rep[m])) if d[m] <= near else None

    def near_blocked(self, point: np.ndarray, radius: float) -> float:
        """Exact distance [m] from ``point`` to the nearest blocked pixel square, when it is at
        most ``radius`` [m]; else ``inf`` (only the pixels within ``radius`` are searched)."""
        p = np.asarray(point, dtype=float).reshape(1, 2)
        h, w = self.blocked.shape
        (r,), (c,) = self.pixel_of(p)
        rad = int(math.ceil(radius / self.resolution)) + 1
        r0, r1 = max(0, r - rad), min(h, r + rad + 1)
        c0, c1 = max(0, c - rad), min(w, c + rad + 1)
        br, bc = np.nonzero(self.blocked[r0:r1, c0:c1])
        if len(br) == 0:
            return float("inf")
        d = float(_square_distance(self, p, br + r0, bc + c0).min())
        return d if d <= radius else float("inf")

    def min_distance(self, points: np.ndarray, near: float | None = None) -> tuple[float, int]:
        """Exact smallest distance [m] from the points ``(N, 2)`` to a blocked pixel square,
        and the index of the point where it occurs (from the grid alone, not polygons).

        With ``near`` [m], the pixels within ``near`` of each point are searched first (all
        the blocked squares of a window around its pixel); when the smallest distance found is
        at most ``near`` it is exact and returned. Otherwise (or without ``near``) a distance
        transform of the pixel centres gives, per point, the exact distance to the square of
        its pixel's nearest blocked centre (an upper bound U) and a lower bound
        ``(d - sqrt 2) * res``; the points whose lower bound is below the smallest U are
        searched exactly over every blocked square in a window of radius U. A point on a
        blocked pixel gets minus its distance to that pixel's border. With no blocked pixel
        the distance is ``inf``.
        """
        if near is not None:
            found = self._window_min(np.asarray(points, dtype=float).reshape(-1, 2), near)
            if found is not None:
                return found
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        B = self.blocked
        if not B.any():
            return float("inf"), 0
        res = self.resolution
        h, w = B.shape
        r, c = self.pixel_of(p)
        r, c = np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)
        dc, (ir, ic) = self._feature_transform
        U = _square_distance(self, p, ir[r, c], ic[r, c])
        inside = B[r, c]
        if inside.any():
            x0 = self.origin[0] + c[inside] * res
            y0 = self.origin[1] + (h - 1 - r[inside]) * res
            q = p[inside]
            edge = np.min([q[:, 0] - x0, x0 + res - q[:, 0], q[:, 1] - y0, y0 + res - q[:, 1]], 0)
            U[inside] = -np.maximum(edge, 1e-12)
        lower = (dc[r, c] - math.sqrt(2.0)) * res
        best = float(U.min())
        for k in np.nonzero((lower < best) & ~inside)[0]:
            rad = int(math.ceil(U[k] / res + 1.5))
            r0, r1 = max(0, r[k] - rad), min(h, r[k] + rad + 1)
            c0, c1 = max(0, c[k] - rad), min(w, c[k] + rad + 1)
            br, bc = np.nonzero(B[r0:r1, c0:c1])
            if len(br):
                d = _square_distance(self, p[k : k + 1], br + r0, bc + c0).min()
                U[k] = min(U[k], d)
        k = int(np.argmin(U))
        return float(U[k]), k

    def crop(self, bounds: tuple[float, float, float, float]) -> OccupancyGrid:
        """The pixels that meet ``bounds`` [m] (a sub-grid with its own origin)."""
        xmin, ymin, xmax, ymax = bounds
        h, w = self.blocked.shape
        res = self.resolution
        c0 = max(0, int(math.floor((xmin - self.origin[0]) / res)))
        c1 = min(w, int(math.ceil((xmax - self.origin[0]) / res)))
        j0 = max(0, int(math.floor((ymin - self.origin[1]) / res)))  # pixel rows from the bottom
        j1 = min(h, int(math.ceil((ymax - self.origin[1]) / res)))
        r0, r1 = h - j1, h - j0
        unk = None if self.unknown is None else self.unknown[r0:r1, c0:c1]
        return OccupancyGrid(
            self.blocked[r0:r1, c0:c1],
            res,
            (self.origin[0] + c0 * res, self.origin[1] + j0 * res),
            self.source,
            unk,
        )


def _square_distance(grid: OccupancyGrid, p: np.ndarray, rows, cols) -> np.ndarray:
    """Euclidean distance [m] from points ``p`` to the pixel squares ``(rows, cols)``."""
    res = grid.resolution
    h = grid.blocked.shape[0]
    x0 = grid.origin[0] + np.asarray(cols) * res
    y0 = grid.origin[1] + (h - 1 - np.asarray(rows)) * res
    dx = np.maximum(np.maximum(x0 - p[:, 0], p[:, 0] - (x0 + res)), 0.0)
    dy = np.maximum(np.maximum(y0 - p[:, 1], p[:, 1] - (y0 + res)), 0.0)
    return np.hypot(dx, dy)


# --------------------------------------------------------------------------- map YAML


def _fail(src: str, key: str, value: Any, problem: str) -> WorldError:
    v = repr(value)
    if len(v) > 80:
        v = v[:77] + "..."
    return WorldError(f"{src}: key '{key}': {problem} (got {v})")


def _num(src: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(src, key, value, "expected a number")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(src, key, value, "must be finite (NaN and infinity are not allowed)")
    return x


def _map_yaml(path: Path, src: str) -> dict:
    try:
        size = path.stat().st_size
        if not path.is_file():
            raise WorldError(f"{src}: not a regular file")
        if size > MAX_YAML_BYTES:
            raise WorldError(f"{src}: file is {size} bytes, above the limit of {MAX_YAML_BYTES}")
        raw = path.read_bytes()
    except OSError as e:
        raise WorldError(f"{src}: cannot read the map file ({e.strerror})") from e
    if b"\x00" in raw:
        raise WorldError(f"{src}: binary file, expected the map's YAML text")
    try:
        data = load_strict(raw.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise WorldError(f"{src}: not UTF-8 text, expected YAML ({e.reason})") from None
    except (yaml.YAMLError, ValueError, OverflowError, RecursionError) as e:
        raise WorldError(f"{src}: malformed YAML: {str(e).splitlines()[0][:100]}") from None
    if not isinstance(data, dict):
        raise WorldError(f"{src}: expected a mapping of map_server keys at top level")
    for k in _REQUIRED:
        if k not in data:
            raise WorldError(f"{src}: key '{k}' is missing (required: {', '.join(_REQUIRED)})")
    return data


def _classify(shade, alpha, mode, negate, occ_th, free_th):
    """``(occupied, unknown)`` masks of a map_server image (see the module doc)."""
    if mode == "raw":
        v = np.rint(shade * 255.0)
        known = v <= 100
        occ = np.where(known, v / 100.0, 0.0)
    else:
        occ = shade if negate else 1.0 - shade
        known = np.ones(shade.shape, dtype=bool)
        if mode == "scale" and alpha is not None:
            known &= ~alpha
    occupied = known & (occ >= occ_th)
    free = known & (occ < free_th)
    return occupied, ~(occupied | free)


def load_map(
    path: str | Path, unknown: str = "blocked", source: str | None = None
) -> OccupancyGrid:
    """Load a ROS map_server map (YAML + PGM/PNG image) as an :class:`OccupancyGrid`.

    Parameters
    ----------
    path : str or Path
        The map's YAML file; its ``image`` is relative to it.
    unknown : {"blocked", "free"}
        What unknown pixels are.
    source : str, optional
        Name used in messages (default: ``path``).

    Raises
    ------
    WorldError
        Missing, unreadable or malformed files, bad keys or values (non-positive or NaN
        resolution, NaN origin, an origin yaw other than 0, thresholds outside [0, 1] or
        ``free_thresh >= occupied_thresh``, an unknown mode), an image that is not an image
        or above :data:`MAX_PIXELS`.

    Returns
    -------
    OccupancyGrid
        The blocked pixels (occupied, and unknown ones with ``unknown="blocked"``), the
        resolution [m/pixel] and the origin of the lower-left pixel [m].

    Examples
    --------
    >>> from hybridplan import load_map
    >>> grid = load_map("worlds/maps/warehouse.yaml")
    >>> grid.blocked.shape, grid.resolution
    ((350, 500), 0.06)
    """
    p = Path(path)
    src = source or str(path)
    d = _map_yaml(p, src)
    res = _num(src, "resolution", d["resolution"])
    if res <= 0:
        raise _fail(src, "resolution", d["resolution"], "must be > 0 [m/pixel]")
    org = d["origin"]
    if not isinstance(org, (list, tuple)) or len(org) not in (2, 3):
        raise _fail(src, "origin", org, "expected [x, y, yaw]")
    org = [_num(src, f"origin[{i}]", v) for i, v in enumerate(org)]
    if len(org) == 3 and abs(math.remainder(org[2], 2 * math.pi)) > 1e-9:
        raise _fail(src, "origin", d["origin"], "a rotated map (yaw other than 0) is not supported")
    occ_th = _num(src, "occupied_thresh", d["occupied_thresh"])
    free_th = _num(src, "free_thresh", d["free_thresh"])
    for k, v in (("occupied_thresh", occ_th), ("free_thresh", free_th)):
        if not 0.0 <= v <= 1.0:
            raise _fail(src, k, d[k], "must be in [0, 1]")
    if free_th >= occ_th:
        raise _fail(src, "free_thresh", d["free_thresh"], f"must be < occupied_thresh {occ_th:g}")
    mode = d.get("mode", "trinary")
    if mode not in MODES:
        raise _fail(src, "mode", mode, f"unknown mode; valid: {', '.join(MODES)}")
    negate = d.get("negate", 0)
    if negate not in (0, 1) or (not isinstance(negate, (bool, int))):
        raise _fail(src, "negate", negate, "expected 0, 1, true or false")
    image = d["image"]
    if not isinstance(image, str) or not image.strip():
        raise _fail(src, "image", image, "expected a file name")
    ipath = Path(image) if Path(image).is_absolute() else p.parent / image
    isrc = f"{src}: image {image}"
    if not ipath.is_file():
        raise _fail(src, "image", image, f"no such image file ({ipath})")
    shade, alpha = read_image(ipath, isrc)
    occupied, unk = _classify(shade, alpha, mode, bool(negate), occ_th, free_th)
    if unknown not in ("blocked", "free"):
        raise WorldError(f"{src}: unknown pixels must be 'blocked' or 'free' (got {unknown!r})")
    blocked = occupied | unk if unknown == "blocked" else occupied
    return OccupancyGrid(blocked, res, (org[0], org[1]), src, unk)


def write_map(
    path: str | Path,
    image: np.ndarray,
    resolution: float,
    origin: tuple[float, float] = (0.0, 0.0),
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
) -> Path:
    """Write an 8-bit grey image as a binary PGM plus its map_server YAML (trinary, not
    negated; ``path`` is the YAML file, the PGM gets the same stem). Returns the YAML path."""
    p = Path(path)
    img = np.asarray(image, dtype=np.uint8)
    h, w = img.shape
    pgm = p.with_suffix(".pgm")
    pgm.write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    p.write_text(
        f"image: {pgm.name}\nmode: trinary\nresolution: {resolution}\n"
        f"origin: [{origin[0]}, {origin[1]}, 0.0]\nnegate: 0\n"
        f"occupied_thresh: {occupied_thresh}\nfree_thresh: {free_thresh}\n"
    )
    return p
