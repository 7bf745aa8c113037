"""The whole pipeline: decompose, route, smooth, verify, time and drive.

:func:`solve` plans from a world; :func:`smooth` post-smooths a user's own route (an OMPL
``PathGeometric`` or an array of waypoints). Both return a :class:`~hybridplan.result.Result`.
"""

from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np

from .cells.decomposition import Decomposition, decompose
from .clock import Clock
from .errors import DecompositionError, HybridPlanError, RoutingError
from .evaluation.evaluate import drive, finish
from .fallbacks import curvature_fallbacks
from .result import Result
from .world.model import World

__all__ = ["solve", "smooth", "METHODS", "ROUTES", "POLYTOPES"]

METHODS = ("pwb", "pwl", "pwb-nl", "pwl-nl")
ROUTES = ("ompl", "graph")
#: "eroded": cells of the free space eroded by the margin (safe by construction, default);
#: "paper": the paper's safe polytopes, rows of the exact cells shifted by the margin.
POLYTOPES = ("eroded", "paper")


def _check_options(method: str, route: str, lam: float | None) -> None:
    if method not in METHODS:
        raise HybridPlanError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if route not in ROUTES:
        raise HybridPlanError(f"unknown route {route!r}; valid: {', '.join(ROUTES)}")
    if lam is not None and not (np.isfinite(lam) and lam >= 0):
        raise HybridPlanError(f"lambda must be a finite number >= 0 (got {lam})")


def _stop(
    status: str,
    message: str,
    method: str,
    world: World,
    clock: Clock,
    metrics: dict,
    options: dict,
    **fields,
) -> Result:
    """A result without a path (``infeasible`` / ``no_route``), timings closed."""
    metrics["timings"] = clock.total()
    return Result(
        status, message, method, metrics=metrics, options=options, world=world.name, **fields
    )


def _prepare(world: World, kind: str, clock: Clock, polytopes: str = "eroded"):
    if polytopes not in POLYTOPES:
        raise HybridPlanError(f"unknown polytopes {polytopes!r}; valid: {', '.join(POLYTOPES)}")
    t = time.perf_counter()
    try:
        # the paper's way decomposes the exact free space and shifts the cells' rows instead
        dec = decompose(world, kind, world.clearance if polytopes == "eroded" else 0.0)
    except DecompositionError as e:
        clock.lap("decompose", t)
        return None, f"no path keeps {world.clearance:.3f} m from obstacles: {e}"
    clock.lap("decompose", t)
    from .routing.graph import cell_components

    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    if s is None or g is None:
        which = "start" if s is None else "goal"
        return None, f"the {which} is not inside the decomposed free space (a bug: please report)"
    comp = cell_components(dec)
    if comp[s] != comp[g]:
        from .cells.diagnose import blocking_place

        why = blocking_place(world)
        return None, f"no path keeps {world.clearance:.3f} m from obstacles: {why}"
    return (dec, s, g), ""


