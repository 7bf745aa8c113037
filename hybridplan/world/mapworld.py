"""The map hook of the world model: a world file with ``map: FILE.yaml`` (relative to the
world file) instead of ``bounds`` and ``obstacles``; an optional ``bounds`` crops the map and
``unknown: free`` makes unknown pixels free. Everything else is as for polygon worlds."""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

from ..errors import WorldError
from .gridpoly import grid_obstacles
from .mappose import body_of, grid_gap, open_about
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
    plain = grid_obstacles(grid, bounds)
    pieces, region = _open_about_poses(grid, tuple(bounds), *plain, data, source)
    out = dict(data)
    out["bounds"] = list(bounds)
    out["obstacles"] = pieces
    out["_region"] = region
    out["_map_plain"] = plain
    return grid, out


class _Robot(NamedTuple):
    """What :func:`~hybridplan.world.mappose.body_of` reads of a world."""

    robot: Any
    safety_margin: float
    clearance: float


def _open_about_poses(grid, bounds, pieces, region, data: dict, source: str):
    """The pieces and region with the exact blocked squares about each start or goal that
    keeps its clearance in the grid but not from the conservative polygons (see
    :mod:`~hybridplan.world.mappose`). Values that do not parse are left to the world model,
    which reports them."""
    from .model import _Ctx, _number, _robot, parse_pose

    try:
        robot = _robot(_Ctx(source), data.get("robot"))
        margin = _number(_Ctx(source), "safety_margin", data.get("safety_margin", 0.2), nonneg=True)
        poses = [parse_pose(k, data[k], source) for k in ("start", "goal") if k in data]
    except WorldError:
        return pieces, region
    return _open_poses(
        grid, bounds, pieces, region, _Robot(robot, margin, margin + robot.circumradius), poses
    )


def _open_poses(grid, bounds, pieces, region, who: _Robot, poses):
    """:func:`_open_about_poses` for parsed poses and robot."""
    for pose in poses:
        body = body_of(who, pose)
        if grid_gap(grid, body, bounds).distance < body.need - 1e-9:
            continue  # refused by check_poses
        if region.is_empty or region.distance(body.shape) >= body.need:
            continue
        pieces, region = open_about(grid, pieces, region, body, bounds)
    return pieces, region


def map_world_for_poses(world, start, goal):
    """The map world ``world`` with other start and goal poses, its obstacles those a fresh
    load with these poses would have: the map's polygons, with the exact blocked squares
    about a pose that keeps its clearance in the grid but not from the polygons.

    Parameters
    ----------
    world : World
        A map world (``world.grid`` set) as loaded.
    start, goal : Pose

    Returns
    -------
    World
        ``world.with_poses(start, goal)`` (sharing the map's values) when the polygons of
        the map need no opening for either pose; else a world of its own.
    """
    import dataclasses

    pieces, region = world.__dict__.get("_map_plain", (list(world.obstacles), None))
    if region is None:
        region = world.obstacle_region
    who = _Robot(world.robot, world.safety_margin, world.clearance)
    opened = _open_poses(world.grid, tuple(world.bounds), pieces, region, who, (start, goal))
    as_loaded = len(pieces) == len(world.obstacles) and all(
        a is b for a, b in zip(pieces, world.obstacles, strict=True)
    )
    if opened[1] is region and as_loaded:
        return world.with_poses(start, goal)  # the map's own polygons, as loaded
    out = dataclasses.replace(world, start=start, goal=goal, obstacles=tuple(opened[0]))
    out.__dict__["obstacle_region"] = opened[1]
    out.__dict__["_map_plain"] = (pieces, region)
    return out


def check_poses(world, data: dict, source: str) -> None:
    """Refuse a start or goal on a blocked (occupied or unknown) pixel, or whose body comes
    closer than its required distance to a blocked pixel square or the map's edge (distances
    from the grid itself, :mod:`~hybridplan.world.mappose`); the message names the pixel and
    the distance."""
    grid = world.grid
    h, w = grid.blocked.shape
    for key, pose in (("start", world.start), ("goal", world.goal)):
        r, c = (int(v[0]) for v in grid.pixel_of(pose.xy[None]))
        if not (0 <= r < h and 0 <= c < w):
            continue  # outside the bounds: reported by the world model
        if grid.blocked[r, c]:
            raise _fail(
                source,
                key,
                data[key],
                f"lies on an {_kind(grid, r, c)} pixel (row {r}, column {c}) of the map",
            )
        body = body_of(world, pose)
        gap = grid_gap(grid, body, world.bounds)
        if gap.distance >= body.need - 1e-9:
            continue
        if gap.pixel is None:
            near = "the edge of the map (the world's bounds)"
        else:
            pr, pc = gap.pixel
            x0, y0, res = (
                grid.origin[0] + pc * grid.resolution,
                grid.origin[1] + (h - 1 - pr) * grid.resolution,
                grid.resolution,
            )
            near = (
                f"the {_kind(grid, pr, pc)} pixel (row {pr}, column {pc}; "
                f"x {x0:g} to {x0 + res:g}, y {y0:g} to {y0 + res:g} m) of the map"
            )
        need = (
            f"safety_margin = {body.need:.3f} m"
            if body.terms.startswith("the footprint")
            else f"safety_margin + robot size = {body.need:.3f} m"
        )
        hint = ""
        if world.robot.footprint is not None and pose.yaw is None:
            hint = "; without a yaw the disc about the reference point is used: give [x, y, yaw]"
        raise _fail(
            source,
            key,
            data[key],
            f"{body.terms} is {gap.distance:.3f} m from {near}, closer than {need}{hint}",
        )


def _kind(grid, r: int, c: int) -> str:
    return "unknown" if grid.unknown is not None and grid.unknown[r, c] else "occupied"
