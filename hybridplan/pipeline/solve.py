"""Run the stages and assemble the :class:`~hybridplan.result.Result` from their values.

:func:`solve` plans from a world; :func:`smooth` post-smooths a user's own route (an OMPL
``PathGeometric`` or an array of waypoints). Both take an :class:`~hybridplan.options.Options`
(or its fields as keywords).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import DecompositionError, RoutingError
from ..options import Options
from ..result import Result
from ..world.model import World
from .attempts import (
    Attempt,
    Candidate,
    fallback_routes,
    footprint_pass_body,
    gear_candidate,
    smooth_route,
)
from .decide import RouteDecision, decide_route, route_connections
from .finish import bounded, finish, finite, no_path, record, run_check
from .footprint import body_pass, footprint_body
from .ledger import Ledger, NumericError, preload
from .routes import first_route
from .stages import (
    Prepared,
    RouteStage,
    Stop,
    graph_cells,
    prepare,
    user_cells,
    user_route_warnings,
)

__all__ = ["solve", "smooth", "run_solve", "run_smooth", "NumericError"]


def _smooth(ledger: Ledger, world, prep, route: RouteStage, retries: bool) -> Candidate:
    """Smooth in ``route``'s cells, the time added to ``smooth``."""
    cand = smooth_route(world, prep, route, ledger.options, retries, ledger.until)
    ledger.add("smooth", cand.seconds)
    finite("smooth", cand.smoothing.curve)
    return cand


def _alternative(ledger: Ledger, world, prep, first: Candidate, name: str) -> Candidate:
    """The smoothed candidate of fallback ``name`` (raises when it has no route)."""
    if name == "gears":
        cand = gear_candidate(world, prep, ledger.budgeted(), until=ledger.until)
        ledger.add("route", cand.route.seconds)
        ledger.add("smooth", cand.seconds - cand.route.seconds)
        return cand
    if name == "more segments":
        route = first.route
    elif name == "graph":
        route = graph_cells(world, prep)
        ledger.add("route", route.seconds)
    return _smooth(ledger, world, prep, route, retries=True)


def _attempt(ledger: Ledger, world, prep, first, name: str):
    """Try fallback ``name`` (see :func:`_alternative`): ``(candidate, check)`` when it
    gives a verified, curvature-bounded path, else ``(None, why)`` with the attempt
    recorded."""
    t = time.perf_counter()
    try:
        cand = _alternative(ledger, world, prep, first, name)
    except (RoutingError, DecompositionError) as e:
        spent = time.perf_counter() - t
        ledger.add("route", spent)
        ledger.attempts.append(Attempt("route", name, "no_route", str(e), spent))
        return None, f"{name}: no route"
    if cand.smoothing.curve is None:
        record(ledger, cand, "infeasible", cand.smoothing.message)
        return None, f"{name}: no admissible path either"
    chk = run_check(ledger, world, prep, cand)
    if chk.status == "ok" and bounded(world, cand):
        record(ledger, cand, "ok", "", chk.seconds)
        return cand, chk
    outcome = "error" if chk.status != "ok" else "unbounded"
    reason = chk.message if chk.status != "ok" else "no path within the curvature limit"
    record(ledger, cand, outcome, reason, chk.seconds)
    return None, f"{name}: no admissible path either"


def _own_length(cand: Candidate) -> dict:
    """The route length of a candidate's own route, as ``result.json`` keeps it."""
    length = cand.route.length
    return {"route_length": length} if length is not None else {}


def _fallbacks(ledger: Ledger, world, prep, first: Candidate, lead: dict, skip=()) -> Result:
    """Other cell sequences for the curvature restriction, tried in the order of
    :func:`fallback_routes` (but those in ``skip``, tried already); the first verified,
    curvature-bounded path is returned, else the first route's path (checked only now) with
    the alternatives recorded."""
    opts = ledger.options
    tried = []
    for name in fallback_routes(opts, world):
        if name in skip:
            continue
        if ledger.remaining() <= 0:
            tried.append(f"{name}: not tried (deadline)")
            ledger.attempts.append(Attempt("smooth", name, "timeout", "deadline ran out", 0.0))
            continue
        cand, chk = _attempt(ledger, world, prep, first, name)
        if cand is not None:
            why = (
                f"{name}: the {opts.route} route's cells with the first segment counts admit "
                "no path within the curvature limit"
            )
            return finish(
                ledger, world, prep, cand, chk, _own_length(cand), {"route_fallback": why}
            )
        tried.append(chk)
    late = ledger.timeout("verify")  # no time to check the kept path: no verdict
    if late is not None:
        return late
    chk = run_check(ledger, world, prep, first)
    record(ledger, first, "kept", "no alternative gives a path within the curvature limit")
    return finish(ledger, world, prep, first, chk, lead, {"curvature_alternatives": tried})


