"""The fallback chain as data: which cell sequences are tried, in which order, and what each
attempt gave.

An attempt smooths one cell sequence and checks the path. When the first route's cells admit
no curvature-bounded path (e.g. a hairpin at a pose), :func:`fallback_routes` lists the other
cell sequences to try, in order; the first that gives a verified, curvature-bounded path is
kept, else the first route's unbounded path is checked and returned with the alternatives
recorded. Every attempt becomes an :class:`Attempt` in ``result.json`` (``attempts``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import RoutingError
from ..evaluation.evaluate import Checked, check
from ..options import Options
from ..smoothing.smoother import Smoothing, SmoothSettings, smooth_in_cells
from ..world.model import World
from .stages import Prepared, RouteStage, graph_cells

__all__ = [
    "Attempt",
    "Candidate",
    "fallback_routes",
    "gear_candidate",
    "body_prepared",
    "footprint_pass_body",
    "smooth_route",
    "check_candidate",
]


@dataclass(frozen=True)
class Attempt:
    """One step tried by the pipeline, as recorded in ``result.json`` (``attempts``).

    Attributes
    ----------
    stage : {"route", "smooth"}
        Planning a route, or smoothing (and checking) one cell sequence.
    what : str
        What was tried, e.g. ``"ompl route between the lead poses"`` or ``"graph cells, all
        segment counts, curvature bound"``.
    outcome : str
        ``ok``, ``no_route``, ``infeasible`` (no plain path in the cells), ``unbounded`` (no
        path within the curvature limit), ``error`` (the independent check failed) or
        ``kept`` (the first route's unbounded path, returned when no alternative works).
    reason : str
        Why, in words (empty for ``ok``).
    seconds : float
        Wall time [s].
    """

    stage: str
    what: str
    outcome: str
    reason: str
    seconds: float

    def to_dict(self) -> dict:
        """The attempt as plain JSON data."""
        return {
            "stage": self.stage,
            "what": self.what,
            "outcome": self.outcome,
            "reason": self.reason,
            "seconds": self.seconds,
        }


@dataclass(frozen=True, eq=False)
class Candidate:
    """A cell sequence with its smoothed path (not yet checked).

    Attributes
    ----------
    route : RouteStage
    smoothing : Smoothing
    retries : bool
        Whether later segment counts were tried for the curvature bound.
    seconds : float
        Wall time of the smoothing [s].
    """

    route: RouteStage
    smoothing: Smoothing
    retries: bool
    seconds: float

    def describe(self, options: Options) -> str:
        """The attempt's ``what``."""
        if self.route.source == "gears":
            n = self.smoothing.info.get("n_gear_segments", 0)
            if self.smoothing.info.get("corridor") == "footprint gear regions":
                return (
                    f"footprint gear route ({n} gear segment(s)), regions that know the "
                    "heading (the footprint swept over each run's cone of headings)"
                )
            joined = ""
            if self.smoothing.info.get("degree", 2) != 2:
                joined = f", degree-{self.smoothing.info['degree']} segments joined C2"
            return f"gear route ({n} gear segment(s)), per-gear PWB from a feasible anchor{joined}"
        counts = "all segment counts" if self.retries else "first segment counts"
        bound = ", curvature bound" if options.curvature_limit else ""
        info = self.smoothing.info
        if info.get("degree_fallback"):  # asked for cubic segments, got quadratic ones
            bound += f", quadratic segments ({info['degree_fallback']})"
        elif info.get("degree", 2) != 2:
            bound += f", degree-{info['degree']} segments joined C2"
        return f"{self.route.source} cells ({len(self.route.cells)}), {counts}{bound}"


def fallback_routes(options: Options, world: World | None = None) -> list[str]:
    """The cell sequences tried, in order, when the first route's cells admit no
    curvature-bounded path: the graph route's (when the first was not it), then a gear route
    (Reeds-Shepp, or Dubins without reversing) whose gear segments are smoothed one by one
    from a curvature-feasible anchor (:func:`hybridplan.pipeline.gears.solve_gears`), then
    (OMPL route) the first route's cells again with every segment count (measured on 120
    random-heading worlds: of 60 queries whose first cells failed, 7 ended on the graph
    route's cells, 52 on the gear route, none on more segments).

    For a robot with a footprint polygon (``world`` given) the disc's gear route is left out:
    the footprint pass that follows (:mod:`hybridplan.pipeline.footprint`) plans its gear route
    with the polygon, which admits every route the circumscribing disc does (measured: a
    failing disc gear route cost up to 6 s before it on random heading worlds)."""
    alts = ["graph"] if options.route != "graph" else []
    if world is None or footprint_pass_body(world, options) is None:
        alts.append("gears")
    if options.route != "graph":
        alts.append("more segments")
    return alts


def footprint_pass_body(world: World, options: Options):
    """The robot's body (:class:`~hybridplan.smoothing.body.Body`) when a failed disc pass is
    followed by the footprint pass (a robot with a footprint, PWB with the curvature limit,
    eroded polytopes), else None."""
    if not (options.method == "pwb" and options.curvature_limit):
        return None
    if options.polytopes != "eroded":
        return None
    from ..smoothing.body import body_of

    return body_of(world)


def gear_corridor(world: World, prep: Prepared) -> list | None:
    """The cells a map world's gear route is planned in: the graph route's cells and their
    neighbours (room to turn about); None for other worlds, whose gear route is planned
    across the bounds. On a map, RRTConnect in the Reeds-Shepp space across the whole map
    found no route (measured: a 512 x 512 street map, 6 s for its two routes of three
    attempts), PRM sampling these cells one in about 0.6 s."""
    if world.grid is None:
        return None
    try:
        cells = graph_cells(world, prep).cells
    except RoutingError:
        return None
    dec = prep.dec
    near = set(cells)
    for c in cells:
        near.update(dec.cells[c].neighbors)
    return [dec.cells[c].vertices for c in sorted(near)]


def gear_candidate(
    world: World, prep: Prepared, options: Options, body=None, until: float | None = None
) -> Candidate:
    """The gear route's path as a candidate (raises RoutingError when OMPL finds no route
    in the curvature-aware space); with ``body`` (a :class:`~hybridplan.smoothing.body.Body`)
    planned and smoothed with the footprint instead of the disc; no route is planned past
    ``until`` (a ``time.perf_counter()`` deadline)."""
    from .gears import solve_gears

    t = time.perf_counter()
    corridor = gear_corridor(world, prep) if body is None else None
    out = solve_gears(
        world,
        time_limit=options.time_limit,
        seed=options.seed,
        dec=prep.dec,
        lam=options.resolved_lambda(world),
        body=body,
        # a footprint path is measured by the independent body check right after
        dense_check=body is None,
        until=until,
        degree=options.degree if options.method == "pwb" else 2,
        corridor=corridor,
    )
    cells = [c for seg in (out.cells or ()) for c in seg]
    states = np.vstack([seg.states[:, :2] for seg in out.route.segments])
    route = RouteStage("gears", states, cells, out.timings.get("route", 0.0), out.route.length)
    regions = [r for seg in out.regions for r in seg]
    info = {
        "corridor": "gear regions" if body is None else "footprint gear regions",
        "n_regions": len(regions),
        "regions": regions,
        "n_gear_segments": len(out.gears),
        "gear_route_length": out.route.length,
        "gear_route_cusps": out.route.n_cusps,
        "gear_route_planner": out.route.planner,
        "gear_sources": [g.source for g in out.gears],
        "curvature_limited": out.ok,
    }
    if out.degree != 2:
        info["degree"] = out.degree
    elif out.degree_fallback:
        info["degree"] = 2
        info["degree_fallback"] = out.degree_fallback
    if body is not None:
        info["footprint_cones_deg"] = [
            round(float(np.degrees(c)), 3) for g in out.gears for c in g.cones
        ]
    if not out.ok:
        info["gear_failure"] = out.message
    curve = out.curve if out.curve is not None else None
    sm = Smoothing(curve, "ok" if out.ok else out.message, info)
    return Candidate(route, sm, True, time.perf_counter() - t)


def body_prepared(world: World, options: Options, body) -> Prepared | None:
    """A decomposition for the footprint pass: the free space eroded by ``margin +
    inscribed radius`` (no pose whose body keeps the margin is lost), with the start's and
    goal's cells; None when it cannot be made."""
    from ..cells.decomposition import decompose
    from ..errors import DecompositionError

    t = time.perf_counter()
    try:
        dec = decompose(world, options.kind, body.point_clearance)
    except DecompositionError:
        return None
    s, g = dec.locate(world.start.xy), dec.locate(world.goal.xy)
    if s is None or g is None:
        return None
    return Prepared(dec, s, g, time.perf_counter() - t)


def smooth_route(
    world: World,
    prep: Prepared,
    route: RouteStage,
    options: Options,
    retries: bool,
    until: float | None = None,
) -> Candidate:
    """Smooth in ``route``'s cells (``retries``: try every segment count for the curvature
    bound, not only the first that gives a plain path; ``until``: the solve's deadline as a
    ``time.perf_counter()`` value)."""
    settings = SmoothSettings(
        method=options.method,
        lam=options.resolved_lambda(world),
        curvature_limit=options.curvature_limit,
        paper=options.polytopes == "paper",
        curvature_retries=retries,
        until=until,
        nl_solver=options.nl_solver,
        degree=options.degree,
    )
    t = time.perf_counter()
    sm = smooth_in_cells(world, prep.dec, route.cells, settings)
    return Candidate(route, sm, retries, time.perf_counter() - t)


def check_candidate(world: World, prep: Prepared, cand: Candidate, options: Options) -> Checked:
    """The independent check of a candidate's path."""
    paper = options.polytopes == "paper"
    return check(world, options.method, cand.smoothing.curve, len(prep.dec.cells), paper)
