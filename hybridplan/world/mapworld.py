"""The map hook of the world model: a world file with ``map: FILE.yaml`` (relative to the
world file) instead of ``bounds`` and ``obstacles``; an optional ``bounds`` crops the map and
``unknown: free`` makes unknown pixels free. Everything else is as for polygon worlds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import WorldError
from .gridpoly import grid_obstacles
from .maps import OccupancyGrid, load_map

__all__ = ["map_bounds_and_obstacles", "check_poses"]


def _fail(source: str, key: str, value: Any, problem: str) -> WorldError:
    v = repr(value)
    return WorldError(
        f"{source}: key '{key}': {problem} (got {v[:77] + '...' if len(v) > 80 else v})"
    )


def map_bounds_and_obstacles(data: dict, source: str) -> tuple[OccupancyGrid, dict]:
    """Load the map of a world description; returns the (cropped) grid and a copy of
    ``data`` with ``bounds`` and ``obstacles`` (convex pieces [m]) filled in.

    Raises
    ------
    WorldError
        Bad ``map`` / ``unknown`` / ``bounds`` values, ``obstacles`` given with ``map``, or any
        problem of the map itself (:func:`~hybridplan.world.maps.load_map`).
    """
    from .model import _Ctx, _point_list

    if "map" not in data:
        raise _fail(source, "unknown", data["unknown"], "only a map world has unknown pixels")
    if "obstacles" in data:
        raise _fail(source, "obstacles", "...", "give either 'map' or 'obstacles', not both")
    ref = data["map"]
    if not isinstance(ref, str) or not ref.strip():
        raise _fail(source, "map", ref, "expected the path of a map_server YAML file")
    unknown = data.get("unknown", "blocked")
    if unknown not in ("blocked", "free"):
        raise _fail(source, "unknown", unknown, "expected 'blocked' or 'free'")
    base = Path(source).parent if source != "<dict>" else Path(".")
    path = Path(ref) if Path(ref).is_absolute() else base / ref
    if not path.is_file():
        raise _fail(source, "map", ref, f"no such map file ({path})")
    grid = load_map(path, unknown=unknown)
    ext = grid.extent
    if "bounds" in data:
        b = _point_list(_Ctx(source), "bounds", data["bounds"], lengths=(4,))
        tol = 1e-9 * max(1.0, *map(abs, ext))
        if not (b[0] < b[2] and b[1] < b[3]):
            raise _fail(source, "bounds", data["bounds"], "need xmin < xmax and ymin < ymax")
        if b[0] < ext[0] - tol or b[1] < ext[1] - tol or b[2] > ext[2] + tol or b[3] > ext[3] + tol:
            raise _fail(
                source, "bounds", data["bounds"], f"must lie within the map's extent {list(ext)}"
            )
        grid = grid.crop(tuple(b))
        bounds = tuple(b)
    else:
        bounds = ext
    pieces, region = grid_obstacles(grid, bounds)
    out = dict(data)
    out["bounds"] = list(bounds)
    out["obstacles"] = pieces
    out["_region"] = region
    return grid, out


def check_poses(world, data: dict, source: str) -> None:
    """Refuse a start or goal on a blocked (occupied or unknown) pixel, or closer than the
    world's clearance to one (distances from the grid itself)."""
    grid = world.grid
    h, w = grid.blocked.shape
    for key, pose in (("start", world.start), ("goal", world.goal)):
        r, c = (int(v[0]) for v in grid.pixel_of(pose.xy[None]))
        if not (0 <= r < h and 0 <= c < w):
            continue  # outside the bounds: reported by the world model
        if grid.blocked[r, c]:
            kind = "unknown" if grid.unknown is not None and grid.unknown[r, c] else "occupied"
            raise _fail(
                source, key, data[key], f"lies on an {kind} pixel (row {r}, column {c}) of the map"
            )
        if world.robot.footprint is not None and pose.yaw is not None:
            continue  # the footprint at its pose: checked against the obstacles by the model
        d = grid.near_blocked(pose.xy, world.clearance + grid.resolution)
        if d < world.clearance - 1e-9:
            raise _fail(
                source,
                key,
                data[key],
                f"is {d:.3f} m from a blocked pixel of the map, closer than "
                f"safety_margin + robot size = {world.clearance:.3f} m",
            )