def solve(
    world: World,
    method: str = "pwb",
    route: str = "ompl",
    planner: str = "rrtconnect",
    space: str = "se2",
    time_limit: float = 1.0,
    seed: int = 0,
    kind: str = "merged",
    lam: float | None = None,
    curvature_limit: bool = True,
    track: bool = True,
    verbose: bool = False,
    lookahead_distance: float | None = None,
    polytopes: str = "eroded",
) -> Result:
    """Plan a smooth, safe path in ``world``.

    Parameters
    ----------
    world : World
    method : {"pwb", "pwl", "pwb-nl", "pwl-nl"}
        Piece-wise Bezier QP (the paper), piece-wise linear QP, or their nonlinear baselines.
    route : {"ompl", "graph"}
        Coarse route that selects the cells: an OMPL planner, or graph search over cells.
    planner, space, time_limit, seed
        OMPL planner name, state space (``se2``, ``reedsshepp``, ``dubins``), time limit [s]
        and random seed (same seed, same world: same result).
    kind : {"merged", "triangular"}
        Cell decomposition.
    lam : float, optional
        Weight lambda of the PWB objective (default: the world's).
    curvature_limit : bool
        When the PWB path exceeds ``kappa_max = tan(delta_max) / L``, try the sequential convex
        restriction that bounds every segment's curvature (README: it does not always reach an
        admissible iterate; then the plain path is returned and ``curvature_limited`` is False).
    track : bool
        Time-parameterise (TOPPRA) and drive the path (pure pursuit) and add the metrics.
    verbose : bool
        Show OMPL's log.
    lookahead_distance : float, optional
        Pure-pursuit look-ahead [m]; default: the paper's 15 reference samples (1.5 m at
        1 m/s and 0.1 s).
    polytopes : {"eroded", "paper"}
        Safe cells: of the eroded free space (default), or the paper's literal safe polytopes
        (exact cells with every row shifted by the margin, released on the entry/exit edge;
        one to three segments per cell). The paper's are not a clearance guarantee: the
        independent check then reports an ``error`` where they let the path too close.

    Returns
    -------
    Result
        ``status`` is ``"ok"``, ``"infeasible"`` (message names where) or ``"no_route"``.
    """
    _check_options(method, route, lam)
    lam = world.lam if lam is None else float(lam)
    options = {
        "method": method,
        "route": route,
        "planner": planner,
        "space": space,
        "time_limit": time_limit,
        "seed": seed,
        "kind": kind,
        "lambda": lam,
        "curvature_limit": curvature_limit,
        "track": track,
        "lookahead_distance": lookahead_distance,
        "polytopes": polytopes,
    }
    clock = Clock()
    metrics: dict[str, Any] = {}
    prep, msg = _prepare(world, kind, clock, polytopes)
    if prep is None:
        return _stop("infeasible", msg, method, world, clock, metrics, options)
    dec, s, g = prep
    t = time.perf_counter()
    lead_out, lead_in = _lead_points(world, dec)
    if route == "graph":
        from .routing.cells import route_to_cells
        from .routing.graph import graph_route

        # route between the lead points, so that the cells let the robot leave the start and
        # reach the goal along their headings (no hairpin at either end)
        a, b = dec.locate(lead_out), dec.locate(lead_in)
        cells, pts = graph_route(dec, lead_out, lead_in, a, b)
        pts = np.vstack([world.start.xy, pts, world.goal.xy])
        cells = route_to_cells(dec, pts)
    else:
        from dataclasses import replace

        from .routing.cells import route_to_cells
        from .routing.ompl_route import plan_route
        from .world.model import Pose

        try:
            try:  # plan between the lead poses first (same reason as above)
                leads = replace(
                    world,
                    start=Pose(*lead_out, world.start.yaw),
                    goal=Pose(*lead_in, world.goal.yaw),
                )
                r = plan_route(
                    leads,
                    planner=planner,
                    time_limit=time_limit,
                    seed=seed,
                    space=space,
                    verbose=verbose,
                )
                r_pts = np.vstack([world.start.xy, r.points, world.goal.xy])
            except RoutingError:
                r = plan_route(
                    world,
                    planner=planner,
                    time_limit=time_limit,
                    seed=seed,
                    space=space,
                    verbose=verbose,
                )
                r_pts = r.points
        except RoutingError as e:
            clock.lap("route", t)
            return _stop("no_route", str(e), method, world, clock, metrics, options)
        pts = r_pts
        metrics["route_length"] = r.length
        try:
            cells = route_to_cells(dec, pts)
        except RoutingError as e:
            clock.lap("route", t)
            return _stop("infeasible", str(e), method, world, clock, metrics, options, route=pts)
    clock.lap("route", t)
    fallback = curvature_limit and method == "pwb"
    res = _from_cells(
        world,
        dec,
        cells,
        np.asarray(pts),
        method,
        lam,
        curvature_limit,
        track and not fallback,
        clock,
        metrics,
        options,
        # with an OMPL route, other cell sequences are tried before more segment counts
        curvature_retries=route == "graph",
        defer_unlimited=fallback,
    )
    if callable(res):
        # the route's cells admit no curvature-bounded path (e.g. a hairpin at a pose): try
        # other cell sequences before giving up, the graph route's (between the lead points)
        # and a Reeds-Shepp route's (OMPL, minimum turning radius), keeping the first that works
        res = curvature_fallbacks(
            world,
            dec,
            res,
            route,
            lead_out,
            lead_in,
            method,
            lam,
            options,
            time_limit,
            seed,
            verbose,
            (cells, np.asarray(pts)),
            clock,
            _from_cells,
        )
    if fallback and track and res.ok:  # drive only the path that is returned
        drive(world, res, clock)
    if fallback:
        res.metrics["timings"] = clock.total()
    return res


