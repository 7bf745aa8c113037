"""The first route of a query: the options' own (OMPL or the graph over the cells; on a map
world OMPL sampling the graph route's cells first, :func:`guided_first`), what follows when
OMPL finds none (OMPL's PRM sampling the graph route's cells, then the graph route
itself), and the graph route as the reference every OMPL route is held against (a detour is
replaced by the graph route's cells). Every attempt is recorded in the ledger."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..errors import RoutingError
from ..options import Options
from ..result import Result
from ..world.model import World
from .attempts import Attempt
from .ledger import Ledger
from .stages import Prepared, RouteStage, Stop, graph_cells, guided_route, primary_route

__all__ = ["first_route", "guided_first", "DETOUR"]


def first_route(ledger: Ledger, world: World, prep: Prepared) -> RouteStage | Result:
    """The first route: the options' own (on a map world the guided one first, see
    :func:`guided_first`); when OMPL finds none within its share of the time
    limit (the decomposition already connects start and goal), OMPL's PRM sampling the graph
    route's cells (:func:`guided_route`), then the graph route itself, each with a warning
    (``route_guided`` / ``route_fallback``) and every attempt recorded."""
    late = ledger.timeout("route")
    if late is not None:
        return late
    if guided_first(ledger.options, world):
        route = _map_route(ledger, world, prep)
        if route is not None:
            return route
    route = primary_route(world, prep, _share(ledger, first=True))
    if isinstance(route, Stop) and route.status == "no_route":
        ledger.add("route", route.seconds)
        why = route.message
        ledger.attempts.append(Attempt("route", "ompl", "no_route", why, route.seconds))
        t = time.perf_counter()
        try:
            graph = graph_cells(world, prep)
        except RoutingError as e:
            msg = f"{why}; the graph route over the cells found none either: {e}"
            return ledger.stopped(Stop("no_route", msg, "route", time.perf_counter() - t))
        ledger.add("route", graph.seconds)  # the guided attempt's corridor, or the route
        guided = guided_route(world, prep, _share(ledger, first=False), graph)
        if isinstance(guided, RouteStage):
            ledger.warnings.append(
                f"ompl-guided: {why}; OMPL PRM sampling the graph route's {len(graph.cells)} "
                "cells found a route, which is used instead"
            )
            ledger.notes["route_guided"] = ledger.warnings[-1]
            route = guided
        else:
            ledger.add("route", guided.seconds)
            out = guided.message
            ledger.attempts.append(Attempt("route", "ompl-guided", "no_route", out, guided.seconds))
            ledger.warnings.append(
                f"graph: OMPL found no route ({why}; {out}); the graph route over the cells "
                "(which connect start and goal) is used instead"
            )
            ledger.attempts.append(Attempt("route", "graph", "ok", "", graph.seconds))
            return graph
    if isinstance(route, Stop):
        return ledger.stopped(route)
    ledger.add("route", route.seconds)
    ledger.attempts.append(Attempt("route", route.source, "ok", "", route.seconds))
    if route.source == "ompl":
        return _held_against_graph(ledger, world, prep, route)
    return route


def guided_first(options: Options, world: World) -> bool:
    """Whether the OMPL route of a query is planned in the graph route's cells first (OMPL's
    PRM sampling them, :func:`~.stages.guided_route`) instead of across the whole free space:
    on map worlds, with a planner that returns at its first solution.

    A map's free space is a maze of many small polygons: measured on generated 512 x 512
    street maps at 1 m (8 queries at least a quarter of the map apart), RRTConnect across
    the whole map found no route within its 0.5 s on every query, and the guided attempt
    after it found one in 41 to 77 ms. The graph route is the near-shortest homotopy of the
    cells, so the guided route is short too (``scripts/bench/grid_routes.py``)."""
    from ..routing.ompl_route import OPTIMISING

    return world.grid is not None and options.route == "ompl" and options.planner not in OPTIMISING


def _map_route(ledger: Ledger, world: World, prep: Prepared) -> RouteStage | None:
    """The guided route of a map world (:func:`guided_first`), recorded; None when there is
    none (the chain of :func:`first_route` follows, its time recorded)."""
    t = time.perf_counter()
    try:
        graph = graph_cells(world, prep)
    except RoutingError:
        ledger.add("route", time.perf_counter() - t)
        return None
    ledger.add("route", graph.seconds)
    guided = guided_route(world, prep, _share(ledger, first=False), graph)
    ledger.add("route", guided.seconds)
    why = (
        f"a map world: OMPL's PRM samples the {len(graph.cells)} cells of the graph route "
        "instead of the whole map"
    )
    if isinstance(guided, RouteStage):
        ledger.attempts.append(Attempt("route", "ompl-guided", "ok", why, guided.seconds))
        ledger.notes["route_guided"] = why
        return guided
    ledger.attempts.append(
        Attempt("route", "ompl-guided", "no_route", guided.message, guided.seconds)
    )
    return None


#: An OMPL route longer than this times the graph route over the cells is a detour (another
#: homotopy than the near-shortest one): the graph route's cells are smoothed instead. In one
#: homotopy the OMPL route, shortcut to convergence, is about as long as the graph route
#: (whose portal points lie on the cells' edges) or shorter.
DETOUR = 1.05


def _held_against_graph(ledger: Ledger, world: World, prep: Prepared, route: RouteStage):
    """The OMPL route, or the graph route when OMPL's is a detour (:data:`DETOUR`), the
    comparison recorded in ``attempts`` and a replacement in ``warnings``."""
    t = time.perf_counter()
    try:
        graph = graph_cells(world, prep)
    except RoutingError:  # the cells connect start and goal (prepare): not expected
        ledger.add("route", time.perf_counter() - t)
        return route
    ledger.add("route", graph.seconds)
    own, ref = _polyline_length(route.points), _polyline_length(graph.points)
    if own <= DETOUR * ref:
        why = f"{own:.2f} m against the graph route's {ref:.2f} m"
        ledger.attempts.append(Attempt("route", "graph reference", "kept ompl", why, graph.seconds))
        return route
    why = (
        f"the OMPL route ({own:.2f} m) is {own / ref:.2f} times as long as the graph route over "
        f"the cells ({ref:.2f} m): a detour, so the graph route's cells are smoothed instead"
    )
    ledger.attempts.append(Attempt("route", "graph reference", "kept graph", why, graph.seconds))
    ledger.warnings.append(f"graph: {why}")
    return graph


def _polyline_length(points: np.ndarray) -> float:
    """Length [m] of an ``(N, 2)`` polyline."""
    return float(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1).sum())


def _share(ledger: Ledger, first: bool) -> Options:
    """The options of the first OMPL attempt (``first``) or of the guided one: with a planner
    that returns at its first solution (RRTConnect) the guided attempt gets ``GUIDED_SHARE`` of
    the time limit and the first the rest (a route it finds comes in milliseconds on the
    bundled worlds); optimising planners, whose route depends on their time, keep the whole
    limit for each. Both are cut to what remains of the deadline."""
    from ..routing.guided import GUIDED_SHARE
    from ..routing.ompl_route import OPTIMISING

    opts = ledger.options
    limit = opts.time_limit
    if opts.route == "ompl" and opts.planner not in OPTIMISING:
        limit *= (1.0 - GUIDED_SHARE) if first else GUIDED_SHARE
    return replace(opts, time_limit=max(min(limit, ledger.remaining()), 1e-3))
