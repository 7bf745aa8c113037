"""The stages before smoothing, as values: the decomposition with the start's and goal's cells
(:class:`Prepared`) and the coarse routes that select a cell sequence (:class:`RouteStage`).

A stage that cannot go on returns a :class:`Stop` (a status, a message and what is known so
far) instead of raising: infeasible and no-route are outcomes the caller acts on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..cells.decomposition import Decomposition, decompose
from ..errors import DecompositionError, RoutingError
from ..options import Options
from ..world.model import Pose, World

__all__ = [
    "Stop",
    "Prepared",
    "RouteStage",
    "prepare",
    "lead_points",
    "primary_route",
    "guided_route",
    "graph_cells",
    "user_cells",
    "user_route_warnings",
]


@dataclass(frozen=True, eq=False)
class Stop:
    """A stage ended the plan without a path.

    Attributes
    ----------
    status : {"infeasible", "no_route"}
    message : str
        Why (names the place where the free space is too narrow, or the planner's verdict).
    stage : str
        The stage that stopped (``decompose`` or ``route``).
    seconds : float
        Its wall time [s].
    route : numpy.ndarray or None
        The coarse route, when one was found.
    metrics : dict
        What the stage measured before it stopped (e.g. ``route_length``).
    """

    status: str
    message: str
    stage: str
    seconds: float
    route: np.ndarray | None = None
    metrics: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Prepared:
    """The decomposition the smoother runs in, with the cells of the start and the goal.

    Attributes
    ----------
    dec : Decomposition
        Cells of the free space eroded by ``world.clearance`` (or of the exact free space for
        the paper's safe polytopes).
    start_cell, goal_cell : int
    seconds : float
        Wall time of the decomposition [s].
    """

    dec: Decomposition
    start_cell: int
    goal_cell: int
    seconds: float
    routes: dict = field(default_factory=dict, repr=False)


@dataclass(frozen=True, eq=False)
class RouteStage:
    """A coarse route and the cell sequence it selects.

    Attributes
    ----------
    source : str
        ``ompl``, ``graph``, ``reedsshepp`` or ``user``.
    points : numpy.ndarray
        ``(N, 2)`` route polyline [m] (what ``result.json`` calls ``route``).
    cells : list of int
        The cell sequence (indices into the decomposition).
    seconds : float
        Wall time of planning and locating the cells [s].
    length : float or None
        The planner's route length [m] (OMPL routes).
    """

    source: str
    points: np.ndarray
    cells: list[int]
    seconds: float
    length: float | None = None


def prepare(world: World, options: Options) -> Prepared | Stop:
    """Decompose the free space and locate the start and the goal in it.

    Returns a :class:`Stop` (``infeasible``, naming the narrowest gap) when the eroded free
    space does not connect them.
    """
    from ..routing.graph import cell_components

    t = time.perf_counter()
    try:
        # the paper's way decomposes the exact free space and shifts the cells' rows instead
        eroded = options.polytopes == "eroded"
        dec = decompose(world, options.kind, world.clearance if eroded else 0.0)
    except DecompositionError as e:
        msg = f"no path keeps {world.clearance:.3f} m from obstacles: {e}"
        return Stop("infeasible", msg, "decompose", time.perf_counter() - t)
    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    if s is None or g is None:
        which = "start" if s is None else "goal"
        msg = f"the {which} is not inside the decomposed free space (a bug: please report)"
        if world.robot.footprint is not None:  # its footprint keeps the margin (checked at load)
            msg = (
                f"the {which}'s footprint keeps the margin, but the corridors keep "
                f"{world.clearance:.3f} m (safety_margin + the footprint's circumradius) with "
                f"the reference point, and the {which} is closer than that to an obstacle"
            )
        return Stop("infeasible", msg, "decompose", time.perf_counter() - t)
    comp = cell_components(dec)
    if comp[s] != comp[g]:
        from ..cells.diagnose import blocking_place

        why = blocking_place(world)
        msg = f"no path keeps {world.clearance:.3f} m from obstacles: {why}"
        return Stop("infeasible", msg, "decompose", time.perf_counter() - t)
    return Prepared(dec, s, g, time.perf_counter() - t)


def lead_points(world: World, dec: Decomposition) -> tuple[np.ndarray, np.ndarray]:
    """Points one turning radius ahead of the start and behind the goal along their headings,
    when that straight piece keeps the clearance (else the pose itself)."""
    import shapely

    from ..smoothing.regions import _clearance_ok

    h = 1.0 / world.robot.kappa_max
    out = []
    for pose, sign in ((world.start, 1.0), (world.goal, -1.0)):
        p = pose.xy
        if pose.yaw is not None:
            u = sign * np.array([np.cos(pose.yaw), np.sin(pose.yaw)])
            for f in (1.0, 0.5):
                q = p + f * h * u
                seg = shapely.linestrings(np.array([p, q])[None])
                if _clearance_ok(world, seg, world.clearance)[0] and dec.locate(q) is not None:
                    p = q
                    break
        out.append(p)
    return out[0], out[1]


def graph_cells(world: World, prep: Prepared) -> RouteStage:
    """The shortest portal route over the cells between the lead points (so that the cells
    let the robot leave the start and reach the goal along their headings: no hairpin at
    either end), with the poses themselves at its ends."""
    from ..routing.cells import route_to_cells
    from ..routing.graph import graph_route

    known = prep.routes.get("graph")
    if known is not None:  # planned once per query: a second use costs nothing
        return replace(known, seconds=0.0)
    t = time.perf_counter()
    dec = prep.dec
    lead_out, lead_in = lead_points(world, dec)
    _, pts = graph_route(dec, lead_out, lead_in, dec.locate(lead_out), dec.locate(lead_in))
    pts = np.vstack([world.start.xy, pts, world.goal.xy])
    cells = route_to_cells(dec, pts)
    prep.routes["graph"] = stage = RouteStage("graph", pts, cells, time.perf_counter() - t)
    return stage


def _ompl_route(world: World, prep: Prepared, options: Options, space: str):
    """An OMPL route between the lead poses (the poses at its ends); between the poses
    themselves when the lead poses cannot start a plan (e.g. a lead pose too close to an
    obstacle), not when OMPL ran out of time between them (a second full time limit would
    double the cost of a world OMPL cannot solve). Raises RoutingError when none is found."""
    from ..routing.ompl_route import NoRouteInTime, plan_route

    kw = dict(
        planner=options.planner,
        time_limit=options.time_limit,
        seed=options.seed,
        space=space,
        verbose=options.verbose,
    )
    lead_out, lead_in = lead_points(world, prep.dec)
    try:
        leads = world.with_poses(Pose(*lead_out, world.start.yaw), Pose(*lead_in, world.goal.yaw))
        r = plan_route(leads, **kw)
        return r, np.vstack([world.start.xy, r.points, world.goal.xy])
    except NoRouteInTime:
        raise
    except RoutingError:
        r = plan_route(world, **kw)
        return r, r.points


def primary_route(world: World, prep: Prepared, options: Options) -> RouteStage | Stop:
    """The route of ``options.route``: graph search over the cells, or the OMPL planner
    (``no_route`` when it finds none; ``infeasible`` when its route leaves the cells)."""
    from ..routing.cells import route_to_cells

    if options.route == "graph":
        return graph_cells(world, prep)
    t = time.perf_counter()
    try:
        r, pts = _ompl_route(world, prep, options, options.space)
    except RoutingError as e:
        return Stop("no_route", str(e), "route", time.perf_counter() - t)
    try:
        cells = route_to_cells(prep.dec, pts)
    except RoutingError as e:
        dt = time.perf_counter() - t
        return Stop("infeasible", str(e), "route", dt, pts, {"route_length": r.length})
    return RouteStage("ompl", pts, cells, time.perf_counter() - t, r.length)


def guided_route(
    world: World, prep: Prepared, options: Options, corridor: RouteStage
) -> RouteStage | Stop:
    """The second OMPL attempt: PRM sampling the cells of ``corridor`` (the graph route's),
    between the lead poses when they keep the margin, else between the poses
    (:func:`hybridplan.routing.guided.plan_guided_route`); ``no_route`` when it finds none
    within ``options.time_limit`` or its route leaves the cells."""
    from ..routing.cells import route_to_cells
    from ..routing.guided import plan_guided_route

    t = time.perf_counter()
    polygons = [prep.dec.cells[c].vertices for c in corridor.cells]
    try:
        r = plan_guided_route(
            world,
            polygons,
            time_limit=options.time_limit,
            seed=options.seed,
            space=options.space,
            verbose=options.verbose,
            leads=lead_points(world, prep.dec),
        )
        cells = route_to_cells(prep.dec, r.points)
    except RoutingError as e:
        return Stop("no_route", str(e), "route", time.perf_counter() - t)
    return RouteStage("ompl-guided", r.points, cells, time.perf_counter() - t, r.length)


def user_cells(world: World, prep: Prepared, points: np.ndarray) -> RouteStage | Stop:
    """The cells of a user's route (its points, with the world's start and goal at its ends;
    ``points`` is what ``result.json`` keeps as the route)."""
    from ..routing.cells import route_to_cells

    t = time.perf_counter()
    try:
        cells = route_to_cells(prep.dec, np.vstack([world.start.xy, points, world.goal.xy]))
    except RoutingError as e:
        return Stop("infeasible", str(e), "route", time.perf_counter() - t, points)
    return RouteStage("user", points, cells, time.perf_counter() - t)


def user_route_warnings(world: World, points: np.ndarray) -> list[str]:
    """What is wrong with a user's route (the pipeline repairs it: the curve runs from the
    world's start to its goal through the cells the route selects), each naming where.

    Reported: fewer than two points, a first (last) point away from the start (goal), a
    route that runs from the goal to the start, points outside the bounds, and a route whose
    straight pieces cross an obstacle or come closer to one than the required clearance.
    """
    import shapely

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    out = []
    s, g = world.start.xy, world.goal.xy
    ordered = pts
    tol = max(1e-3, 0.5 * world.clearance)
    if len(pts) < 2:
        out.append(f"the given path has {len(pts)} point(s); it is routed as start - path - goal")
    if len(pts):
        ds, dg = np.linalg.norm(pts[0] - s), np.linalg.norm(pts[-1] - g)
        if len(pts) >= 2 and np.linalg.norm(pts[0] - g) < ds and np.linalg.norm(pts[-1] - s) < dg:
            out.append(
                "the given path runs from the goal to the start (reversed); it is routed "
                "from the world's start to its goal"
            )
            ordered = pts[::-1]
        else:
            if ds > tol:
                out.append(
                    f"the given path starts {ds:.3f} m from the start ({s[0]:.3f}, {s[1]:.3f}); "
                    "the curve starts at the start"
                )
            if dg > tol:
                out.append(
                    f"the given path ends {dg:.3f} m from the goal ({g[0]:.3f}, {g[1]:.3f}); "
                    "the curve ends at the goal"
                )
        xmin, ymin, xmax, ymax = world.bounds
        outside = np.flatnonzero(
            (pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)
        )
        if len(outside):
            i = int(outside[0])
            out.append(
                f"{len(outside)} waypoint(s) of the given path lie outside the bounds (first: "
                f"#{i} at ({pts[i, 0]:.3f}, {pts[i, 1]:.3f}))"
            )
    line_pts = np.vstack([s, ordered, g])
    line = shapely.LineString(line_pts)
    obst = world.obstacle_region
    if not obst.is_empty:
        hit = line.intersection(obst)
        if not hit.is_empty:
            c = hit.representative_point()
            out.append(
                f"the given path crosses an obstacle near ({c.x:.3f}, {c.y:.3f}): it is not "
                "collision-free; the curve keeps the margin through the cells it selects"
            )
        else:
            d = float(line.distance(obst))
            if d < world.clearance - 1e-9:
                out.append(
                    f"the given path comes {d:.3f} m from an obstacle, closer than the required "
                    f"{world.clearance:.3f} m"
                )
    return out
