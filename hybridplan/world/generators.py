"""Generators of world descriptions: random obstacle fields and scalable benchmark worlds.

Every generator returns a plain ``dict`` in the world-file format, accepted by
:func:`~hybridplan.world.model.world_from_dict` and written to YAML by :func:`world_to_yaml`.
All lengths are in metres. Generation is deterministic: the same arguments give the same world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import LineString, MultiPoint, Point, Polygon, box

from ..errors import WorldError
from .aisles import aisle_world

__all__ = [
    "aisle_world",
    "random_convex_polygon",
    "random_world",
    "field_world",
    "corridor_world",
    "slalom_world",
    "grid_world",
    "random_heading_world",
    "start_goal_connected",
    "world_to_yaml",
]

#: Decimals kept in generated coordinates (1 mm): short, readable YAML that round-trips exactly.
DECIMALS = 3


def _round_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of ``points`` rounded to :data:`DECIMALS`, CCW, without a closing vertex."""
    pts = np.round(np.asarray(points, dtype=float), DECIMALS)
    hull = MultiPoint(pts).convex_hull
    if not isinstance(hull, Polygon) or hull.area <= 0:
        return np.zeros((0, 2))
    v = np.asarray(shapely.orient_polygons(hull).exterior.coords)[:-1]
    return v


def random_convex_polygon(
    rng: np.random.Generator,
    center: Sequence[float],
    size: float,
    kind: str | None = None,
) -> np.ndarray:
    """A random convex polygon inside the disc of radius ``size`` [m] about ``center`` [m].

    Parameters
    ----------
    rng : numpy.random.Generator
    center : (2,) sequence
        Centre of the bounding disc [m].
    size : float
        Radius of the bounding disc [m].
    kind : {"hull", "regular"} or None
        ``"hull"``: convex hull of 5-10 random points, stretched and rotated; ``"regular"``:
        a regular 3- to 8-gon with jittered angles and radii; None picks one at random.

    Returns
    -------
    numpy.ndarray
        ``(K, 2)`` CCW vertices (K >= 3), rounded to 1 mm.
    """
    if kind is None:
        kind = "hull" if rng.random() < 0.5 else "regular"
    c = np.asarray(center, dtype=float)
    for _ in range(100):
        if kind == "hull":
            n = int(rng.integers(5, 11))
            ang = rng.uniform(0, 2 * np.pi, n)
            rad = size * np.sqrt(rng.uniform(0.15, 1.0, n))
            pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
            stretch = rng.uniform(0.4, 1.0)  # elongated shapes, then a random rotation
            pts[:, 1] *= stretch
            th = rng.uniform(0, np.pi)
            rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            pts = pts @ rot.T
        elif kind == "regular":
            k = int(rng.integers(3, 9))
            step = 2 * np.pi / k
            ang = rng.uniform(0, 2 * np.pi) + step * np.arange(k)
            ang = ang + rng.uniform(-0.2, 0.2, k) * step
            rad = size * rng.uniform(0.8, 1.0, k)
            pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
        else:
            raise WorldError(f"unknown polygon kind {kind!r}; valid: 'hull', 'regular'")
        v = _round_hull(c + pts)
        if len(v) >= 3 and Polygon(v).area > 0.05 * size * size:
            return v
    raise WorldError(f"could not draw a convex polygon of size {size} m")  # pragma: no cover


def start_goal_connected(world) -> bool:
    """True when start and goal lie in one connected component of the eroded free space.

    The region is the one the smoother decomposes: the free space eroded by
    ``world.clearance`` (:func:`hybridplan.cells.decomposition.eroded_free_space`).
    """
    from ..cells.decomposition import eroded_free_space
    from ..geometry import polygons_of

    region = eroded_free_space(world, world.clearance) if world.clearance > 0 else world.free_space
    s, g = Point(world.start.x, world.start.y), Point(world.goal.x, world.goal.y)
    for poly in polygons_of(region):
        if poly.distance(s) <= 1e-9:
            return poly.distance(g) <= 1e-9
    return False


