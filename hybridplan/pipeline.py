"""The whole pipeline: decompose, route, smooth, verify, time and drive.

:func:`solve` plans from a world; :func:`smooth` post-smooths a user's own route (an OMPL
``PathGeometric`` or an array of waypoints). Both return a :class:`~hybridplan.result.Result`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .decomposition import Decomposition, decompose
from .errors import DecompositionError, HybridPlanError, RoutingError
from .result import Result
from .world import World

__all__ = ["solve", "smooth", "METHODS", "ROUTES"]

METHODS = ("pwb", "pwl", "pwb-nl", "pwl-nl")
REGION_ROUTE = "mid"
REGION_EXTRA = 1.0
ROUTES = ("ompl", "graph")


class _Clock:
    def __init__(self) -> None:
        self.t: dict[str, float] = {}
        self._t0 = time.perf_counter()

    def lap(self, name: str, since: float) -> float:
        now = time.perf_counter()
        self.t[name] = self.t.get(name, 0.0) + now - since
        return now

    def total(self) -> dict[str, float]:
        self.t.pop("total", None)  # keep "total" last
        self.t["total"] = time.perf_counter() - self._t0
        return self.t


def _check_options(method: str, route: str, lam: float | None) -> None:
    if method not in METHODS:
        raise HybridPlanError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if route not in ROUTES:
        raise HybridPlanError(f"unknown route {route!r}; valid: {', '.join(ROUTES)}")
    if lam is not None and not (np.isfinite(lam) and lam >= 0):
        raise HybridPlanError(f"lambda must be a finite number >= 0 (got {lam})")


def _blocking_place(world: World, kind: str) -> str:
    """The bottleneck between start and goal: the widest possible passage (a maximin path over
    the exact free space's cells, by the room on their shared edges) and where it is narrowest.
    """
    from .routing.graph import cell_components

    r = world.clearance
    try:
        dec0 = decompose(world, "triangular", 0.0)
    except DecompositionError:
        return "the free space is empty"
    s, g = dec0.locate(world.start.xy), dec0.locate(world.goal.xy)
    if s is None or g is None:
        return "start or goal is not in free space"
    comp = cell_components(dec0)
    if comp[s] != comp[g]:
        return "start and goal lie in disconnected parts of the free space (no gap at all)"
    t = np.linspace(0.0, 1.0, 21)[:, None]
    edges = []
    for i, j in dec0.adjacency:
        e = dec0.shared_edge(i, j)
        pts = e[0] + t * (e[1] - e[0])
        d = world.distance_to_obstacles(pts)
        k = int(np.argmax(d))
        edges.append((float(d[k]), i, j, pts[k]))
    edges.sort(key=lambda x: -x[0])
    parent = list(range(len(dec0.cells)))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for room, i, j, p in edges:  # Kruskal on descending room: the last edge joining s and g
        parent[find(i)] = find(j)
        if find(s) == find(g):
            if room >= r:
                return (
                    f"the widest passage from start to goal, near ({p[0]:.2f}, {p[1]:.2f}) m,"
                    f" is about {2 * room:.2f} m wide, barely wider than 2 x (safety_margin"
                    f" + robot size) = {2 * r:.2f} m: the conservative erosion (obstacle "
                    f"corners grown by a 12-gon, up to 3.5 % more than the margin) closes it"
                )
            return (
                f"the widest passage from start to goal narrows near ({p[0]:.2f}, {p[1]:.2f}) m "
                f"to a gap of about {2 * room:.2f} m, narrower than 2 x (safety_margin + "
                f"robot size) = {2 * r:.2f} m"
            )
    return "no passage found"


def _prepare(world: World, kind: str, clock: _Clock):
    t = time.perf_counter()
    try:
        dec = decompose(world, kind, world.clearance)
    except DecompositionError as e:
        clock.lap("decompose", t)
        return None, f"no path keeps {world.clearance:.3f} m from obstacles: {e}"
    clock.lap("decompose", t)
    from .routing.graph import cell_components

    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    if s is None or g is None:
        which = "start" if s is None else "goal"
        return None, f"the {which} is not inside the eroded free space (a bug: please report)"
    if cell_components(dec)[s] != cell_components(dec)[g]:
        return None, f"no path keeps {world.clearance:.3f} m from obstacles: " + _blocking_place(
            world, kind
        )
    return (dec, s, g), ""


def _region_vertices(H: np.ndarray, b: np.ndarray) -> list:
    from .geometry import clip_convex

    big = 1e6 * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return clip_convex(big, H, b).tolist()


def _smooth_cells(
    world: World,
    dec: Decomposition,
    cells: list[int],
    method: str,
    lam: float,
    curvature_limit: bool,
    clock: _Clock,
    metrics: dict,
    corridor_kind: str = "regions",
    segment_length: float = 1.0,
    curvature_factor: float = 1.0,
):
    """Run the chosen smoother in the corridor; returns (curve or None, message)."""
    from .smoothing.corridor import make_corridor

    t = time.perf_counter()
    corridor = make_corridor(dec, cells)
    start, goal = world.start.xy, world.goal.xy
    if method in ("pwl", "pwl-nl"):
        from .smoothing.pwl import solve_pwl

        sol, curve, qp = solve_pwl(corridor, start, goal)
        metrics.update(
            n_variables=qp.n,
            n_constraints=qp.n_eq + qp.n_in,
            n_equalities=qp.n_eq,
            n_inequalities=qp.n_in,
            qp_solver=sol.solver,
            qp_build_time=qp.build_time,
            qp_solve_time=sol.solve_time,
        )
        if method == "pwl-nl" and curve is not None:
            from .smoothing.nonlinear import solve_pwl_nl

            curve, info = solve_pwl_nl(corridor, start, goal, curve)
            metrics.update(info)
        clock.lap("smooth", t)
        if curve is None:
            return None, f"the PWL QP is {sol.status} in the chosen cells"
        return curve, "ok"
    from .smoothing.pwb import build_pwb, solve_pwb

    curve = None
    chain = None  # (corridor, segment counts to try)
    if corridor_kind == "regions":
        from .smoothing.pwl import solve_pwl
        from .smoothing.regions import region_corridor

        if REGION_ROUTE == "mid":
            # through the middles of the shared edges: away from the corners the PWL hugs
            pts_r = np.vstack([start, *[e.mean(axis=0) for e in corridor.portals], goal])
        else:
            _, poly, _ = solve_pwl(corridor, start, goal)
            pts_r = poly.points if poly is not None else None
        rc = (
            region_corridor(
                world,
                pts_r,
                world.clearance,
                heading_length=1.0 / world.robot.kappa_max,
                extra=REGION_EXTRA / world.robot.kappa_max,
            )
            if pts_r is not None
            else None
        )
        if rc is not None:
            rcor, rroute = rc
            lens = np.linalg.norm(np.diff(rroute, axis=0), axis=1)
            base = np.clip(np.ceil(lens / segment_length), 2, 12).astype(int)
            chain = (rcor, [base, 2 * base])
            metrics["regions"] = [
                _region_vertices(h, b) for h, b in zip(rcor.H, rcor.b_in, strict=True)
            ]
            metrics["n_regions"] = len(rcor)
    if chain is None:  # the paper's corridor: the cells themselves, 1..3 segments each
        chain = (corridor, [1, 2, 3])
        corridor_kind = "cells"
    used, tries = chain
    kmax = world.robot.kappa_max
    for per_cell in tries:
        # heading legs at least a turning radius long when the corridor allows it
        # never 0: a zero-length heading leg would leave the pose in another direction
        for hmin in (1.0 / kmax, 0.25 / kmax, 0.02 / kmax):
            prob = build_pwb(
                used, start, goal, lam, per_cell, world.start.yaw, world.goal.yaw, heading_min=hmin
            )
            sol, curve = solve_pwb(prob)
            if curve is not None:
                break
            if world.start.yaw is None and world.goal.yaw is None:
                break
        if curve is not None:
            break
    metrics["heading_min"] = hmin
    metrics["corridor"] = corridor_kind
    if curve is None:
        clock.lap("smooth", t)
        where = _infeasible_cell(corridor, dec)
        return None, (
            f"the PWB QP is {sol.status} (confirmed by an LP) in the {corridor_kind} "
            f"corridor; {where}"
        )
    corridor = used
    per_cell = np.asarray(per_cell).tolist()
    qp = prob.qp
    metrics.update(
        n_variables=qp.n,
        n_constraints=qp.n_eq + qp.n_in,
        n_equalities=qp.n_eq,
        n_inequalities=qp.n_in,
        qp_solver=sol.solver,
        segments_per_cell=per_cell,
        qp_build_time=qp.build_time,
        qp_solve_time=sol.solve_time,
        plain_max_curvature=curve.max_curvature,
    )
    from .smoothing.pwb import paper_counts

    pv, pe, pi = paper_counts(used, prob.seg)
    metrics.update(paper_n_variables=pv, paper_n_constraints=pe + pi)
    if curvature_limit and curve.max_curvature > kmax * curvature_factor:
        from .smoothing.curvature import limit_curvature

        t1 = time.perf_counter()
        out = limit_curvature(
            corridor,
            start,
            goal,
            lam,
            per_cell,
            world.start.yaw,
            world.goal.yaw,
            kmax * curvature_factor,
            curve.control_points,
            heading_min=hmin,
        )
        metrics["curvature_iterations"] = out.iterations
        metrics["curvature_time"] = time.perf_counter() - t1
        if out.curve is not None:
            curve = out.curve
            metrics["curvature_limited"] = True
        else:
            metrics["curvature_limited"] = False
            if out.where is not None:
                metrics["curvature_blocked_at"] = list(out.where)
    if method == "pwb-nl":  # the paper's ideal objective, warm-started from the QP's path
        from .smoothing.nonlinear import solve_pwb_nl

        curve, info = solve_pwb_nl(prob, curve, lam=10.0 / 11.0, kappa_ref=kmax)
        metrics.update(info)
    clock.lap("smooth", t)
    return curve, "ok"


def _infeasible_cell(corridor, dec: Decomposition) -> str:
    c = corridor.cells
    if len(c) <= 1:
        return "the start/goal cell cannot hold a segment with the required headings"
    areas = [dec.cells[i].area for i in c]
    k = int(np.argmin(areas))
    p = dec.cells[c[k]].centroid
    return (
        f"the tightest cell of the sequence is cell {c[k]} near ({p[0]:.2f}, {p[1]:.2f}) m "
        f"({areas[k]:.3f} m^2)"
    )


def _finish(
    world: World,
    method: str,
    curve,
    dec,
    cells,
    route,
    clock: _Clock,
    metrics: dict,
    track: bool,
    options: dict,
) -> Result:
    from .verify import check_path

    t = time.perf_counter()
    chk = check_path(world, curve)
    clock.lap("verify", t)
    metrics.update(
        path_length=curve.length,
        max_curvature=curve.max_curvature,
        kappa_limit=world.robot.kappa_max,
        min_clearance=chk["min_clearance"],
        required_clearance=world.clearance,
        c0_residual=chk["c0"],
        c1_residual=chk["c1"],
        start_error=chk["start_error"],
        goal_error=chk["goal_error"],
        start_heading_error=chk["start_heading_error"],
        goal_heading_error=chk["goal_heading_error"],
        n_segments=curve.n_segments,
        n_cells=len(dec.cells),
    )
    polys = [dec.cells[c].vertices for c in cells]
    if not chk["clearance_ok"]:
        return Result(
            "error",
            f"independent check failed: clearance {chk['min_clearance']:.4f} m "
            f"< {world.clearance:.4f} m (a bug: please report)",
            method,
            None,
            cells,
            polys,
            route,
            metrics,
            options=options,
            world=world.name,
        )
    if method.startswith("pwb"):  # a PWB path must leave and reach the poses along their yaw
        bad = [k for k in ("start", "goal") if (chk[f"{k}_heading_error"] or 0.0) > 1e-4]
        if bad:
            return Result(
                "error",
                f"independent check failed: the {bad[0]} heading is off by "
                f"{chk[bad[0] + '_heading_error']:.4f} rad (a bug: please report)",
                method,
                None,
                cells,
                polys,
                route,
                metrics,
                options=options,
                world=world.name,
            )
    res = Result(
        "ok",
        "verified path",
        method,
        curve,
        cells,
        polys,
        route,
        metrics,
        options=options,
        world=world.name,
    )
    if track:
        _drive(world, res, clock)
    metrics["timings"] = clock.total()
    return res


def _drive(world: World, res: Result, clock: _Clock) -> None:
    from .collision import FootprintChecker
    from .metrics import tracking_metrics
    from .timing import time_parameterize
    from .tracking.pure_pursuit import track as pp_track

    t = time.perf_counter()
    traj = time_parameterize(res.curve, world.robot)
    t = clock.lap("timing", t)
    tr = pp_track(res.curve, world.robot, lookahead_distance=res.options.get("lookahead_distance"))
    t = clock.lap("tracking", t)
    checker = FootprintChecker(world)
    res.metrics.update(tracking_metrics(res.curve, tr, world.robot, checker.clearances))
    res.metrics["trajectory_duration"] = traj.duration
    res.metrics["curvature_violations"] = len(traj.curvature_violations)
    clock.lap("metrics", t)
    res.trajectory, res.tracking = traj, tr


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
    }
    clock = _Clock()
    metrics: dict[str, Any] = {}
    prep, msg = _prepare(world, kind, clock)
    if prep is None:
        metrics["timings"] = clock.total()
        return Result("infeasible", msg, method, metrics=metrics, options=options, world=world.name)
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
        from .world import Pose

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
            metrics["timings"] = clock.total()
            return Result(
                "no_route", str(e), method, metrics=metrics, options=options, world=world.name
            )
        pts = r_pts
        metrics["route_length"] = r.length
        try:
            cells = route_to_cells(dec, pts)
        except RoutingError as e:
            clock.lap("route", t)
            metrics["timings"] = clock.total()
            return Result(
                "infeasible",
                str(e),
                method,
                route=pts,
                metrics=metrics,
                options=options,
                world=world.name,
            )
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
    )
    if fallback and res.ok and res.metrics.get("curvature_limited") is False:
        # the route's cells admit no curvature-bounded path (e.g. a hairpin at a pose): try
        # other cell sequences before giving up, the graph route's (between the lead points)
        # and a Reeds-Shepp route's (OMPL, minimum turning radius), keeping the first that works
        res = _curvature_fallbacks(
            world,
            dec,
            res,
            route,
            lead_out,
            lead_in,
            method,
            lam,
            options,
            planner,
            time_limit,
            seed,
            verbose,
        )
    if fallback and track and res.ok:  # drive only the path that is returned
        _drive(world, res, clock)
    if fallback:
        res.metrics["timings"] = clock.total()
    return res


def _curvature_fallbacks(
    world,
    dec,
    res,
    route,
    lead_out,
    lead_in,
    method,
    lam,
    options,
    planner,
    time_limit,
    seed,
    verbose,
):
    """Other cell sequences for the curvature restriction; returns the first admissible result
    (with ``route_fallback`` saying which), else ``res`` with the alternatives recorded."""
    from .routing.cells import route_to_cells
    from .routing.graph import graph_route
    from .routing.ompl_route import plan_route

    tried = []
    candidates = []
    if route != "graph":
        candidates.append("graph")
    candidates.append("reedsshepp")
    for alt_route in candidates:
        try:
            if alt_route == "graph":
                _, pts = graph_route(
                    dec, lead_out, lead_in, dec.locate(lead_out), dec.locate(lead_in)
                )
                pts = np.vstack([world.start.xy, pts, world.goal.xy])
            else:
                rr = plan_route(
                    world,
                    planner="rrtconnect",
                    time_limit=time_limit,
                    seed=seed,
                    space="reedsshepp",
                    verbose=verbose,
                )
                pts = rr.points
            cells = route_to_cells(dec, pts)
        except (RoutingError, DecompositionError):
            tried.append(f"{alt_route}: no route")
            continue
        alt = _from_cells(world, dec, cells, pts, method, lam, True, False, _Clock(), {}, options)
        if alt.ok and alt.metrics.get("curvature_limited"):
            alt.metrics["route_fallback"] = (
                f"{alt_route}: the {route} route's cells admit no path within the curvature limit"
            )
            return alt
        tried.append(f"{alt_route}: no admissible path either")
    res.metrics["curvature_alternatives"] = tried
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
    world, dec, cells, pts, method, lam, curvature_limit, track, clock, metrics, options
) -> Result:
    curve, msg = _smooth_cells(world, dec, cells, method, lam, curvature_limit, clock, metrics)
    if curve is None:
        metrics["timings"] = clock.total()
        return Result(
            "infeasible",
            msg,
            method,
            None,
            cells,
            [dec.cells[c].vertices for c in cells],
            pts,
            metrics,
            options=options,
            world=world.name,
        )
    return _finish(world, method, curve, dec, cells, pts, clock, metrics, track, options)


def smooth(
    path,
    world: World,
    method: str = "pwb",
    kind: str = "merged",
    lam: float | None = None,
    curvature_limit: bool = True,
    track: bool = True,
    lookahead_distance: float | None = None,
) -> Result:
    """Post-smooth a user's route (e.g. from their own OMPL planner) inside safe cells.

    Parameters
    ----------
    path : ompl.geometric.PathGeometric or array-like
        SE2 or 2-D real-vector path, or ``(N, 2)`` / ``(N, 3)`` waypoints [m, rad]. Its first and
        last points should be the world's start and goal; the world's start/goal are used as the
        curve's end points.
    world : World
    method, kind, lam, curvature_limit, track, lookahead_distance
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
    }
    clock = _Clock()
    metrics: dict[str, Any] = {}
    pts = np.asarray(path_to_array(path), dtype=float)[:, :2]
    prep, msg = _prepare(world, kind, clock)
    if prep is None:
        metrics["timings"] = clock.total()
        return Result(
            "infeasible", msg, method, route=pts, metrics=metrics, options=options, world=world.name
        )
    dec, _, _ = prep
    t = time.perf_counter()
    route_pts = np.vstack([world.start.xy, pts, world.goal.xy])
    try:
        cells = route_to_cells(dec, route_pts)
    except RoutingError as e:
        metrics["timings"] = clock.total()
        return Result(
            "infeasible",
            str(e),
            method,
            route=pts,
            metrics=metrics,
            options=options,
            world=world.name,
        )
    clock.lap("route", t)
    return _from_cells(
        world, dec, cells, pts, method, lam, curvature_limit, track, clock, metrics, options
    )
