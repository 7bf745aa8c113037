"""Run the stages and assemble the :class:`~hybridplan.result.Result` from their values.

:func:`solve` plans from a world; :func:`smooth` post-smooths a user's own route (an OMPL
``PathGeometric`` or an array of waypoints). Both take an :class:`~hybridplan.options.Options`
(or its fields as keywords).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import (
    DecompositionError,
    HybridPlanError,
    RoutingError,
    TimingError,
    TrackingError,
)
from ..evaluation.evaluate import Checked, Driven, drive
from ..options import Options
from ..result import Result
from ..world.model import World
from .attempts import (
    Attempt,
    Candidate,
    body_prepared,
    check_candidate,
    fallback_routes,
    gear_candidate,
    smooth_route,
)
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

__all__ = ["solve", "smooth", "NumericError"]


class NumericError(HybridPlanError):
    """A stage produced NaN or infinity (the message names the stage)."""


@dataclass
class _Ledger:
    """What the orchestrator records while the stages run: stage timings [s] (summed over
    attempts, in the order the stages first ran) and the attempts. Owned by one call of
    :func:`solve` / :func:`smooth`; no stage sees it."""

    world: World
    options: Options
    user_route: bool = False
    timings: dict[str, float] = field(default_factory=dict)
    attempts: list[Attempt] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    t0: float = field(default_factory=time.perf_counter)

    def add(self, stage: str, seconds: float) -> None:
        self.timings[stage] = self.timings.get(stage, 0.0) + seconds

    def remaining(self) -> float:
        """Seconds left of the options' deadline."""
        return self.options.deadline - (time.perf_counter() - self.t0)

    def budgeted(self) -> Options:
        """The options with OMPL's time limit cut to what remains of the deadline."""
        left = max(self.remaining(), 1e-3)
        if left >= self.options.time_limit:
            return self.options
        return replace(self.options, time_limit=left)

    def timeout(self, before: str) -> Result | None:
        """A ``timeout`` result when the deadline has run out before stage ``before``."""
        if self.remaining() > 0:
            return None
        spent = time.perf_counter() - self.t0
        msg = (
            f"the deadline of {self.options.deadline:g} s ran out before the {before} stage "
            f"({spent:.2f} s spent); raise it with --deadline / Options(deadline=...)"
        )
        self.attempts.append(Attempt(before, before, "timeout", msg, 0.0))
        return self.result("timeout", msg, {})

    def closed_timings(self) -> dict[str, float]:
        return {**self.timings, "total": time.perf_counter() - self.t0}

    def result(self, status: str, message: str, metrics: dict, **fields: Any) -> Result:
        metrics = {**metrics, "timings": self.closed_timings()}
        return Result(
            status,
            message,
            self.options.method,
            metrics=metrics,
            options=self.options.to_dict(self.world, self.user_route),
            world=self.world.name,
            attempts=[a.to_dict() for a in self.attempts],
            warnings=list(self.warnings),
            **fields,
        )

    def stopped(self, stop: Stop, route: np.ndarray | None = None) -> Result:
        self.add(stop.stage, stop.seconds)
        self.attempts.append(Attempt(stop.stage, stop.stage, stop.status, stop.message, 0.0))
        pts = stop.route if stop.route is not None else route
        return self.result(stop.status, stop.message, dict(stop.metrics), route=pts)


def preload(options: Options) -> float:
    """Import the modules that ``options`` will use, so that the stage timings measure work
    and not imports; returns the wall time [s] (``timings.import`` of a first solve).

    The route planner (OMPL), the footprint checker (FCL) and TOPPRA load only when the
    options need them; a module already loaded costs nothing.
    """
    import importlib

    t = time.perf_counter()
    names = [
        "hybridplan.cells.decomposition",
        "hybridplan.routing.graph",
        "hybridplan.routing.cells",
        "hybridplan.smoothing.regions",
        "hybridplan.smoothing.pwb",
        "hybridplan.smoothing.pwl",
        "hybridplan.evaluation.verify",
        "proxsuite",
    ]
    if options.curvature_limit and options.method.startswith("pwb"):
        names += ["hybridplan.smoothing.curvature", "clarabel"]
    if options.route == "ompl":
        names += ["hybridplan.routing.ompl_route", "ompl.base", "ompl.geometric", "fcl"]
    if options.track:
        names += ["hybridplan.timing", "hybridplan.tracking.pure_pursuit", "fcl"]
        names += ["hybridplan.evaluation.metrics", "hybridplan.timing.loader"]
    for name in names:
        importlib.import_module(name)
    if options.track:
        from ..timing.loader import import_toppra

        import_toppra()
    return time.perf_counter() - t