def _clearance_of(points: np.ndarray, bounds, obstacles) -> np.ndarray:
    """Distance [m] of each point to the nearest obstacle or bound (negative: inside one)."""
    xmin, ymin, xmax, ymax = bounds
    d = np.min(
        np.column_stack(
            [points[:, 0] - xmin, xmax - points[:, 0], points[:, 1] - ymin, ymax - points[:, 1]]
        ),
        axis=1,
    )
    if obstacles:
        union = shapely.union_all([Polygon(o) for o in obstacles])
        pts = shapely.points(points)
        d_obs = np.where(shapely.intersects(pts, union), -1.0, shapely.distance(pts, union))
        d = np.minimum(d, d_obs)
    return d


def _candidates(rng, bounds, obstacles, band, r: float, tries: int = 400) -> np.ndarray:
    """Points of the band ``(x0, y0, x1, y1)`` at >= r from everything, in draw order."""
    x0, y0, x1, y1 = band
    pts = np.round(
        np.column_stack([rng.uniform(x0, x1, tries), rng.uniform(y0, y1, tries)]), DECIMALS
    )
    return pts[_clearance_of(pts, bounds, obstacles) >= r]


def _lead_clear(p: np.ndarray, direction: np.ndarray, lead: float, r: float, bounds, union) -> bool:
    """True when the segment from ``p`` over ``lead`` [m] along ``direction`` keeps >= r."""
    q = p + lead * direction
    xmin, ymin, xmax, ymax = bounds
    if not (xmin + r <= q[0] <= xmax - r and ymin + r <= q[1] <= ymax - r):
        return False
    return union is None or LineString([p, q]).distance(union) >= r


def _start_goal(rng, bounds, obstacles, band: float, r: float, extra: float, lead: float):
    """A start in the left band and a goal in the right band, headed along start->goal, with
    a straight lead-out (start) and lead-in (goal) of ``lead`` [m] that keeps >= r."""
    xmin, ymin, xmax, ymax = bounds
    starts = _candidates(rng, bounds, obstacles, (xmin, ymin, xmin + band, ymax), r + extra)
    goals = _candidates(rng, bounds, obstacles, (xmax - band, ymin, xmax, ymax), r + extra)
    union = shapely.union_all([Polygon(o) for o in obstacles]) if obstacles else None
    for s, g in zip(starts, goals, strict=False):
        u = (g - s) / np.linalg.norm(g - s)
        if _lead_clear(s, u, lead, r, bounds, union) and _lead_clear(g, -u, lead, r, bounds, union):
            return s, g
    return None, None


def _base(name, bounds, obstacles, start, goal, margin, robot_radius, lam) -> dict[str, Any]:
    return {
        "name": name,
        "bounds": [float(v) for v in bounds],
        "safety_margin": float(margin),
        "smoother": {"lambda": float(lam)},
        "robot": {
            "radius": float(robot_radius),
            "wheelbase": 0.35,
            "max_steering_deg": 35.0,
            "max_speed": 1.0,
        },
        "start": [float(v) for v in start],
        "goal": [float(v) for v in goal],
        "obstacles": [np.asarray(o, dtype=float).tolist() for o in obstacles],
    }


def _check_random_args(bounds, n_obstacles, size, margin, robot_radius, extra, lead):
    """The bounds of :func:`random_world` as floats, after checking its arguments."""
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    if not (xmin < xmax and ymin < ymax):
        raise WorldError(f"random_world: need xmin < xmax and ymin < ymax (got {list(bounds)})")
    if n_obstacles < 0:
        raise WorldError(f"random_world: n_obstacles must be >= 0 (got {n_obstacles})")
    if not (0 < size[0] <= size[1]):
        raise WorldError(f"random_world: need 0 < size[0] <= size[1] (got {size})")
    for key, v in (
        ("margin", margin),
        ("robot_radius", robot_radius),
        ("extra", extra),
        ("lead", lead),
    ):
        if not (math.isfinite(v) and v >= 0):
            raise WorldError(f"random_world: {key} must be a finite number >= 0 (got {v})")
    return xmin, ymin, xmax, ymax


