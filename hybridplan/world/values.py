"""Readers of one value of a world description: a number, a point, a polygon, a set of keys.

Each reader raises :class:`~hybridplan.errors.WorldError` with a message that names the file,
the key and the offending value. Numbers are checked against the plausible ranges of
:mod:`hybridplan.world.ranges`. Lists may be given as lists, tuples or NumPy arrays.
"""

from __future__ import annotations

import difflib
import math
import numbers
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..errors import WorldError
from ..geometry import orient_ccw
from .ranges import check_range

__all__ = [
    "MAX_VERTICES",
    "POSE_KEYS",
    "FREE",
    "Ctx",
    "as_list",
    "number",
    "point_list",
    "pose",
    "polygon",
    "check_keys",
]

#: Largest number of vertices per polygon accepted.
MAX_VERTICES = 10_000
#: Keys of a pose given as a mapping: position and one heading, ``yaw`` [rad] (or
#: :data:`FREE`) or ``yaw_deg`` [deg].
POSE_KEYS = {"x", "y", "yaw", "yaw_deg"}
#: The value of ``yaw`` that says the heading is free.
FREE = "free"


class Ctx:
    """Where the values come from (a file name, or "<dict>"), for error messages."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value: Any, problem: str) -> WorldError:
        """A :class:`WorldError` naming the source, ``key`` and ``value``."""
        v = _show(value)
        return WorldError(f"{self.source}: key '{key}': {problem} (got {v})")


def _show(value: Any) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    v = repr(value)
    return v if len(v) <= 80 else v[:77] + "..."


def as_list(value: Any) -> list | None:
    """``value`` as a Python list when it is a list, a tuple or a NumPy array, else None."""
    if isinstance(value, np.ndarray):
        return value.tolist() if value.ndim > 0 else None
    if isinstance(value, (list, tuple)):
        return list(value)
    return None


def number(ctx: Ctx, key: str, value: Any, *, positive=False, nonneg=False) -> float:
    """A finite real number (Python or NumPy scalar), within the plausible range of ``key``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ctx.fail(key, value, "expected a number")
    try:
        x = float(value)
    except OverflowError:
        raise WorldError(
            f"{ctx.source}: key '{key}': number too large (not a finite float)"
        ) from None
    if not math.isfinite(x):
        raise ctx.fail(key, value, "must be finite (NaN and infinity are not allowed)")
    if positive and x <= 0:
        raise ctx.fail(key, value, "must be > 0")
    if nonneg and x < 0:
        raise ctx.fail(key, value, "must be >= 0")
    return check_range(ctx.source, key, x)


def point_list(ctx: Ctx, key: str, value: Any, lengths=(2,)) -> list[float]:
    """A list of ``lengths`` numbers (e.g. ``[x, y]``)."""
    items = as_list(value)
    if items is None:
        raise ctx.fail(key, value, "expected a list")
    if len(items) not in lengths:
        want = " or ".join(str(n) for n in lengths)
        raise ctx.fail(key, value, f"expected a list of {want} numbers")
    return [number(ctx, f"{key}[{i}]", v) for i, v in enumerate(items)]


def pose(ctx: Ctx, key: str, value: Any) -> tuple[float, float, float | None]:
    """A pose ``(x, y, yaw)`` [m, m, rad] from ``[x, y]``, ``[x, y, yaw]`` or a mapping of
    ``x``, ``y`` and one of ``yaw`` (radians, or ``free``) and ``yaw_deg`` (degrees).

    The heading is wrapped to [-pi, pi] (the nearest multiple of 2 pi subtracted); None when
    it is free (``[x, y]`` or ``yaw: free``). A mapping must name its heading.

    Examples
    --------
    >>> ctx = Ctx("<dict>")
    >>> pose(ctx, "start", [1, 2]), pose(ctx, "start", {"x": 1, "y": 2, "yaw": "free"})
    ((1.0, 2.0, None), (1.0, 2.0, None))
    >>> pose(ctx, "goal", {"x": 1, "y": 2, "yaw_deg": 270})  # wrapped: -90 degrees
    (1.0, 2.0, -1.5707963267948966)
    """
    if not isinstance(value, dict):
        items = as_list(value)
        if items is None:
            raise ctx.fail(key, value, "expected [x, y], [x, y, yaw] or {x, y, yaw}")
        if len(items) == 3 and (items[2] is None or isinstance(items[2], str)):
            free = "a free heading is [x, y], or yaw: free in the mapping form"
            raise ctx.fail(f"{key}[2]", items[2], f"expected a yaw [rad]; {free}")
        vals = point_list(ctx, key, value, lengths=(2, 3))
        yaw = math.remainder(vals[2], 2 * math.pi) if len(vals) == 3 else None
        return vals[0], vals[1], yaw
    check_keys(ctx, {key: value}, {key}, {key: POSE_KEYS})
    for k in ("x", "y"):
        if k not in value:
            raise ctx.fail(f"{key}.{k}", value, "missing: a pose mapping has x, y and a heading")
    x = number(ctx, f"{key}.x", value["x"])
    y = number(ctx, f"{key}.y", value["y"])
    if "yaw" in value and "yaw_deg" in value:
        raise ctx.fail(key, value, "give either 'yaw' [rad] or 'yaw_deg' [deg], not both")
    if "yaw_deg" in value:
        deg = value["yaw_deg"]
        if deg is None or isinstance(deg, str):
            raise ctx.fail(f"{key}.yaw_deg", deg, "expected a number [deg] (free: 'yaw: free')")
        return x, y, math.remainder(math.radians(number(ctx, f"{key}.yaw_deg", deg)), 2 * math.pi)
    if "yaw" not in value:
        raise ctx.fail(
            f"{key}.yaw",
            value,
            "missing: give yaw [rad], yaw_deg [deg], or 'yaw: free' for a free heading",
        )
    yaw = value["yaw"]
    if isinstance(yaw, str) and yaw == FREE:
        return x, y, None
    if yaw is None or isinstance(yaw, str):
        raise ctx.fail(f"{key}.yaw", yaw, f"expected a number [rad] or {FREE}")
    return x, y, math.remainder(number(ctx, f"{key}.yaw", yaw), 2 * math.pi)