def _cells_fields(prep: Prepared, route: RouteStage) -> dict[str, Any]:
    return {
        "cells": route.cells,
        "cell_polygons": [prep.dec.cells[c].vertices for c in route.cells],
        "route": route.points,
    }


def _smooth(ledger: _Ledger, world, prep, route: RouteStage, retries: bool) -> Candidate:
    cand = smooth_route(world, prep, route, ledger.options, retries)
    ledger.add("smooth", cand.seconds)
    _finite("smooth", cand.smoothing.curve)
    return cand


def _finite(stage: str, *values) -> None:
    """Raise :class:`NumericError` naming ``stage`` when a value it produced holds NaN or
    infinity (inputs are range-checked at load, so this is a bug, never noise)."""
    for v in values:
        if v is None:
            continue
        arr = getattr(v, "control_points", None)
        arr = getattr(v, "points", None) if arr is None else arr
        arr = np.asarray(v if arr is None else arr, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise NumericError(
                f"the {stage} stage produced a non-finite value (NaN or infinity): a bug, "
                "please report it with the world and options"
            )


def _check(ledger: _Ledger, world, prep, cand: Candidate) -> Checked:
    chk = check_candidate(world, prep, cand, ledger.options)
    ledger.add("verify", chk.seconds)
    return chk


def _attempt(ledger: _Ledger, cand: Candidate, outcome: str, reason: str, extra: float = 0.0):
    what = cand.describe(ledger.options)
    ledger.attempts.append(Attempt("smooth", what, outcome, reason, cand.seconds + extra))


def _drivable(world: World, opts: Options, curve, chk: Checked) -> str:
    """Why a checked PWB path is not drivable with the curvature limit on (its exact peak
    curvature above ``kappa_max``), or ``""``."""
    if not (opts.curvature_limit and opts.method.startswith("pwb")):
        return ""
    kmax = world.robot.kappa_max
    if curve.max_curvature <= kmax * (1.0 + 1e-6):
        return ""
    k = np.asarray(_segment_peaks(curve))
    i = int(np.argmax(k))
    p = curve.control_points[i, 1]
    return (
        f"curvature: the best path found has peak curvature {k[i]:.3g} 1/m at segment {i} "
        f"near ({p[0]:.2f}, {p[1]:.2f}) m, above the robot's limit {kmax:.3f} 1/m (turning "
        f"radius {1.0 / kmax:.2f} m); the robot cannot drive it"
    )


def _segment_peaks(curve):
    from ..curves import quad_bezier_max_curvature

    return quad_bezier_max_curvature(curve.control_points)


def _driven_badly(world: World, driven: Driven) -> str:
    """Why the driven run breaks the promise of ``ok`` (footprint entering an obstacle, goal
    not reached), naming where, or ``""``."""
    m = driven.metrics
    c = m.get("min_footprint_clearance")
    if c is not None and c < 0:
        from ..routing.collision import FootprintChecker

        poses = np.asarray(driven.tracking.poses)
        k = int(np.argmin(FootprintChecker(world).clearances(poses)))
        x, y = poses[k, 0], poses[k, 1]
        return (
            f"driving: the tracked robot's footprint entered an obstacle near ({x:.2f}, "
            f"{y:.2f}) m (clearance {c:.3f} m) although the path keeps the margin"
        )
    if m.get("reached_goal") is False:
        x, y = np.asarray(driven.tracking.poses)[-1, :2]
        how = "within its time-out" if m.get("timed_out") else "within the goal tolerance"
        return (
            f"driving: the tracked robot did not reach the goal {how} (it stopped near "
            f"({x:.2f}, {y:.2f}) m)"
        )
    return ""


def _finish(
    ledger: _Ledger,
    world: World,
    prep: Prepared,
    cand: Candidate,
    chk: Checked,
    lead: dict,
    extra: dict,
) -> Result:
    """The result of a checked candidate, driven when it is ok and tracking is on.

    ``ok`` is a promise to the robot: the path keeps the margin (the independent check), its
    curvature is within the limit (PWB with the limit on) and, with tracking, the robot
    drove it without touching an obstacle and reached the goal. A path that keeps the margin
    but breaks one of the others is ``infeasible`` with ``metrics.infeasible_reason``
    (``curvature`` or ``driving``), and the curve is kept in the result for inspection.
    """
    opts = ledger.options
    metrics = {**lead, **cand.smoothing.info, **chk.metrics, **extra}
    curve = cand.smoothing.curve
    status, message = chk.status, chk.message
    why = _drivable(world, opts, curve, chk) if status == "ok" else ""
    driven: Driven | None = None
    if status == "ok" and not why and opts.track:
        late = ledger.timeout("timing")
        if late is not None:  # ok needs the drive: a path that was not driven is not ok
            return late
        try:
            driven = drive(world, curve, opts.lookahead_distance, opts.lookahead)
        except TimingError as e:  # the path keeps the margin; TOPPRA could not time it
            why = f"timing: the path could not be timed: {e}"
        except TrackingError as e:
            why = f"driving: the path could not be driven: {e}"
    if driven is not None:
        driven, why = _drove(ledger, world, curve, driven)
        metrics.update(driven.metrics)
        if driven.metrics.get("tracker") == "tight":
            metrics["tracker_retry"] = ledger.warnings[-1]
    if why:
        status, message = "infeasible", why
        metrics["infeasible_reason"] = why.split(":", 1)[0]
    res = ledger.result(
        status,
        message,
        metrics,
        curve=curve if chk.status == "ok" else None,
        **_cells_fields(prep, cand.route),
    )
    if driven is not None:
        res.trajectory, res.tracking = driven.trajectory, driven.tracking
    return res


def _drove(ledger: _Ledger, world: World, curve, driven: Driven) -> tuple[Driven, str]:
    """The drive that counts and why it breaks ``ok`` (or ``""``). When the default
    (adaptive) tracker's drive touches an obstacle or misses the goal, the path is driven again
    with the ``tight`` rule (shorter look-ahead, slower in turns); that drive counts if it
    is clean (``metrics.tracker``: ``tight``, with a warning), else the first one does."""
    _finite("timing", driven.trajectory.x, driven.trajectory.y, driven.trajectory.v)
    _finite("tracking", driven.tracking.x, driven.tracking.y)
    for k, v in driven.times.items():
        ledger.add(k, v)
    why = _driven_badly(world, driven)
    opts = ledger.options
    if not why or opts.lookahead != "adaptive" or opts.lookahead_distance is not None:
        return driven, why
    if ledger.remaining() <= 0:  # no time for a second drive: the first one's verdict
        return driven, why
    try:
        again = drive(world, curve, None, "tight")
    except (TimingError, TrackingError):
        return driven, why
    for k, v in again.times.items():
        ledger.add(k, v)
    if _driven_badly(world, again):
        return driven, why
    ledger.warnings.append(
        f"tracking: with the default look-ahead the robot {why.split('robot', 1)[-1].strip()}; "
        "driven again with lookahead='tight' (look-ahead 0.2 to 0.8 turning radii, slower in "
        "turns), which kept clear and reached the goal"
    )
    again.metrics["tracker"] = "tight"
    return again, ""


def _no_path(ledger: _Ledger, prep: Prepared, cand: Candidate, lead: dict) -> Result:
    """The QP is infeasible in the candidate's cells."""
    _attempt(ledger, cand, "infeasible", cand.smoothing.message)
    metrics = {**lead, **cand.smoothing.info}
    fields_ = _cells_fields(prep, cand.route)
    return ledger.result("infeasible", cand.smoothing.message, metrics, **fields_)


def _alternative(ledger: _Ledger, world, prep, first: Candidate, name: str) -> Candidate:
    """The smoothed candidate of fallback ``name`` (raises when it has no route)."""
    if name == "gears":
        cand = gear_candidate(world, prep, ledger.budgeted())
        ledger.add("route", cand.route.seconds)
        ledger.add("smooth", cand.seconds - cand.route.seconds)
        return cand
    if name == "more segments":
        route = first.route
    elif name == "graph":
        route = graph_cells(world, prep)
        ledger.add("route", route.seconds)
    return _smooth(ledger, world, prep, route, retries=True)


def _bounded(world: World, cand: Candidate) -> bool:
    """The candidate's path is within the curvature limit (exact peak curvature)."""
    curve = cand.smoothing.curve
    return curve is not None and curve.max_curvature <= world.robot.kappa_max * (1.0 + 1e-6)


def _fallbacks(ledger: _Ledger, world, prep, first: Candidate, lead: dict) -> Result:
    """Other cell sequences for the curvature restriction, tried in the order of
    :func:`fallback_routes`; the first verified, curvature-bounded path is returned, else
    the first route's path (checked only now) with the alternatives recorded."""
    opts = ledger.options
    tried = []
    for name in fallback_routes(opts):
        if ledger.remaining() <= 0:
            tried.append(f"{name}: not tried (deadline)")
            ledger.attempts.append(Attempt("smooth", name, "timeout", "deadline ran out", 0.0))
            continue
        t = time.perf_counter()
        try:
            cand = _alternative(ledger, world, prep, first, name)
        except (RoutingError, DecompositionError) as e:
            ledger.add("route", time.perf_counter() - t)
            ledger.attempts.append(Attempt("route", name, "no_route", str(e), 0.0))
            tried.append(f"{name}: no route")
            continue
        if cand.smoothing.curve is None:
            _attempt(ledger, cand, "infeasible", cand.smoothing.message)
            tried.append(f"{name}: no admissible path either")
            continue
        chk = _check(ledger, world, prep, cand)
        if chk.status == "ok" and _bounded(world, cand):
            _attempt(ledger, cand, "ok", "", chk.seconds)
            why = (
                f"{name}: the {opts.route} route's cells with the first segment counts admit "
                "no path within the curvature limit"
            )
            length = cand.route.length
            own = {"route_length": length} if length is not None else {}
            return _finish(ledger, world, prep, cand, chk, own, {"route_fallback": why})
        outcome = "error" if chk.status != "ok" else "unbounded"
        reason = chk.message if chk.status != "ok" else "no path within the curvature limit"
        _attempt(ledger, cand, outcome, reason, chk.seconds)
        tried.append(f"{name}: no admissible path either")
    chk = _check(ledger, world, prep, first)
    _attempt(ledger, first, "kept", "no alternative gives a path within the curvature limit")
    return _finish(ledger, world, prep, first, chk, lead, {"curvature_alternatives": tried})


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
        ``status`` is ``"ok"``, ``"infeasible"`` (message names where), ``"no_route"`` or
        ``"error"`` (the independent check failed); ``attempts`` lists what was tried.

    Raises
    ------
    OptionsError
        For an unknown or invalid option (before any work).
    """
    opts = Options.build(options, **kw)
    ledger = _Ledger(world, opts)
    ledger.add("import", preload(opts))
    res = _solve_disc(ledger, world, opts)
    body = _footprint_body(world, opts, res)
    if body is None or ledger.remaining() <= 0:
        return res
    return _body_pass(ledger, world, body, res)


def _solve_disc(ledger: _Ledger, world: World, opts: Options) -> Result:
    """The pipeline with the robot as the disc of its circumradius (exact for a round robot):
    decomposition, route, smoothing, the fallback chain, the check and the drive."""
    prep = prepare(world, opts)
    if isinstance(prep, Stop):
        return ledger.stopped(prep)
    ledger.add("decompose", prep.seconds)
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
        return _no_path(ledger, prep, first, lead)
    if opts.curvature_limit and opts.method == "pwb" and first.smoothing.unbounded:
        # the route's cells admit no curvature-bounded path (e.g. a hairpin at a pose)
        _attempt(ledger, first, "unbounded", "no path within the curvature limit")
        return _fallbacks(ledger, world, prep, first, lead)
    late = ledger.timeout("verify")
    if late is not None:
        return late
    chk = _check(ledger, world, prep, first)
    _attempt(ledger, first, chk.status, "" if chk.status == "ok" else chk.message, chk.seconds)
    return _finish(ledger, world, prep, first, chk, lead, {})


def _footprint_body(world: World, opts: Options, res: Result):
    """The robot's body when the disc's result is not ok and the footprint pass applies (a
    footprint robot, PWB with the curvature limit, eroded polytopes), else None."""
    if res.status not in ("infeasible", "no_route", "error"):
        return None
    if not (opts.method == "pwb" and opts.curvature_limit and opts.polytopes == "eroded"):
        return None
    from ..smoothing.body import body_of

    return body_of(world)


def _body_pass(ledger: _Ledger, world: World, body, disc: Result) -> Result:
    """The footprint's own pass, after the disc gave no ok path: a gear route whose states
    are checked with the footprint polygon, smoothed in regions that know the heading
    (:func:`~hybridplan.smoothing.body.body_regions`), checked and driven as any path. Its
    result when it is ok (or the disc found no curve at all), else the disc's result with
    both reasons and every attempt."""
    opts = ledger.options
    prep = body_prepared(world, opts, body)
    if prep is None:
        why = (
            "the free space eroded by the margin + the footprint's inscribed radius "
            f"({body.point_clearance:.3f} m) does not hold the start and the goal"
        )
        ledger.attempts.append(Attempt("decompose", "footprint gears", "infeasible", why, 0.0))
    else:
        ledger.add("decompose", prep.seconds)
        why = _body_candidate(ledger, world, prep, body, disc)
        if isinstance(why, Result):
            return why
    disc.message = f"{disc.message}; with the footprint's own regions: {why}"
    disc.attempts = [a.to_dict() for a in ledger.attempts]
    disc.metrics["timings"] = ledger.closed_timings()
    return disc


def _body_candidate(ledger: _Ledger, world: World, prep: Prepared, body, disc: Result):
    """The footprint pass's result (a Result to return) or why it failed (a string)."""
    t = time.perf_counter()
    try:
        cand = gear_candidate(world, prep, ledger.budgeted(), body)
    except (RoutingError, DecompositionError) as e:
        ledger.add("route", time.perf_counter() - t)
        ledger.attempts.append(Attempt("route", "footprint gears", "no_route", str(e), 0.0))
        return f"no route: {e}"
    ledger.add("route", cand.route.seconds)
    ledger.add("smooth", cand.seconds - cand.route.seconds)
    if cand.smoothing.curve is None or not cand.smoothing.info.get("curvature_limited"):
        _attempt(ledger, cand, "infeasible", cand.smoothing.message)
        return cand.smoothing.message
    chk = _check(ledger, world, prep, cand)
    if chk.status != "ok" or not _bounded(world, cand):
        reason = chk.message if chk.status != "ok" else "no path within the curvature limit"
        _attempt(ledger, cand, "error" if chk.status != "ok" else "unbounded", reason, chk.seconds)
        return reason
    _attempt(ledger, cand, "ok", "", chk.seconds)
    own = {
        "route_length": cand.route.length,
        "footprint_pass": disc.message,
        "safety_margin": world.safety_margin,
    }
    res = _finish(ledger, world, prep, cand, chk, own, {})
    if res.status == "ok" or disc.curve is None:
        return res
    return res.message


def _route(ledger: _Ledger, world: World, prep: Prepared) -> RouteStage | Result:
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
    return route


def _share(ledger: _Ledger, first: bool) -> Options:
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
    """
    from ..routing.ompl_route import path_to_array

    opts = Options.build(options, **kw)
    ledger = _Ledger(world, opts, user_route=True)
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
        return _no_path(ledger, prep, cand, {})
    chk = _check(ledger, world, prep, cand)
    _attempt(ledger, cand, chk.status, "" if chk.status == "ok" else chk.message, chk.seconds)
    return _finish(ledger, world, prep, cand, chk, {}, {})