def _draw_obstacles(rng, n_obstacles: int, bounds, size, separation) -> list[np.ndarray]:
    """``n_obstacles`` random convex polygons in ``bounds`` (with ``separation``: at least
    that gap from one another and from the bounds; fewer if they do not fit)."""
    xmin, ymin, xmax, ymax = bounds
    obstacles: list[np.ndarray] = []
    for _ in range(n_obstacles if separation is None else 20 * n_obstacles):
        if len(obstacles) == n_obstacles:
            break
        s = rng.uniform(*size)
        c = rng.uniform([xmin, ymin], [xmax, ymax])
        poly = random_convex_polygon(rng, c, s)
        if separation is not None:
            p = Polygon(poly)
            inner = box(xmin + separation, ymin + separation, xmax - separation, ymax - separation)
            if not inner.contains(p) or any(p.distance(Polygon(o)) < separation for o in obstacles):
                continue
        obstacles.append(poly)
    return obstacles


def random_world(
    seed: int,
    n_obstacles: int = 12,
    bounds: Sequence[float] = (0.0, 0.0, 20.0, 14.0),
    margin: float = 0.2,
    robot_radius: float = 0.0,
    size: tuple[float, float] = (0.4, 1.5),
    separation: float | None = None,
    extra: float = 0.1,
    lead: float = 1.0,
    lam: float = 10.0,
    max_attempts: int = 50,
    name: str | None = None,
) -> dict[str, Any]:
    """A random field of convex obstacles with a reachable start and goal.

    Obstacle centres are uniform in ``bounds`` (obstacles may overlap one another and stick
    out of the bounds unless ``separation`` is given; the world model merges and clips them).
    The start is drawn in the left 15 % of the bounds and the goal in the right 15 %, each at
    >= ``margin + robot_radius + extra`` from every obstacle and bound, headed along the
    start-to-goal line, with a clear straight ``lead`` out of the start and into the goal.
    The world is accepted when start and goal lie in one connected component of the free
    space eroded by ``margin + robot_radius``; otherwise it is redrawn with the derived
    generator ``numpy.random.default_rng([seed, attempt])``.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng`` (same seed, same world).
    n_obstacles : int
        Number of obstacles drawn (>= 0).
    bounds : (xmin, ymin, xmax, ymax)
        Workspace [m].
    margin : float
        ``safety_margin`` of the world [m].
    robot_radius : float
        Disc-robot radius [m].
    size : (float, float)
        Range of the obstacles' circumradii [m].
    separation : float or None
        When given, obstacles keep at least this gap [m] from one another and from the
        bounds (a field of isolated convex obstacles); fewer than ``n_obstacles`` are placed
        if they do not fit.
    extra : float
        Extra clearance [m] of the start and goal beyond ``margin + robot_radius``.
    lead : float
        Length [m] of the straight lead-out from the start and lead-in to the goal, along
        their heading, that must keep ``margin + robot_radius`` (so that a curvature-limited
        robot is not placed facing a nearby obstacle).
    lam : float
        Weight lambda of the PWB objective.
    max_attempts : int
        Redraws before giving up.
    name : str or None
        World name (default ``"random-<seed>"``).

    Returns
    -------
    dict
        A world description for :func:`~hybridplan.world.model.world_from_dict`.

    Raises
    ------
    WorldError
        On invalid parameters, or when no connected world was drawn in ``max_attempts``.
    """
    from .model import world_from_dict

    xmin, ymin, xmax, ymax = _check_random_args(
        bounds, n_obstacles, size, margin, robot_radius, extra, lead
    )
    r = margin + robot_radius
    band = 0.15 * (xmax - xmin)
    name = name or f"random-{seed}"
    for attempt in range(max_attempts):
        rng = np.random.default_rng(seed if attempt == 0 else [seed, attempt])
        obstacles = _draw_obstacles(rng, n_obstacles, (xmin, ymin, xmax, ymax), size, separation)
        start, goal = _start_goal(rng, (xmin, ymin, xmax, ymax), obstacles, band, r, extra, lead)
        if start is None or goal is None:
            continue
        yaw = round(math.atan2(goal[1] - start[1], goal[0] - start[0]), DECIMALS)
        data = _base(
            name,
            (xmin, ymin, xmax, ymax),
            obstacles,
            [*start, yaw],
            [*goal, yaw],
            margin,
            robot_radius,
            lam,
        )
        if start_goal_connected(world_from_dict(data)):
            return data
    raise WorldError(
        f"random_world(seed={seed}): no world with a connected start and goal in "
        f"{max_attempts} attempts; use fewer or smaller obstacles or a smaller margin"
    )