def _gears_first(ledger: Ledger, world: World, prep: Prepared, decision) -> Result | None:
    """The gear route of a query whose pose is boxed in (``decision``, a
    :class:`~hybridplan.pipeline.decide.RouteDecision` with ``gears`` set): its result when
    it is verified and curvature-bounded, else None (the attempt recorded)."""
    ledger.attempts.append(Attempt("decide", "gears first", "gears", decision.reason, 0.0))
    cand, chk = _attempt(ledger, world, prep, None, "gears")
    if cand is None:
        return None
    own = _own_length(cand)
    return finish(ledger, world, prep, cand, chk, own, {"route_decision": decision.reason})


def _graph_connections(ledger: Ledger, world: World, prep: Prepared) -> RouteDecision | None:
    """The forward connections (:func:`~.decide.route_connections`) between the poses and the
    graph route over the cells, decided before any other route is planned (measured on 120
    random-heading worlds: on the 95 whose poses were not boxed in, the graph route's and the
    OMPL route's connections agreed every time, 66 free and 29 blocked); None when the graph
    route cannot be found."""
    t = time.perf_counter()
    try:
        graph = graph_cells(world, prep)
    except (RoutingError, DecompositionError):  # the cells connect the poses: not expected
        ledger.add("route", time.perf_counter() - t)
        return None
    ledger.add("route", graph.seconds)
    joins = route_connections(world, graph.points, ledger.options)
    ledger.add("decide", joins.seconds)
    if joins.gears:
        joins = replace(joins, reason=f"the graph route over the cells: {joins.reason}")
    return joins


def _route_kind(ledger: Ledger, world: World, prep: Prepared, route: RouteStage):
    """What the first route's poses need, when both connect to the graph route forward
    (:func:`_graph_connections`): ``None`` when they connect to ``route`` too (smooth it),
    else the graph route (its cells are smoothed first, so the first route's doomed attempt
    is never made)."""
    if route.source == "graph":
        return None
    joins = route_connections(world, route.points, ledger.options)
    ledger.add("decide", joins.seconds)
    if not joins.gears:
        return None
    graph = graph_cells(world, prep)  # planned by _graph_connections: kept, no cost
    why = (
        f"the {route.source} route: {joins.reason.split(', so ')[0]}; the graph route over "
        "the cells connects both poses forward, so its cells are smoothed first"
    )
    ledger.attempts.append(Attempt("decide", "graph first", "graph", why, 0.0))
    ledger.warnings.append(f"graph: {why}")
    return graph


def _footprint_first(ledger: Ledger, world: World, body, decision) -> Result | None:
    """For a robot with a footprint polygon whose circumscribing disc is boxed in at a pose
    (the disc's plain attempts fail there; measured: on 40 of 40 aisle worlds the disc was
    boxed in and every result came from the footprint pass after them), the footprint pass
    first. Its result (ok or not), or None when nothing was decided."""
    if not decision.gears:
        return None
    ledger.attempts.append(
        Attempt("decide", "footprint gears first", "gears", decision.reason, 0.0)
    )
    disc = ledger.result(
        "infeasible", f"with the disc of the footprint's circumradius, {decision.reason}", {}
    )
    return body_pass(ledger, world, body, disc)


def solve(world: World, options: Options | dict | None = None, **kw: Any) -> Result:
    """Plan a smooth, safe path in ``world``.

    Parameters
    ----------
    world : World, mapping or path
        A :class:`~hybridplan.world.model.World`, a world description or a world file path
        (as :class:`hybridplan.Planner`).
    options : Options or dict, optional
        How to plan (defaults: :class:`~hybridplan.options.Options`).
    **kw
        Fields of :class:`~hybridplan.options.Options` (``method="pwl"``, ``lam=5`` or
        ``**{"lambda": 5}``, ...), applied on top of ``options``.

    Returns
    -------
    Result
        ``status`` is ``"ok"``, ``"infeasible"`` (message names where), ``"no_route"``,
        ``"timeout"`` (the deadline ran out before a verdict; the message names the stage) or
        ``"error"`` (the independent check failed); ``attempts`` lists what was tried.

    Raises
    ------
    OptionsError
        For an unknown or invalid option (before any work).

    Examples
    --------
    >>> import hybridplan as hp
    >>> res = hp.solve(hp.load_world("worlds/sparse.yaml"), route="graph", track=False)
    >>> res.status, res.curve.control_points.shape[1:]
    ('ok', (3, 2))
    """
    from ..planner import Planner

    return Planner(world, options, **kw).plan()


