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
from .decide import decide_route
from .finish import bounded, finish, finite, no_path, record, run_check
from .footprint import body_pass, footprint_body
from .ledger import Ledger, NumericError, preload
from .stages import (
    Prepared,
    RouteStage,
    Stop,
    graph_cells,
    guided_route,
    prepare,
    primary_route,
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
        ledger.add("route", time.perf_counter() - t)
        ledger.attempts.append(Attempt("route", name, "no_route", str(e), 0.0))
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
    :class:`~hybridplan.pipeline.decide.RouteDecision`): its result when it is verified and
    curvature-bounded, else None (the attempt recorded). A robot with a footprint polygon
    plans its gear route in the footprint pass instead (:func:`_footprint_first`)."""
    if not decision.gears or footprint_pass_body(world, ledger.options) is not None:
        return None
    ledger.attempts.append(Attempt("decide", "gears first", "gears", decision.reason, 0.0))
    cand, chk = _attempt(ledger, world, prep, None, "gears")
    if cand is None:
        return None
    own = _own_length(cand)
    return finish(ledger, world, prep, cand, chk, own, {"route_decision": decision.reason})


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
    world : World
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
    res = _solve_disc(ledger, world, opts, decision)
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


def _solve_disc(ledger: Ledger, world: World, opts: Options, decision) -> Result:
    """The pipeline with the robot as the disc of its circumradius (exact for a round robot):
    decomposition, route, smoothing, the fallback chain, the check and the drive."""
    prep = prepare(world, opts)
    if isinstance(prep, Stop):
        return ledger.stopped(prep)
    ledger.add("decompose", prep.seconds)
    decided = _gears_first(ledger, world, prep, decision)
    if decided is not None:
        return decided
    tried_gears = any(a.what == "gears first" for a in ledger.attempts)
    route = _route(ledger, world, prep)
    if not isinstance(route, RouteStage):
        return route
    lead = {"route_length": route.length} if route.length is not None else {}
    if ledger.warnings and route.source == "graph" and opts.route == "ompl":
        lead["route_fallback"] = ledger.warnings[-1]
    if route.source == "ompl-guided":
        lead["route_guided"] = ledger.warnings[-1]
    first = _smooth(ledger, world, prep, route, retries=route.source == "graph")
    if first.smoothing.curve is None:
        return no_path(ledger, prep, first, lead)
    if opts.curvature_limit and opts.method == "pwb" and first.smoothing.unbounded:
        # the route's cells admit no curvature-bounded path (e.g. a hairpin at a pose)
        record(ledger, first, "unbounded", "no path within the curvature limit")
        skip = ("gears",) if tried_gears else ()
        if route.source == "graph":  # its cells were smoothed with every segment count
            skip += ("graph", "more segments")
        return _fallbacks(ledger, world, prep, first, lead, skip)
    late = ledger.timeout("verify")
    if late is not None:
        return late
    chk = run_check(ledger, world, prep, first)
    record(ledger, first, chk.status, "" if chk.status == "ok" else chk.message, chk.seconds)
    return finish(ledger, world, prep, first, chk, lead, {})


def _route(ledger: Ledger, world: World, prep: Prepared) -> RouteStage | Result:
    """The first route: the options' own; when OMPL finds none within its share of the time
    limit (the decomposition already connects start and goal), OMPL's PRM sampling the graph
    route's cells (:func:`guided_route`), then the graph route itself, each with a warning
    (``route_guided`` / ``route_fallback``) and every attempt recorded."""
    late = ledger.timeout("route")
    if late is not None:
        return late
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


def smooth(path, world: World, options: Options | dict | None = None, **kw: Any) -> Result:
    """Post-smooth a user's route (e.g. from their own OMPL planner) inside safe cells.

    Parameters
    ----------
    path : ompl.geometric.PathGeometric or array-like
        SE2 or 2-D real-vector path, or ``(N, 2)`` / ``(N, 3)`` waypoints [m, rad]. Its first and
        last points should be the world's start and goal; the world's start/goal are used as the
        curve's end points.
    world : World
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
