"""Other cell sequences for the curvature restriction, when the route's own cells admit no
curvature-bounded path (used by :func:`hybridplan.pipeline.solve`)."""

from __future__ import annotations

import time

import numpy as np

from .clock import Clock
from .errors import DecompositionError, RoutingError

__all__ = ["curvature_fallbacks"]


def curvature_fallbacks(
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
    first,
    clock: Clock,
    from_cells,
):
    """Other cell sequences for the curvature restriction; returns the first admissible result
    (with ``route_fallback`` saying which), else ``res`` with the alternatives recorded.

    Order: the graph route's cells, a Reeds-Shepp route's, then (OMPL route) the first route's
    cells again with more segment counts; ``first`` is that route's ``(cells, points)``.
    ``res`` is the first route's path still to be checked (a callable giving its result): it
    is checked only when no alternative works. Their times add to ``clock``'s stages;
    ``from_cells`` smooths and checks one cell sequence (the pipeline's own step)."""
    from .routing.cells import route_to_cells
    from .routing.graph import graph_route
    from .routing.ompl_route import plan_route

    tried = []
    candidates = []
    if route != "graph":
        candidates.append("graph")
    candidates.append("reedsshepp")
    if route != "graph":
        candidates.append("more segments")
    for alt_route in candidates:
        t = time.perf_counter()
        try:
            if alt_route == "more segments":
                cells, pts = first
            elif alt_route == "graph":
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
            if alt_route != "more segments":
                cells = route_to_cells(dec, pts)
        except (RoutingError, DecompositionError):
            clock.lap("route", t)
            tried.append(f"{alt_route}: no route")
            continue
        clock.lap("route", t)
        alt = from_cells(world, dec, cells, pts, method, lam, True, False, clock, {}, options)
        if alt.ok and alt.metrics.get("curvature_limited"):
            alt.metrics["route_fallback"] = (
                f"{alt_route}: the {route} route's cells with the first segment counts admit "
                "no path within the curvature limit"
            )
            return alt
        tried.append(f"{alt_route}: no admissible path either")
    res = res()
    res.metrics["curvature_alternatives"] = tried
    return res