def field_world(
    n_obstacles: int,
    seed: int = 0,
    rows: int = 3,
    pitch: float = 2.5,
    margin: float = 0.2,
    robot_radius: float = 0.0,
) -> dict[str, Any]:
    """A long strip of ``n_obstacles`` isolated convex obstacles, for scaling benchmarks.

    Obstacles sit on a jittered grid of ``rows`` rows and ``ceil(n / rows)`` columns, one per
    ``pitch`` x ``pitch`` square [m], with circumradius <= 0.3 ``pitch`` and jitter <= 0.08
    ``pitch``, so that neighbours stay >= 0.24 ``pitch`` apart: every gap is passable when
    ``2 (margin + robot_radius) < 0.24 pitch``. The start is at the left end, the goal at the
    right end. A polygon with K vertices adds K + 2 triangles, so the triangular decomposition
    has about ``2 + 7.5 n`` cells.
    """
    if n_obstacles < 0 or rows < 1:
        raise WorldError(
            f"field_world: need n_obstacles >= 0 and rows >= 1 (got {n_obstacles}, {rows})"
        )
    rng = np.random.default_rng(seed)
    cols = max(1, math.ceil(n_obstacles / rows))
    obstacles = []
    for i in range(n_obstacles):
        col, row = divmod(i, rows)
        c = np.array([(col + 1.0) * pitch, (row + 0.5) * pitch])
        c += rng.uniform(-0.08, 0.08, 2) * pitch
        obstacles.append(random_convex_polygon(rng, c, rng.uniform(0.15, 0.3) * pitch))
    width, height = (cols + 1.0) * pitch, rows * pitch
    y = round(0.5 * height, DECIMALS)
    return _base(
        f"field-{n_obstacles}",
        (0.0, 0.0, width, height),
        obstacles,
        [0.3 * pitch, y, 0.0],
        [width - 0.3 * pitch, y, 0.0],
        margin,
        robot_radius,
        10.0,
    )


def corridor_world(
    n_cells: int,
    width: float = 3.0,
    spacing: float = 2.0,
    gap: float = 1.0,
    thickness: float = 0.2,
    margin: float = 0.2,
    robot_radius: float = 0.0,
) -> dict[str, Any]:
    """A long corridor of baffles alternating from the bottom and top walls, for benchmarks.

    ``b = max(1, round((n_cells - 2) / 4))`` baffles of ``thickness`` [m], ``spacing`` [m]
    apart, each leaving a ``gap`` [m] to the opposite wall: the route zig-zags through every
    gap. The free space is a simple polygon with ``4 + 4 b`` vertices, so its triangular
    decomposition has ``2 + 4 b ~ n_cells`` cells.
    """
    if n_cells < 1:
        raise WorldError(f"corridor_world: n_cells must be >= 1 (got {n_cells})")
    if not 0 < gap < width:
        raise WorldError(f"corridor_world: need 0 < gap < width (got gap {gap}, width {width})")
    b = max(1, round((n_cells - 2) / 4))
    length = (b + 1) * spacing
    h = width - gap
    obstacles = []
    for i in range(b):
        x0 = (i + 1) * spacing - 0.5 * thickness
        x1 = x0 + thickness
        y0, y1 = (0.0, h) if i % 2 == 0 else (width - h, width)
        obstacles.append(np.round([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], DECIMALS))
    y = round(0.5 * width, DECIMALS)
    return _base(
        f"corridor-{n_cells}",
        (0.0, 0.0, length, width),
        obstacles,
        [0.5 * spacing, y, 0.0],
        [length - 0.5 * spacing, y, 0.0],
        margin,
        robot_radius,
        10.0,
    )


