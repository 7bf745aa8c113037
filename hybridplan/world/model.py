"""The world model: bounds, obstacles, robot, start and goal, loaded from YAML and validated once.

Every problem in a world file raises :class:`~hybridplan.errors.WorldError` with a message that
names the file, the key and the offending value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from ..errors import WorldError
from ..geometry import convex_pieces, polygons_of
from .ranges import check_conflicts, check_range
from .values import POSE_KEYS, as_list, check_keys
from .values import Ctx as _Ctx
from .values import number as _number
from .values import point_list as _point_list
from .values import polygon as _polygon
from .values import pose as _pose
from .yamlsafe import load_strict

__all__ = [
    "Robot",
    "Pose",
    "World",
    "load_world",
    "world_from_dict",
    "MAX_FILE_BYTES",
    "DEFAULT_MAX_ACCEL",
]

#: Largest world file accepted [bytes]; larger inputs are refused before parsing.
MAX_FILE_BYTES = 20_000_000
#: Default longitudinal acceleration limit [m/s^2] of the robot: 0 to 1 m/s in 2 s, a
#: warehouse robot's gentle start. ``max_accel: null`` (``Robot(max_accel=None)``) removes the
#: limit, the paper's constant-speed setting.
DEFAULT_MAX_ACCEL = 0.5
#: Largest number of obstacles accepted (vertices per obstacle: ``values.MAX_VERTICES``).
MAX_OBSTACLES = 50_000

_TOP_KEYS = {"name", "bounds", "obstacles", "start", "goal", "robot", "safety_margin", "smoother"}
_TOP_KEYS |= {"map", "unknown"}  # a map world (hybridplan.world.mapworld)
_ROBOT_KEYS = {
    "radius",
    "footprint",
    "wheelbase",
    "max_speed",
    "max_steering_deg",
    "max_accel",
    "max_lat_accel",
    "max_steering_rate_deg",
    "reverse",
    "max_reverse_speed",
}
_SMOOTHER_KEYS = {"lambda", "objective", "smoothness"}
#: PWB objectives: "paper" (squared legs plus lambda times squared chords) and "smooth" (the
#: paper's plus ``smoothness`` times the squared jumps of B'' across the joints).
OBJECTIVES = ("smooth", "paper")
#: Weight of the smoothness term with ``objective: smooth`` (chosen by measurement, README).
DEFAULT_SMOOTHNESS = 5.0


@dataclass(frozen=True)
class Robot:
    """An Ackermann (bicycle-model) robot; the reference point is the rear axle centre.

    Attributes
    ----------
    radius : float
        Radius of a disc robot [m] (0 for a point robot); ignored when ``footprint`` is given.
    footprint : numpy.ndarray or None
        Convex polygon ``(K, 2)`` [m] in the body frame (x forward), about the reference point.
    wheelbase : float
        Distance rear to front axle L [m].
    max_speed : float
        Speed limit [m/s].
    max_steering : float
        Steering-angle limit delta_max [rad].
    max_accel : float or None
        Longitudinal acceleration limit [m/s^2]; default :data:`DEFAULT_MAX_ACCEL`, None for
        none (the paper's constant speed).
    max_lat_accel : float or None
        Lateral acceleration limit [m/s^2], when given.
    max_steering_rate : float or None
        Steering-rate limit [rad/s], when given.
    reverse : bool
        The robot may drive in reverse (default True); False: forward only.
    max_reverse_speed : float or None
        Speed limit in reverse [m/s]; None (default): half of ``max_speed``
        (:attr:`reverse_speed_limit`).

    Examples
    --------
    >>> import hybridplan as hp
    >>> robot = hp.Robot(radius=0.3, wheelbase=0.5)
    >>> robot.circumradius, round(robot.kappa_max, 3), robot.reverse_speed_limit
    (0.3, 1.4, 0.5)
    """

    radius: float = 0.0
    footprint: np.ndarray | None = None
    wheelbase: float = 0.35
    max_speed: float = 1.0
    max_steering: float = math.radians(35.0)
    max_accel: float | None = DEFAULT_MAX_ACCEL
    max_lat_accel: float | None = None
    max_steering_rate: float | None = None
    reverse: bool = True
    max_reverse_speed: float | None = None

    @property
    def reverse_speed_limit(self) -> float:
        """Speed limit in reverse [m/s]: ``max_reverse_speed``, default ``max_speed / 2``."""
        if self.max_reverse_speed is not None:
            return float(self.max_reverse_speed)
        return 0.5 * self.max_speed

    @property
    def circumradius(self) -> float:
        """Radius [m] of the smallest disc about the reference point holding the robot."""
        if self.footprint is not None:
            return float(np.max(np.linalg.norm(self.footprint, axis=1)))
        return float(self.radius)

    @property
    def kappa_max(self) -> float:
        """Curvature limit tan(delta_max) / L [1/m] of the bicycle model."""
        return math.tan(self.max_steering) / self.wheelbase

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        d: dict[str, Any] = {
            "wheelbase": self.wheelbase,
            "max_speed": self.max_speed,
            "max_steering_deg": math.degrees(self.max_steering),
        }
        if self.footprint is not None:
            d["footprint"] = self.footprint.tolist()
        else:
            d["radius"] = self.radius
        d["max_accel"] = self.max_accel  # None written too: it means "no limit"
        if self.max_lat_accel is not None:
            d["max_lat_accel"] = self.max_lat_accel
        if self.max_steering_rate is not None:
            d["max_steering_rate_deg"] = math.degrees(self.max_steering_rate)
        if not self.reverse:  # written only when not the default (keeps old files identical)
            d["reverse"] = False
        if self.max_reverse_speed is not None:
            d["max_reverse_speed"] = self.max_reverse_speed
        return d


@dataclass(frozen=True)
class Pose:
    """A planar pose: position [m] and optional heading ``yaw`` [rad] (None: free heading).

    Attributes
    ----------
    x, y : float
        Position [m].
    yaw : float or None
        Heading [rad] of the body's x axis, counter-clockwise from the world's x axis, in
        [-pi, pi] as loaded; None when the heading is free.

    Examples
    --------
    >>> import hybridplan as hp
    >>> hp.Pose(1.0, 2.0).to_list(), hp.Pose(1.0, 2.0, 0.5).to_list()
    ([1.0, 2.0], [1.0, 2.0, 0.5])
    """

    x: float
    y: float
    yaw: float | None = None

    @property
    def xy(self) -> np.ndarray:
        """Position as a ``(2,)`` array [m]."""
        return np.array([self.x, self.y])

    def to_list(self) -> list[float]:
        """``[x, y]`` or ``[x, y, yaw]``."""
        return [self.x, self.y] if self.yaw is None else [self.x, self.y, self.yaw]


@dataclass(frozen=True, eq=False)
class World:
    """A validated planning problem.

    Attributes
    ----------
    bounds : tuple
        ``(xmin, ymin, xmax, ymax)`` [m].
    obstacles : tuple of numpy.ndarray
        Convex obstacle pieces, CCW ``(K, 2)`` arrays: the input polygons clipped to the
        bounds, merged where they overlap and split into convex parts.
    start, goal : Pose
    robot : Robot
    safety_margin : float
        The paper's epsilon [m].
    lam : float
        Weight lambda of the PWB objective.
    objective : {"smooth", "paper"}
        PWB objective: the paper's, or the paper's plus the smoothness term.
    smoothness : float
        Weight of the smoothness term (used with ``objective="smooth"``).
    name : str
    source : str
        File the world came from ("<dict>" when built in memory).
    grid : OccupancyGrid or None
        The map of a map world (its blocked pixels lie inside ``obstacles``), else None.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> round(world.free_space.area, 2), world.robot.radius
    (84.25, 0.0)
    >>> other = world.with_poses(hp.Pose(1.0, 1.0), hp.Pose(11.0, 7.0))  # same map, new query
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[np.ndarray, ...]
    start: Pose
    goal: Pose
    robot: Robot = field(default_factory=Robot)
    safety_margin: float = 0.2
    lam: float = 10.0
    objective: str = "smooth"
    smoothness: float = DEFAULT_SMOOTHNESS
    name: str = "world"
    source: str = "<dict>"
    grid: Any = None

    def memo(self, key: tuple, make):
        """A value that depends on the map and the robot but not on the poses, computed once
        by ``make()`` and shared by every copy made with :meth:`with_poses`.

        Parameters
        ----------
        key : tuple
            What the value is (e.g. ``("decomposition", kind, clearance)``).
        make : callable
            ``make() -> value``, called on the first request only.

        Returns
        -------
        object
            The stored value.
        """
        store = self.__dict__.setdefault("_memo", {})
        if key not in store:
            store[key] = make()
        return store[key]

    def with_poses(self, start: Pose, goal: Pose) -> World:
        """The same map and robot with other start and goal poses (not validated: see
        :func:`validate_poses`). The copy shares this world's pose-independent values (the
        obstacle union, its index, :meth:`memo`'s store), so nothing about the map is
        computed again.

        Parameters
        ----------
        start, goal : Pose

        Returns
        -------
        World
        """
        out = replace(self, start=start, goal=goal)
        self.__dict__.setdefault("_memo", {})
        for k in ("_memo", "_map_plain", *POSE_INDEPENDENT):
            if k in self.__dict__:
                out.__dict__[k] = self.__dict__[k]
        return out

    @property
    def smoothness_weight(self) -> float:
        """Weight of the PWB smoothness term: 0 with the paper's objective."""
        return 0.0 if self.objective == "paper" else self.smoothness

    @property
    def clearance(self) -> float:
        """Effective margin r = safety_margin + robot circumradius [m] kept by every path point."""
        return self.safety_margin + self.robot.circumradius

    @cached_property
    def obstacle_region(self):
        """Union of the obstacles (shapely geometry)."""
        return unary_union([Polygon(o) for o in self.obstacles]) if self.obstacles else Polygon()

    @cached_property
    def free_space(self):
        """Free space: the bounds minus the obstacles (shapely geometry)."""
        return box(*self.bounds).difference(self.obstacle_region)

    @cached_property
    def obstacle_tree(self):
        """A shapely ``STRtree`` of the parts of :attr:`obstacle_region` (its connected
        obstacles), for nearest-obstacle queries in O(log n) instead of O(n)."""
        return shapely.STRtree(shapely.get_parts(self.obstacle_region))

    @cached_property
    def obstacle_discs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per part of :attr:`obstacle_tree` (same order): a point inside it ``(n, 2)``, the
        centre of its vertices ``(n, 2)`` and the radius about that centre that holds all of
        it ``(n,)`` [m]: distance bounds ``|x - inside| >= d(x, part) >= |x - centre| - radius``
        for :meth:`segments_closer`."""
        parts = self.obstacle_tree.geometries
        inside = shapely.get_coordinates(shapely.point_on_surface(parts))
        xy, owner = shapely.get_coordinates(parts, return_index=True)
        n = len(parts)
        centre = np.stack([np.bincount(owner, xy[:, k], n) for k in (0, 1)], 1)
        centre /= np.bincount(owner, minlength=n)[:, None]
        radius = np.zeros(n)
        np.maximum.at(radius, owner, np.hypot(*(xy - centre[owner]).T))
        return inside, centre, radius

    @cached_property
    def _typical_radius(self) -> float:
        """Median enclosing radius [m] of the obstacle parts (+inf with fewer than
        :data:`PREFILTER_PARTS`): whether :meth:`segments_closer`'s bounds are worth it."""
        if not self.obstacles or len(self.obstacle_tree.geometries) < PREFILTER_PARTS:
            return math.inf
        return float(np.median(self.obstacle_discs[2]))

    def segments_closer(self, a: np.ndarray, b: np.ndarray, distance, lines=None) -> np.ndarray:
        """:meth:`obstacle_closer` of the segments from ``a`` to ``b`` (both ``(K, 2)`` [m]):
        the same answers. A segment is settled by distance bounds to the obstacle parts near
        its bounding box (:attr:`obstacle_discs`; closer for sure when it passes within
        ``distance`` of a point inside a part, clear for sure when it keeps ``distance`` from
        every part's enclosing disc, both with 1e-9 m to spare); only the others go to the
        exact query, so a long chord across a crowded map costs a few vector operations
        instead of a distance to every obstacle near its bounding box. ``lines``: the
        segments as shapely lines, if the caller has them."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        d = np.broadcast_to(np.asarray(distance, float), (len(a),))
        out = np.zeros(len(a), dtype=bool)
        if not self.obstacles or len(a) == 0:
            return out
        if self._typical_radius > self.clearance:
            # few or large obstacles: the bounds settle little, the exact query alone is faster
            lines = shapely.linestrings(np.stack([a, b], 1)) if lines is None else lines
            return self.obstacle_closer(lines, d)
        inside, centre, radius = self.obstacle_discs
        lo, hi = np.minimum(a, b) - d[:, None], np.maximum(a, b) + d[:, None]
        seg, part = self.obstacle_tree.query(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
        near_in = _segment_point_distance(a[seg], b[seg], inside[part])
        near_c = _segment_point_distance(a[seg], b[seg], centre[part]) - radius[part]
        sure = np.zeros(len(a), dtype=bool)
        sure[seg[near_in < d[seg] - 1e-9]] = True
        open_ = np.zeros(len(a), dtype=bool)
        open_[seg[near_c <= d[seg] + 1e-9]] = True
        out[sure] = True
        todo = np.flatnonzero(open_ & ~sure)
        if len(todo):
            sub = shapely.linestrings(np.stack([a[todo], b[todo]], 1)) if lines is None else None
            out[todo] = self.obstacle_closer(sub if lines is None else lines[todo], d[todo])
        return out

    def obstacle_distance(self, geoms) -> np.ndarray:
        """Distance [m] from each shapely geometry of ``geoms`` to the obstacles (0 where it
        meets one; +inf without obstacles).

        The distance to the nearest part of :attr:`obstacle_region`, found with
        :attr:`obstacle_tree`: the same value as ``shapely.distance(geoms, obstacle_region)``,
        whose cost grows with the number of obstacles for every geometry.
        """
        geoms = np.asarray(geoms, dtype=object).reshape(-1)
        out = np.full(len(geoms), np.inf)
        if not self.obstacles or len(geoms) == 0:
            return out
        idx, dist = self.obstacle_tree.query_nearest(geoms, return_distance=True)
        np.minimum.at(out, idx[0], dist)
        return out

    def obstacle_closer(self, geoms, distance) -> np.ndarray:
        """Whether some obstacle is closer than ``distance`` [m] (scalar or one per geometry)
        to each shapely geometry of ``geoms``: ``obstacle_distance(geoms) < distance``,
        answered by an indexed within-distance query (no distance is computed where an
        intersection or a bounding box settles it)."""
        geoms = np.asarray(geoms, dtype=object).reshape(-1)
        out = np.zeros(len(geoms), dtype=bool)
        if not self.obstacles or len(geoms) == 0:
            return out
        # GEOS's within-distance test finds nothing near a zero-length line (its distance is
        # the point's): test such lines as their point
        flat = (shapely.get_type_id(geoms) == 1) & (shapely.length(geoms) == 0)
        if flat.any():
            geoms = geoms.copy()
            geoms[flat] = shapely.get_point(geoms[flat], 0)
        # within (<=) the float just below ``distance`` is closer (<) than ``distance``
        below = np.nextafter(np.broadcast_to(np.asarray(distance, float), out.shape), -np.inf)
        hit = self.obstacle_tree.query(geoms, predicate="dwithin", distance=below)
        out[hit[0]] = True
        return out

    def distance_to_obstacles(
        self, points: np.ndarray, obstacle_distances: np.ndarray | None = None
    ) -> np.ndarray:
        """Distance [m] from each point ``(N, 2)`` to the nearest obstacle or bound (shapely).

        Points inside an obstacle or outside the bounds get a negative distance.
        ``obstacle_distances``, when given, are the points' :meth:`obstacle_distance` values,
        already computed.
        """
        xy = np.asarray(points, dtype=float).reshape(-1, 2)
        pts = shapely.points(xy)
        bnd = box(*self.bounds)
        d_bound = shapely.distance(pts, bnd.exterior)
        inside_b = shapely.contains_xy(bnd, xy)
        d_bound = np.where(inside_b, d_bound, -d_bound)
        if self.obstacles:
            d_obs = (
                self.obstacle_distance(pts)
                if obstacle_distances is None
                else np.array(obstacle_distances, dtype=float)
            )
            inside = np.flatnonzero(d_obs == 0.0)
            if len(inside):  # on or in an obstacle: minus the distance to its boundary
                reg = self.obstacle_region
                hit = inside[shapely.intersects(pts[inside], reg)]
                d_obs[hit] = -shapely.distance(pts[hit], reg.boundary)
            return np.minimum(d_bound, d_obs)
        return d_bound

    def to_dict(self) -> dict[str, Any]:
        """A JSON/YAML-ready description (obstacles as the processed convex pieces)."""
        return {
            "name": self.name,
            "bounds": list(self.bounds),
            "obstacles": [o.tolist() for o in self.obstacles],
            "start": self.start.to_list(),
            "goal": self.goal.to_list(),
            "robot": self.robot.to_dict(),
            "safety_margin": self.safety_margin,
            "smoother": {
                "lambda": self.lam,
                "objective": self.objective,
                "smoothness": self.smoothness,
            },
        }


# --------------------------------------------------------------------------- validation


def _robot(ctx: _Ctx, d: Any) -> Robot:
    if d is None:
        return Robot()
    if not isinstance(d, dict):
        raise ctx.fail("robot", d, "expected a mapping")
    kw: dict[str, Any] = {}
    if "radius" in d and "footprint" in d:
        raise ctx.fail("robot", d, "give either 'radius' or 'footprint', not both")
    if "radius" in d:
        kw["radius"] = _number(ctx, "robot.radius", d["radius"], nonneg=True)
    if "footprint" in d:
        fp = _polygon(ctx, "robot.footprint", d["footprint"])
        from ..geometry import is_convex

        if not is_convex(fp):
            raise ctx.fail("robot.footprint", d["footprint"], "footprint must be convex")
        kw["footprint"] = fp
    if "wheelbase" in d:
        kw["wheelbase"] = _number(ctx, "robot.wheelbase", d["wheelbase"], positive=True)
    if "max_speed" in d:
        kw["max_speed"] = _number(ctx, "robot.max_speed", d["max_speed"], positive=True)
    if "max_steering_deg" in d:
        s = _number(ctx, "robot.max_steering_deg", d["max_steering_deg"], positive=True)
        if s >= 90:
            raise ctx.fail("robot.max_steering_deg", s, "must be in (0, 90)")
        kw["max_steering"] = math.radians(s)
    if "max_accel" in d:  # null: no limit (the paper's constant-speed setting)
        a = d["max_accel"]
        kw["max_accel"] = None if a is None else _number(ctx, "robot.max_accel", a, positive=True)
    if d.get("max_lat_accel") is not None:
        kw["max_lat_accel"] = _number(ctx, "robot.max_lat_accel", d["max_lat_accel"], positive=True)
    if d.get("max_steering_rate_deg") is not None:
        kw["max_steering_rate"] = math.radians(
            _number(ctx, "robot.max_steering_rate_deg", d["max_steering_rate_deg"], positive=True)
        )
    if "reverse" in d:
        if not isinstance(d["reverse"], bool):
            raise ctx.fail("robot.reverse", d["reverse"], "expected true or false")
        kw["reverse"] = d["reverse"]
    if d.get("max_reverse_speed") is not None:
        kw["max_reverse_speed"] = _number(
            ctx, "robot.max_reverse_speed", d["max_reverse_speed"], positive=True
        )
    return Robot(**kw)


def _poses(ctx: _Ctx, data: dict) -> dict[str, Pose]:
    """Start and goal (:func:`parse_pose`; their coincidence is refused by
    :func:`validate_poses`)."""
    return {key: parse_pose(key, data[key], ctx.source) for key in ("start", "goal")}


def world_from_dict(data: Any, source: str = "<dict>") -> World:
    """Validate a parsed world description and build a :class:`World`.

    Parameters
    ----------
    data : dict
        The mapping read from YAML (``docs/world-format.md``); lists may be tuples or NumPy
        arrays.
    source : str
        Name used in error messages (usually the file path); a map world's ``map`` is
        relative to its folder.

    Returns
    -------
    World

    Raises
    ------
    WorldError
        On any invalid key, type or value; unknown keys are named all at once, each with the
        closest valid key.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.world_from_dict({"bounds": [0, 0, 10, 6], "start": [1, 3, 0],
    ...                             "goal": [9, 3, 0], "obstacles": [[[4, 2], [6, 2], [6, 4]]]})
    >>> len(world.obstacles), world.safety_margin, world.name
    (1, 0.2, 'world')
    >>> hp.world_from_dict({"bounds": [0, 0, 10, 6], "start": [1, 3], "goal": [9, 3],
    ...                     "safety_margn": 0.3})
    Traceback (most recent call last):
        ...
    hybridplan.errors.WorldError: <dict>: unknown key 'safety_margn' (did you mean ...
    """
    ctx = _Ctx(source)
    if data is None:
        raise WorldError(f"{source}: the file is empty")
    if not isinstance(data, dict):
        raise WorldError(
            f"{source}: expected a mapping of keys at top level, got {type(data).__name__}"
        )
    sections = {"robot": _ROBOT_KEYS, "smoother": _SMOOTHER_KEYS}
    check_keys(ctx, data, _TOP_KEYS, sections | {"start": POSE_KEYS, "goal": POSE_KEYS})
    grid = None
    if "map" in data or "unknown" in data:
        from .mapworld import map_bounds_and_obstacles

        grid, data = map_bounds_and_obstacles(data, source)
    for req in ("bounds", "start", "goal"):
        if req not in data:
            raise WorldError(
                f"{source}: key '{req}' is missing (required keys: bounds, start, goal)"
            )
    name = data.get("name", Path(source).stem if source != "<dict>" else "world")
    if not isinstance(name, str):
        raise ctx.fail("name", name, "expected a string")
    bounds = _point_list(ctx, "bounds", data["bounds"], lengths=(4,))
    xmin, ymin, xmax, ymax = bounds
    if not (xmin < xmax and ymin < ymax):
        raise ctx.fail("bounds", data["bounds"], "need xmin < xmax and ymin < ymax")
    check_range(source, "bounds (width)", xmax - xmin, table_key="world_size")
    check_range(source, "bounds (height)", ymax - ymin, table_key="world_size")
    margin = _number(ctx, "safety_margin", data.get("safety_margin", 0.2), nonneg=True)
    sm = data.get("smoother")
    sm = {} if sm is None else sm
    if not isinstance(sm, dict):
        raise ctx.fail("smoother", sm, "expected a mapping")
    lam = _number(ctx, "smoother.lambda", sm.get("lambda", 10.0), nonneg=True)
    objective = sm.get("objective", "smooth")
    if objective not in OBJECTIVES:
        raise ctx.fail("smoother.objective", objective, f"expected one of {', '.join(OBJECTIVES)}")
    weight = _number(
        ctx, "smoother.smoothness", sm.get("smoothness", DEFAULT_SMOOTHNESS), nonneg=True
    )
    robot = _robot(ctx, data.get("robot"))
    turning_radius = robot.wheelbase / math.tan(robot.max_steering)
    check_conflicts(source, tuple(bounds), margin + robot.circumradius, turning_radius)

    raw = data.get("obstacles")
    raw = [] if raw is None or grid is not None else as_list(raw)
    if raw is None:
        raise ctx.fail("obstacles", data["obstacles"], "expected a list of polygons")
    if len(raw) > MAX_OBSTACLES:
        raise ctx.fail("obstacles", f"<{len(raw)} polygons>", f"at most {MAX_OBSTACLES} allowed")
    polys = [Polygon(_polygon(ctx, f"obstacles[{i}]", p)) for i, p in enumerate(raw)]
    bound_box = box(*bounds)
    region = unary_union(polys).intersection(bound_box) if polys else Polygon()
    pieces: list[np.ndarray] = [] if grid is None else list(data["obstacles"])
    for p in polygons_of(region):
        p = shapely.set_precision(p, 1e-9) if not p.is_valid else p
        for q in polygons_of(p):
            pieces.extend(convex_pieces(q))

    poses = _poses(ctx, data)
    world = World(
        bounds=(xmin, ymin, xmax, ymax),
        obstacles=tuple(pieces),
        start=poses["start"],
        goal=poses["goal"],
        robot=robot,
        safety_margin=margin,
        lam=lam,
        objective=objective,
        smoothness=weight,
        name=name,
        source=source,
        grid=grid,
    )
    if grid is not None and "_region" in data:  # the union is known: spare rebuilding it
        world.__dict__["obstacle_region"] = data["_region"]
        world.__dict__["_map_plain"] = data["_map_plain"]  # the polygons before any opening
    validate_poses(world, {"start": data["start"], "goal": data["goal"]}, source)
    return world


#: Cached properties of a :class:`World` that do not depend on the poses (shared by
#: :meth:`World.with_poses`).
POSE_INDEPENDENT = (
    "obstacle_region",
    "free_space",
    "obstacle_tree",
    "obstacle_discs",
    "_typical_radius",
)


def parse_pose(key: str, value: Any, source: str = "<dict>") -> Pose:
    """A pose as a world file gives it, or a :class:`Pose` as it is.

    The forms (``docs/conventions.md``): ``[x, y]`` (free heading), ``[x, y, yaw]``
    [m, m, rad], or a mapping ``{x, y, yaw}`` with ``yaw`` [rad] or ``free``, or
    ``{x, y, yaw_deg}`` [deg]. A yaw within one turn either way ([-2 pi, 2 pi], [-360, 360]
    degrees) is accepted and wrapped to [-pi, pi].

    Parameters
    ----------
    key : str
        The pose's name in messages (``start`` or ``goal``).
    value : Pose, sequence of float or dict
    source : str
        Where the value came from (named in messages).

    Raises
    ------
    WorldError
        When it is none of the forms, naming the key (``start.yaw``) and the value.

    Examples
    --------
    >>> parse_pose("start", {"x": 1.0, "y": 2.0, "yaw_deg": 180}) == parse_pose(
    ...     "start", [1.0, 2.0, math.pi])
    True
    >>> parse_pose("goal", {"x": 1.0, "y": 2.0, "yaw": "free"})
    Pose(x=1.0, y=2.0, yaw=None)
    """
    if isinstance(value, Pose):
        return value
    return Pose(*_pose(_Ctx(source), key, value))


def validate_poses(world: World, raw: dict[str, Any], source: str | None = None) -> None:
    """Refuse a start or goal of ``world`` outside the bounds, inside an obstacle, on a
    blocked pixel of its map, or closer than the required clearance.

    Parameters
    ----------
    world : World
    raw : dict
        The values as given for ``start`` and ``goal`` (named in messages).
    source : str, optional
        Where they came from (default: the world's source).

    Raises
    ------
    WorldError
        Naming the source, the key, the value and the distance found.
    """
    source = world.source if source is None else source
    ctx = _Ctx(source)
    if math.hypot(world.goal.x - world.start.x, world.goal.y - world.start.y) < 1e-6:
        raise ctx.fail("goal", raw["goal"], "coincides with the start: there is nothing to plan")
    if world.grid is not None:
        from .mapworld import check_poses

        check_poses(world, raw, source)
    from .poses import check_pose_clearance

    bound_box = box(*world.bounds)
    for key in ("start", "goal"):
        pose = getattr(world, key)
        pt = Point(pose.x, pose.y)
        if not bound_box.covers(pt):
            raise ctx.fail(key, raw[key], f"lies outside the bounds {list(world.bounds)}")
        if world.obstacles and world.obstacle_region.covers(pt):
            raise ctx.fail(key, raw[key], "lies inside an obstacle")
        check_pose_clearance(world, key, raw[key], ctx.fail)


#: :meth:`World.segments_closer` settles segments by distance bounds before the exact query
#: in worlds of at least this many obstacle parts whose median enclosing radius is at most the
#: clearance (small obstacles: the bounds are tight). Measured on the route shortcuts: a
#: 1000-obstacle grid 110 -> 48 ms; a 300-gate slalom (5 m gates) 330 -> 370 ms with the
#: bounds, hence the size rule; the bundled worlds (under 64 parts) 0.2 to 4 ms either way.
PREFILTER_PARTS = 64


def _segment_point_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance [m] from each point ``p`` to the segment from ``a`` to ``b`` (rows ``(K, 2)``)."""
    ab = b - a
    den = np.einsum("ij,ij->i", ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(den > 0, np.einsum("ij,ij->i", p - a, ab) / den, 0.0)
    q = a + np.clip(t, 0.0, 1.0)[:, None] * ab
    return np.hypot(*(p - q).T)


def load_world(path: str | Path) -> World:
    """Load and validate a world from a YAML file (safe loading only: a ``yaml.SafeLoader``
    subclass that also refuses aliases and duplicate keys).

    Parameters
    ----------
    path : str or pathlib.Path
        A world file (``docs/world-format.md``): a polygon world, or a map world whose
        ``map`` is relative to this file.

    Returns
    -------
    World
        The validated world; its ``source`` is ``path``.

    Raises
    ------
    WorldError
        When the file is missing, unreadable, binary, too large, malformed or invalid; the
        message names the file, the key and the value.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> world.name, world.bounds, world.clearance, len(world.obstacles)
    ('sparse', (0.0, 0.0, 12.0, 8.0), 0.2, 8)
    >>> hp.load_world("worlds/no_such.yaml")
    Traceback (most recent call last):
        ...
    hybridplan.errors.WorldError: worlds/no_such.yaml: cannot read the file (No such file ...)
    """
    p = Path(path)
    src = str(path)
    try:
        size = p.stat().st_size
    except OSError as e:
        raise WorldError(f"{src}: cannot read the file ({e.strerror})") from e
    if not p.is_file():
        raise WorldError(f"{src}: not a regular file")
    if size > MAX_FILE_BYTES:
        raise WorldError(f"{src}: file is {size} bytes, larger than the limit of {MAX_FILE_BYTES}")
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise WorldError(f"{src}: cannot read the file ({e.strerror})") from e
    if b"\x00" in raw:
        raise WorldError(f"{src}: binary file, expected YAML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise WorldError(
            f"{src}: not UTF-8 text, expected YAML ({e.reason} at byte {e.start})"
        ) from e
    if not text.strip():
        raise WorldError(f"{src}: the file is empty")
    try:
        data = load_strict(text)
    except (ValueError, OverflowError, RecursionError) as e:
        raise WorldError(f"{src}: malformed YAML: {type(e).__name__}: {str(e)[:100]}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise WorldError(f"{src}: malformed YAML{where}: {problem}") from e
    return world_from_dict(data, source=src)
