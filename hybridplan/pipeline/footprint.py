"""The footprint pass: after the disc (the circumscribing circle of the footprint) gave no
``ok`` path, a gear route checked with the footprint polygon, smoothed in regions that know
the heading (:mod:`hybridplan.smoothing.body`), then checked and driven as any path."""

from __future__ import annotations

import time

from ..errors import DecompositionError, RoutingError
from ..options import Options
from ..result import Result
from ..world.model import World
from .attempts import Attempt, body_prepared, footprint_pass_body, gear_candidate
from .finish import bounded, finish, record, run_check
from .ledger import Ledger
from .stages import Prepared

__all__ = ["footprint_body", "body_pass"]


def footprint_body(world: World, opts: Options, res: Result):
    """The robot's body when the disc's result is not ok and the footprint pass applies
    (:func:`~hybridplan.pipeline.attempts.footprint_pass_body`), else None."""
    if res.status not in ("infeasible", "no_route", "error"):
        return None
    return footprint_pass_body(world, opts)


def body_pass(ledger: Ledger, world: World, body, disc: Result) -> Result:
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
    if "deadline ran out" in why and ledger.remaining() <= 0:  # cut short: no verdict
        disc.status = "timeout"
        disc.message = (
            f"the deadline of {opts.deadline:g} s ran out in the footprint pass ({why}); "
            f"before it, with the disc: {disc.message}"
        )
    else:
        disc.message = f"{disc.message}; with the footprint's own regions: {why}"
    disc.attempts = [a.to_dict() for a in ledger.attempts]
    disc.metrics["timings"] = ledger.closed_timings()
    return disc


def _body_candidate(ledger: Ledger, world: World, prep: Prepared, body, disc: Result):
    """The footprint pass's result (a Result to return) or why it failed (a string)."""
    t = time.perf_counter()
    try:
        cand = gear_candidate(world, prep, ledger.budgeted(), body, ledger.until)
    except (RoutingError, DecompositionError) as e:
        ledger.add("route", time.perf_counter() - t)
        ledger.attempts.append(Attempt("route", "footprint gears", "no_route", str(e), 0.0))
        return f"no route: {e}"
    ledger.add("route", cand.route.seconds)
    ledger.add("smooth", cand.seconds - cand.route.seconds)
    if cand.smoothing.curve is None or not cand.smoothing.info.get("curvature_limited"):
        record(ledger, cand, "infeasible", cand.smoothing.message)
        return cand.smoothing.message
    chk = run_check(ledger, world, prep, cand)
    if chk.status != "ok" or not bounded(world, cand):
        reason = chk.message if chk.status != "ok" else "no path within the curvature limit"
        record(ledger, cand, "error" if chk.status != "ok" else "unbounded", reason, chk.seconds)
        return reason
    record(ledger, cand, "ok", "", chk.seconds)
    own = {
        "route_length": cand.route.length,
        "footprint_pass": disc.message,
        "safety_margin": world.safety_margin,
    }
    res = finish(ledger, world, prep, cand, chk, own, {})
    if res.status == "ok" or disc.curve is None:
        return res
    return res.message