def grid_world(nx: int, ny: int, side: float = 0.2, pitch: float = 1.0) -> dict[str, Any]:
    """``nx * ny`` squares of ``side`` [m] on a ``pitch`` [m] grid, start and goal in opposite
    corners between four squares (every gap ``pitch - side`` wide), margin 0.2 m: a world
    with many obstacles for scaling runs."""
    lo, hi = 0.5 * (pitch - side), 0.5 * (pitch + side)
    obstacles = [
        [[i + lo, j + lo], [i + hi, j + lo], [i + hi, j + hi], [i + lo, j + hi]]
        for i in range(nx)
        for j in range(ny)
    ]
    return {
        "name": f"grid-{nx * ny}",
        "bounds": [0.0, 0.0, float(nx), float(ny)],
        "obstacles": obstacles,
        "start": [1.0, 1.0, 0.0],
        "goal": [nx - 1.0, ny - 1.0, 0.0],
        "safety_margin": 0.2,
    }


def slalom_world(
    n_gates: int,
    pitch: float = 3.0,
    height: float = 8.0,
    gate: tuple[float, float] = (0.6, 5.0),
    margin: float = 0.2,
    lam: float = 10.0,
) -> dict[str, Any]:
    """A slalom of ``n_gates`` gates, for scaling benchmarks of the whole pipeline.

    Bounds ``[0, 0, pitch (n + 1), height]`` [m]; gate ``i`` is a ``gate[0]`` x ``gate[1]`` [m]
    box centred at ``x = pitch (i + 1)``, standing on the floor for even ``i`` and hanging from
    the ceiling for odd ``i``, so the route weaves over and under every gate. The start is
    ``(pitch / 3, 1)``, the goal ``(pitch (n + 1) - 1, 1)`` after a ceiling gate (``n`` even) or
    ``(.., height - 1)`` after a floor gate. The defaults are the slalom of issue 16: bounds
    ``[0, 0, 3n + 3, 8]``, 0.6 x 5 m gates at ``x = 3 + 3i``, start (1, 1), goal
    ``(3n + 2, 1 or 7)``, margin 0.2 m, lambda 10.
    """
    w, h = gate
    if n_gates < 1 or not (0 < w < pitch and 0 < h < height):
        raise WorldError(
            f"slalom_world: need n_gates >= 1, 0 < gate width < pitch and 0 < gate height < "
            f"height (got {n_gates}, gate {gate}, pitch {pitch}, height {height})"
        )
    obstacles = []
    for i in range(n_gates):
        x0, x1 = pitch * (i + 1) - 0.5 * w, pitch * (i + 1) + 0.5 * w
        y0, y1 = (0.0, h) if i % 2 == 0 else (height - h, height)
        obstacles.append(np.round([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], DECIMALS))
    length = pitch * (n_gates + 1)
    goal_y = 1.0 if n_gates % 2 == 0 else height - 1.0
    return _base(
        f"slalom-{n_gates}",
        (0.0, 0.0, length, height),
        obstacles,
        [round(pitch / 3.0, DECIMALS), 1.0, 0.0],
        [length - 1.0, goal_y, 0.0],
        margin,
        0.0,
        lam,
    )