def polygon(ctx: Ctx, key: str, value: Any) -> np.ndarray:
    """A simple polygon of at least 3 distinct vertices with non-zero area, CCW ``(K, 2)``."""
    items = as_list(value)
    if items is None:
        raise ctx.fail(key, value, "expected a list of [x, y] vertices")
    if len(items) > MAX_VERTICES:
        raise ctx.fail(key, f"<{len(items)} vertices>", f"at most {MAX_VERTICES} vertices allowed")
    pts = np.array([point_list(ctx, f"{key}[{i}]", p) for i, p in enumerate(items)]).reshape(-1, 2)
    # Drop a repeated closing vertex and consecutive duplicates.
    keep = [i for i in range(len(pts)) if not np.allclose(pts[i], pts[i - 1], atol=1e-12)]
    pts = pts[keep] if len(pts) > 1 else pts
    if len(np.unique(np.round(pts, 12), axis=0)) < 3:
        raise ctx.fail(key, value, "a polygon needs at least 3 distinct vertices")
    poly = Polygon(pts)
    if not poly.is_valid:
        if shapely.make_valid(poly).area < 1e-12:
            raise ctx.fail(key, value, "polygon has zero area")
        reason = shapely.is_valid_reason(poly)
        raise ctx.fail(key, value, f"polygon is not simple ({reason})")
    if abs(poly.area) < 1e-12:
        raise ctx.fail(key, value, "polygon has zero area")
    return orient_ccw(pts)


def check_keys(ctx: Ctx, data: dict, allowed: set[str], sections: dict[str, set[str]]) -> None:
    """Refuse unknown keys, all of them in one message, each with the closest valid key.

    Parameters
    ----------
    ctx : Ctx
        Source of the description.
    data : dict
        The top-level mapping.
    allowed : set of str
        Valid top-level keys.
    sections : dict
        Valid keys of each nested mapping (``{"robot": {...}, "smoother": {...}}``); a section
        that is not a mapping is left for its own reader to refuse.

    Raises
    ------
    WorldError
        Naming every unknown key, e.g. ``unknown keys 'safety_margn' (did you mean
        safety_margin?), 'robot.wheel_base' (did you mean wheelbase?)``.
    """
    bad: list[str] = []
    valid: list[str] = []

    def scan(where: str, d: dict, keys: set[str]) -> None:
        unknown = [k for k in d if k not in keys]
        for k in unknown:
            name = f"{where}.{k}" if where else str(k)
            near = difflib.get_close_matches(str(k), sorted(keys), n=1, cutoff=0.6)
            bad.append(f"'{name}'" + (f" (did you mean {near[0]}?)" if near else ""))
        if unknown:
            valid.append(f"{where or 'top level'}: {', '.join(sorted(keys))}")

    scan("", data, allowed)
    for sec, keys in sections.items():
        if isinstance(data.get(sec), dict):
            scan(sec, data[sec], keys)
    if bad:
        what = "unknown key" if len(bad) == 1 else "unknown keys"
        raise WorldError(f"{ctx.source}: {what} {', '.join(bad)}; valid keys of {'; '.join(valid)}")