def run_solve(world: World, opts: Options) -> Result:
    """:func:`solve` of one query with its options built (what
    :meth:`hybridplan.Planner.plan` runs)."""
    from ..smoothing.curvature import kept_outcomes

    with kept_outcomes():  # the attempts of this query share their curvature outcomes
        return _run_solve(world, opts)


def _run_solve(world: World, opts: Options) -> Result:
    """The body of :func:`run_solve`."""
    ledger = Ledger(world, opts)
    ledger.add("import", preload(opts))
    decision = decide_route(world, opts)
    ledger.add("decide", decision.seconds)
    body = footprint_pass_body(world, opts)
    first = None if body is None else _footprint_first(ledger, world, body, decision)
    if first is not None and first.status in ("ok", "timeout"):
        return first  # a pass cut short by the deadline leaves no time for the disc's
    if first is not None:  # the footprint pass ran and failed: the disc's attempts follow
        ledger.warnings.append(f"footprint gears first: {first.message}")
    # a robot with a footprint polygon plans its gear route in the footprint pass instead
    gears_first = decision if decision.gears and body is None else None
    res = _solve_disc(ledger, world, opts, gears_first)
    if first is not None and not res.ok:
        why = first.message.split("; with the footprint's own regions: ", 1)[-1]
        res.message = f"{res.message}; the footprint pass before it (the disc boxed in): {why}"
    body = footprint_body(world, opts, res) if first is None else None
    if body is not None and ledger.remaining() > 0:
        res = body_pass(ledger, world, body, res)
    return _late_verdict(ledger, res)


def _late_verdict(ledger: Ledger, res: Result) -> Result:
    """A ``timeout`` for a result that is not ok and was reached after the deadline ran out:
    attempts were cut short or not tried, so ``infeasible`` or ``no_route`` would claim
    more than was shown. The verdicts of the decomposition (the eroded free space does not
    connect the poses) are exact and stay."""
    if res.status not in ("infeasible", "no_route") or ledger.remaining() > 0:
        return res
    if any(a["stage"] == "decompose" and a["outcome"] == res.status for a in res.attempts):
        return res
    spent = time.perf_counter() - ledger.t0
    stage = res.attempts[-1]["stage"] if res.attempts else "route"
    res.status = "timeout"
    res.message = (
        f"the deadline of {ledger.options.deadline:g} s ran out in the {stage} stage before a "
        f"drivable path was found ({spent:.2f} s spent; the best so far: {res.message}); raise "
        "it with --deadline / Options(deadline=...)"
    )
    res.metrics["timeout_stage"] = stage
    return res