def random_heading_world(
    seed: int,
    size: tuple[float, float] = (10.0, 30.0),
    n_obstacles: tuple[int, int] = (3, 25),
    margin: tuple[float, float] = (0.1, 0.3),
    robot_radius: tuple[float, float] = (0.0, 0.3),
    obstacle_size: tuple[float, float] = (0.5, 2.5),
    pose_room: float = 0.3,
    max_attempts: int = 50,
) -> dict[str, Any]:
    """A square world whose start and goal poses have random headings, often facing a wall.

    The side is uniform in ``size`` [m], the number of convex obstacles uniform in
    ``n_obstacles`` (integers, both ends included), the safety margin and the disc robot's
    radius uniform in their ranges [m]. The start is at (1, 1) and the goal 1 m from the
    opposite corner, both with a uniform random yaw in [-pi, pi): a robot parked nose-in, or
    a goal to be reached backing in. Obstacles (circumradius uniform in ``obstacle_size``
    [m]) keep ``margin + radius + pose_room`` from both poses; the world is accepted when
    start and goal lie in one connected component of the free space eroded by
    ``margin + radius``, otherwise redrawn with ``numpy.random.default_rng([seed, attempt])``.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng`` (same seed, same world).
    size, n_obstacles, margin, robot_radius, obstacle_size : (low, high)
        Ranges of the side [m], obstacle count, ``safety_margin`` [m], robot radius [m] and
        obstacle circumradius [m].
    pose_room : float
        Extra free room [m] around the start and goal positions, beyond the clearance.
    max_attempts : int
        Redraws before giving up.

    Returns
    -------
    dict
        A world description for :func:`~hybridplan.world.model.world_from_dict`.

    Raises
    ------
    WorldError
        On invalid ranges, or when no connected world was drawn in ``max_attempts``.
    """
    from .model import world_from_dict

    for key, (lo, hi) in (
        ("size", size),
        ("margin", margin),
        ("robot_radius", robot_radius),
        ("obstacle_size", obstacle_size),
        ("n_obstacles", n_obstacles),
    ):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
            raise WorldError(f"random_heading_world: need 0 <= {key}[0] <= {key}[1] (got {lo, hi})")
    if size[0] < 4.0 or obstacle_size[0] <= 0:
        raise WorldError(
            f"random_heading_world: need size >= 4 m and obstacle_size > 0 (got {size}, "
            f"{obstacle_size})"
        )
    for attempt in range(max_attempts):
        rng = np.random.default_rng(seed if attempt == 0 else [seed, attempt])
        side = round(float(rng.uniform(*size)), 1)
        count = int(rng.integers(n_obstacles[0], n_obstacles[1] + 1))
        eps = round(float(rng.uniform(*margin)), DECIMALS)
        rad = round(float(rng.uniform(*robot_radius)), DECIMALS)
        yaws = np.round(rng.uniform(-math.pi, math.pi, 2), DECIMALS)
        start, goal = np.array([1.0, 1.0]), np.array([side - 1.0, side - 1.0])
        keep = eps + rad + pose_room
        obstacles: list[np.ndarray] = []
        for _ in range(20 * count):
            if len(obstacles) == count:
                break
            c = rng.uniform([0.0, 0.0], [side, side])
            poly = random_convex_polygon(rng, c, float(rng.uniform(*obstacle_size)))
            p = Polygon(poly)
            if p.distance(Point(*start)) >= keep and p.distance(Point(*goal)) >= keep:
                obstacles.append(poly)
        data = _base(
            f"heading-{seed}",
            (0.0, 0.0, side, side),
            obstacles,
            [*start, float(yaws[0])],
            [*goal, float(yaws[1])],
            eps,
            rad,
            10.0,
        )
        if start_goal_connected(world_from_dict(data)):
            return data
    raise WorldError(
        f"random_heading_world(seed={seed}): no world with a connected start and goal in "
        f"{max_attempts} attempts"
    )


def _num(x: Any) -> str:
    return (
        repr(float(x))
        if isinstance(x, float) and not float(x).is_integer()
        else str(int(x) if isinstance(x, float) else x)
    )


def world_to_yaml(data: dict[str, Any], header: str = "") -> str:
    """YAML text of a world description, one obstacle per line, with a ``#`` comment header.

    The text round-trips: ``yaml.safe_load(world_to_yaml(d)) == d`` up to int/float types.
    """
    lines = [f"# {h}".rstrip() for h in header.splitlines()] if header else []
    rest = {k: v for k, v in data.items() if k != "obstacles"}
    body = yaml.safe_dump(rest, default_flow_style=None, sort_keys=False, width=100)
    lines.append(body.rstrip("\n"))
    obstacles = data.get("obstacles") or []
    if obstacles:
        lines.append("obstacles:")
        for o in obstacles:
            pts = ", ".join(f"[{_num(x)}, {_num(y)}]" for x, y in np.asarray(o).tolist())
            lines.append(f"  - [{pts}]")
    else:
        lines.append("obstacles: []")
    return "\n".join(lines) + "\n"