def _lead_points(world: World, dec: Decomposition) -> tuple[np.ndarray, np.ndarray]:
    """Points one turning radius ahead of the start and behind the goal along their headings,
    when that straight piece keeps the clearance (else the pose itself)."""
    import shapely

    from .smoothing.regions import _clearance_ok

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


def _from_cells(
    world,
    dec,
    cells,
    pts,
    method,
    lam,
    curvature_limit,
    track,
    clock,
    metrics,
    options,
    curvature_retries: bool = True,
    defer_unlimited: bool = False,
):
    """Smooth in ``cells`` and check the path (:func:`~hybridplan.evaluation.evaluate.finish`). With
    ``defer_unlimited``, a path the curvature restriction could not bound is returned
    unchecked, as a callable giving its result (the caller tries other cells first)."""
    from .smoothing.smoother import smooth_in_cells

    t = time.perf_counter()
    paper = options.get("polytopes") == "paper"
    curve, msg = smooth_in_cells(
        world,
        dec,
        cells,
        method,
        lam,
        curvature_limit,
        metrics,
        corridor_kind="cells" if paper else "regions",
        margin=world.clearance if paper else 0.0,
        curvature_retries=curvature_retries,
    )
    clock.lap("smooth", t)
    if curve is None:
        polys = [dec.cells[c].vertices for c in cells]
        return _stop(
            "infeasible",
            msg,
            method,
            world,
            clock,
            metrics,
            options,
            cells=cells,
            cell_polygons=polys,
            route=pts,
        )
    if defer_unlimited and metrics.get("curvature_limited") is False:
        return functools.partial(
            finish, world, method, curve, dec, cells, pts, clock, metrics, track, options
        )
    return finish(world, method, curve, dec, cells, pts, clock, metrics, track, options)


def smooth(
    path,
    world: World,
    method: str = "pwb",
    kind: str = "merged",
    lam: float | None = None,
    curvature_limit: bool = True,
    track: bool = True,
    lookahead_distance: float | None = None,
    polytopes: str = "eroded",
) -> Result:
    """Post-smooth a user's route (e.g. from their own OMPL planner) inside safe cells.

    Parameters
    ----------
    path : ompl.geometric.PathGeometric or array-like
        SE2 or 2-D real-vector path, or ``(N, 2)`` / ``(N, 3)`` waypoints [m, rad]. Its first and
        last points should be the world's start and goal; the world's start/goal are used as the
        curve's end points.
    world : World
    method, kind, lam, curvature_limit, track, lookahead_distance, polytopes
        As for :func:`solve`.

    Returns
    -------
    Result
        The same result object as :func:`solve` (``route`` holds the given waypoints).
    """
    from .routing.cells import route_to_cells
    from .routing.ompl_route import path_to_array

    _check_options(method, "graph", lam)
    lam = world.lam if lam is None else float(lam)
    options = {
        "method": method,
        "route": "user",
        "kind": kind,
        "lambda": lam,
        "curvature_limit": curvature_limit,
        "track": track,
        "lookahead_distance": lookahead_distance,
        "polytopes": polytopes,
    }
    clock = Clock()
    metrics: dict[str, Any] = {}
    pts = np.asarray(path_to_array(path), dtype=float)[:, :2]
    prep, msg = _prepare(world, kind, clock, polytopes)
    if prep is None:
        return _stop("infeasible", msg, method, world, clock, metrics, options, route=pts)
    dec, _, _ = prep
    t = time.perf_counter()
    route_pts = np.vstack([world.start.xy, pts, world.goal.xy])
    try:
        cells = route_to_cells(dec, route_pts)
    except RoutingError as e:
        return _stop("infeasible", str(e), method, world, clock, metrics, options, route=pts)
    clock.lap("route", t)
    return _from_cells(
        world, dec, cells, pts, method, lam, curvature_limit, track, clock, metrics, options
    )