def _solve_disc(
    ledger: Ledger, world: World, opts: Options, gears_first: RouteDecision | None
) -> Result:
    """The pipeline with the robot as the disc of its circumradius (exact for a round robot):
    decomposition, the gear route first when ``gears_first`` (a boxed-in pose) says so, then
    the route, smoothing, the fallback chain, the check and the drive."""
    prep = prepare(world, opts)
    if isinstance(prep, Stop):
        return ledger.stopped(prep)
    ledger.add("decompose", prep.seconds)
    if gears_first:
        decided = _gears_first(ledger, world, prep, gears_first)
        if decided is not None:
            return decided
    joins = None
    if not gears_first and "gears" in fallback_routes(opts, world):
        joins = _graph_connections(ledger, world, prep)
        if joins is not None and joins.gears:
            gears_first = joins
            decided = _gears_first(ledger, world, prep, joins)
            if decided is not None:
                return decided
    route = first_route(ledger, world, prep)
    if not isinstance(route, RouteStage):
        return route
    if joins is not None and not joins.gears:
        kind = _route_kind(ledger, world, prep, route)
        if kind is not None:
            route = kind
    lead = {"route_length": route.length} if route.length is not None else {}
    if ledger.warnings and route.source == "graph" and opts.route == "ompl":
        lead["route_fallback"] = ledger.warnings[-1]
    if route.source == "ompl-guided":
        lead["route_guided"] = ledger.notes["route_guided"]
    late = ledger.timeout("smooth")  # e.g. a gear route tried first took the time
    if late is not None:
        return late
    first = _smooth(ledger, world, prep, route, retries=route.source == "graph")
    if first.smoothing.curve is None:
        return no_path(ledger, prep, first, lead)
    if opts.curvature_limit and opts.method == "pwb" and first.smoothing.unbounded:
        # the route's cells admit no curvature-bounded path (e.g. a hairpin at a pose)
        record(ledger, first, "unbounded", "no path within the curvature limit")
        skip = ("gears",) if gears_first else ()
        if route.source == "graph":  # its cells were smoothed with every segment count
            skip += ("graph", "more segments")
        return _fallbacks(ledger, world, prep, first, lead, skip)
    late = ledger.timeout("verify")
    if late is not None:
        return late
    chk = run_check(ledger, world, prep, first)
    record(ledger, first, chk.status, "" if chk.status == "ok" else chk.message, chk.seconds)
    return finish(ledger, world, prep, first, chk, lead, {})


def smooth(path, world: World, options: Options | dict | None = None, **kw: Any) -> Result:
    """Post-smooth a user's route (e.g. from their own OMPL planner) inside safe cells.

    Parameters
    ----------
    path : ompl.geometric.PathGeometric or array-like
        SE2 or 2-D real-vector path, or ``(N, 2)`` / ``(N, 3)`` waypoints [m, rad]. Its first and
        last points should be the world's start and goal; the world's start/goal are used as the
        curve's end points.
    world : World, mapping or path
        As for :func:`solve`.
    options : Options or dict, optional
        As for :func:`solve` (the route options do not apply: the route is ``path``).
    **kw
        Fields of :class:`~hybridplan.options.Options`.

    Returns
    -------
    Result
        The same result object as :func:`solve` (``route`` holds the given waypoints).

    Raises
    ------
    OptionsError
        For an unknown or invalid option.
    RoutingError
        When ``path`` is not an OMPL path or an ``(N, 2)`` / ``(N, 3)`` array of numbers.

    Examples
    --------
    >>> import hybridplan as hp
    >>> world = hp.load_world("worlds/sparse.yaml")
    >>> route = hp.solve(world, method="pwl", route="graph", track=False).curve.points
    >>> res = hp.smooth(route, world, track=False)   # any (N, 2) waypoints, or an OMPL path
    >>> res.status, res.warnings
    ('ok', [])
    """
    from ..planner import Planner

    return Planner(world, options, **kw).smooth(path)


def run_smooth(path, world: World, opts: Options) -> Result:
    """:func:`smooth` of one route with its options built (what
    :meth:`hybridplan.Planner.smooth` runs)."""
    from ..smoothing.curvature import kept_outcomes

    with kept_outcomes():  # the attempts of this route share their curvature outcomes
        return _run_smooth(path, world, opts)


def _run_smooth(path, world: World, opts: Options) -> Result:
    """The body of :func:`run_smooth`."""
    from ..routing.ompl_route import path_to_array

    ledger = Ledger(world, opts, user_route=True)
    ledger.add("import", preload(opts))
    pts = np.asarray(path_to_array(path), dtype=float)[:, :2]
    prep = prepare(world, opts)
    if isinstance(prep, Stop):
        return ledger.stopped(prep, route=pts)
    ledger.add("decompose", prep.seconds)
    route = user_cells(world, prep, pts)
    if isinstance(route, Stop):
        return ledger.stopped(route)
    ledger.add("route", route.seconds)
    repairs = user_route_warnings(world, pts)
    ledger.warnings.extend(repairs)
    outcome = "repaired" if repairs else "ok"
    ledger.attempts.append(Attempt("route", "user", outcome, "; ".join(repairs), route.seconds))
    cand = _smooth(ledger, world, prep, route, retries=True)
    if cand.smoothing.curve is None:
        return no_path(ledger, prep, cand, {})
    chk = run_check(ledger, world, prep, cand)
    record(ledger, cand, chk.status, "" if chk.status == "ok" else chk.message, chk.seconds)
    return finish(ledger, world, prep, cand, chk, {}, {})
