"""Planning from any pose in one call: decomposition, a gear route (Reeds-Shepp or
Dubins) and the PWB smoothing of each gear segment within the curvature limit.

The pieces are :func:`hybridplan.routing.gears.plan_gear_route` and
:func:`hybridplan.smoothing.gears.smooth_gears`; :func:`solve_gears` chains them, tries a
second route when the first one's smoothing is not ok, and records the stage times.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..cells.decomposition import decompose
from ..errors import RoutingError
from ..routing.cells import route_to_cells
from ..routing.gears import plan_gear_route
from ..smoothing.body import Body
from ..smoothing.gears import GearOutcome, smooth_gears
from ..world.model import World

__all__ = ["solve_gears", "gear_cells", "BODY_CANDIDATES"]

#: Routes planned for a footprint (the one with the fewest cusps, then the shortest, is kept).
BODY_CANDIDATES = 3


def solve_gears(
    world: World,
    time_limit: float = 1.0,
    seed: int = 0,
    dec=None,
    routes: int = 2,
    lam: float | None = None,
    iterations: int = 8,
    body: Body | None = None,
    dense_check: bool = True,
    until: float | None = None,
    corridor: list | None = None,
    degree: int = 2,
) -> GearOutcome:
    """Decompose, plan a gear route and smooth it; up to ``routes`` routes until one is ok.

    Parameters
    ----------
    world : World
    time_limit : float
        OMPL's time limit per planning attempt [s].
    seed : int
        Seed of the first route (route ``k`` is planned from seed ``seed + 100 k``).
    dec : Decomposition, optional
        Computed (``decompose(world, "merged", world.clearance)``) when not given.
    routes : int
        Routes to try.
    lam : float, optional
        Weight lambda (default ``world.lam``).
    iterations : int
        Most convex programs per gear segment.
    body : Body, optional
        Plan and smooth with the footprint (states checked with the polygon, regions that
        know the heading: :func:`~hybridplan.smoothing.body.body_regions`) instead of the
        disc; ``dec`` is then computed with the clearance ``margin + inscribed radius``.
    dense_check : bool
        See :func:`~hybridplan.smoothing.gears.smooth_gears`.
    until : float, optional
        A deadline (a ``time.perf_counter()`` value): no route is planned or smoothed past
        it, and a curvature restriction running then stops after its iteration.
    corridor : list of (K, 2) arrays, optional
        Cells to plan the disc's routes in (see
        :func:`~hybridplan.routing.gears.plan_gear_route`).
    degree : {2, 3}
        Degree of the segments (3: C2 within each gear segment, quadratic as the fallback;
        see :func:`~hybridplan.smoothing.gears.smooth_gears`).

    Returns
    -------
    GearOutcome
        The first ok outcome, else the last one; ``route``, ``cells`` (for an ok outcome,
        see :func:`gear_cells`) and ``timings`` (``decompose``, ``route``, ``smooth``,
        ``cells``, ``total`` [s], summed over the routes tried) are set.

    Raises
    ------
    RoutingError
        When no route was found at all (see :func:`~hybridplan.routing.gears.plan_gear_route`).
    DecompositionError
        When the free space cannot be decomposed.
    """
    t0 = time.perf_counter()
    timings = {"decompose": 0.0, "route": 0.0, "smooth": 0.0}
    if dec is None:
        dec = decompose(world, "merged", world.clearance if body is None else body.point_clearance)
    timings["decompose"] = time.perf_counter() - t0
    out = None
    error = None
    for k in range(max(1, int(routes))):
        if k and until is not None and time.perf_counter() >= until:
            if out is None and error is not None:
                error = RoutingError(f"{error}; the deadline ran out before route {k + 1}")
            break
        t1 = time.perf_counter()
        try:
            route = plan_gear_route(
                world,
                time_limit,
                seed + 100 * k,
                body=body is not None,
                candidates=1 if body is None else BODY_CANDIDATES,
                until=until,
                corridor=corridor if body is None else None,
            )
        except RoutingError as e:
            timings["route"] += time.perf_counter() - t1
            error = e
            if body is not None:  # its attempts found no route at all: more seeds rarely do
                break
            continue
        timings["route"] += time.perf_counter() - t1
        if until is not None and time.perf_counter() >= until:
            if out is None:
                error = RoutingError("the deadline ran out before the gear route was smoothed")
            break
        t2 = time.perf_counter()
        out = smooth_gears(
            world,
            route,
            lam,
            iterations=iterations,
            body=body,
            dense_check=dense_check,
            degree=degree,
            until=until,
        )
        timings["smooth"] += time.perf_counter() - t2
        out = dataclasses.replace(out, route=route)
        if out.ok:
            break
    if out is None:
        raise error
    t3 = time.perf_counter()
    cells = gear_cells(dec, out.route) if out.ok else None
    timings["cells"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0
    return dataclasses.replace(out, cells=cells, timings={**out.timings, **timings})


def gear_cells(dec, route) -> tuple[list[int], ...] | None:
    """The cells of ``dec`` each gear segment's route passes through, in order (None when
    a segment's cells cannot be found, e.g. where the route leaves the eroded free space
    of ``dec``)."""
    out = []
    for seg in route.segments:
        X = seg.states[:, :2]
        step = max(1, len(X) // 200)
        pts = np.vstack([X[::step], X[-1:]])
        try:
            out.append(route_to_cells(dec, pts))
        except RoutingError:
            return None
    return tuple(out)
