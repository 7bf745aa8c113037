"""The end of an attempt: the independent check of a candidate, the drive, and the
:class:`~hybridplan.result.Result` of what ``ok`` promises (the margin, the curvature limit,
a drive that touched nothing and reached the goal)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import TimingError, TrackingError
from ..evaluation.evaluate import Checked, Driven, drive
from ..options import Options
from ..result import Result
from ..world.model import World
from .attempts import Attempt, Candidate, check_candidate
from .ledger import Ledger, NumericError
from .stages import Prepared, RouteStage

__all__ = [
    "bounded",
    "cells_fields",
    "drivable_reason",
    "driven_badly",
    "drove",
    "finish",
    "finite",
    "no_path",
    "record",
    "run_check",
]


def cells_fields(prep: Prepared, route: RouteStage) -> dict[str, Any]:
    """The cells, their polygons and the route of a result, from the route stage."""
    return {
        "cells": route.cells,
        "cell_polygons": [prep.dec.cells[c].vertices for c in route.cells],
        "route": route.points,
    }


def finite(stage: str, *values) -> None:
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


def run_check(ledger: Ledger, world, prep, cand: Candidate) -> Checked:
    """The independent check of a candidate, its time added to ``verify``."""
    chk = check_candidate(world, prep, cand, ledger.options)
    ledger.add("verify", chk.seconds)
    return chk


def record(ledger: Ledger, cand: Candidate, outcome: str, reason: str, extra: float = 0.0):
    """Record the smoothing attempt of ``cand`` with its outcome and reason."""
    what = cand.describe(ledger.options)
    ledger.attempts.append(Attempt("smooth", what, outcome, reason, cand.seconds + extra))


def drivable_reason(world: World, opts: Options, curve, chk: Checked) -> str:
    """Why a checked PWB path is not drivable with the curvature limit on (its exact peak
    curvature above ``kappa_max``), or ``""``."""
    if not (opts.curvature_limit and opts.method.startswith("pwb")):
        return ""
    kmax = world.robot.kappa_max
    # quadratic segments: the exact peak; higher degrees: a rigorous bound of it
    peak = curve.max_curvature if curve.degree == 2 else curve.curvature_bound
    if peak <= kmax * (1.0 + 1e-6):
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
    """Peak curvature [1/m] of every segment of ``curve`` (exact for quadratic segments)."""
    return curve.segment_max_curvature


def driven_badly(world: World, driven: Driven) -> str:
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


def finish(
    ledger: Ledger,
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
    why = drivable_reason(world, opts, curve, chk) if status == "ok" else ""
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
        driven, why = drove(ledger, world, curve, driven)
        metrics.update(driven.metrics)
        if driven.metrics.get("tracker") == "tight":
            metrics["tracker_retry"] = ledger.warnings[-1]
    if why:
        status, message = "infeasible", why
        metrics["infeasible_reason"] = why.split(":", 1)[0]
    if chk.status == "ok" and world.robot.max_steering_rate is not None:
        metrics.update(_curvature_rate(world, curve))
    res = ledger.result(
        status,
        message,
        metrics,
        curve=curve if chk.status == "ok" else None,
        **cells_fields(prep, cand.route),
    )
    if driven is not None:
        res.trajectory, res.tracking = driven.trajectory, driven.tracking
    return res


def _curvature_rate(world: World, curve) -> dict:
    """With a steering-rate limit: the curvature rate it allows, the path's and who holds it
    (:func:`~hybridplan.smoothing.curvature_rate.curvature_rate_report`)."""
    from ..smoothing.curvature_rate import curvature_rate_report

    rep = curvature_rate_report(curve, world.robot)
    return {} if rep is None else rep.to_metrics()


def drove(ledger: Ledger, world: World, curve, driven: Driven) -> tuple[Driven, str]:
    """The drive that counts and why it breaks ``ok`` (or ``""``). When the default
    (adaptive) tracker's drive touches an obstacle or misses the goal, the path is driven again
    with the ``tight`` rule (shorter look-ahead, slower in turns); that drive counts if it
    is clean (``metrics.tracker``: ``tight``, with a warning), else the first one does."""
    finite("timing", driven.trajectory.x, driven.trajectory.y, driven.trajectory.v)
    finite("tracking", driven.tracking.x, driven.tracking.y)
    for k, v in driven.times.items():
        ledger.add(k, v)
    why = driven_badly(world, driven)
    opts = ledger.options
    if not why or opts.lookahead != "adaptive" or opts.lookahead_distance is not None:
        return driven, why
    if ledger.remaining() <= 0:  # no time for a second drive: the first one's verdict
        return driven, why
    try:
        again = drive(world, curve, None, "tight", trajectory=driven.trajectory)
    except (TimingError, TrackingError):
        return driven, why
    for k, v in again.times.items():
        ledger.add(k, v)
    if driven_badly(world, again):
        return driven, why
    ledger.warnings.append(
        f"tracking: with the default look-ahead the robot {why.split('robot', 1)[-1].strip()}; "
        "driven again with lookahead='tight' (look-ahead 0.2 to 0.8 turning radii, slower in "
        "turns), which kept clear and reached the goal"
    )
    again.metrics["tracker"] = "tight"
    return again, ""


def no_path(ledger: Ledger, prep: Prepared, cand: Candidate, lead: dict) -> Result:
    """The QP is infeasible in the candidate's cells."""
    record(ledger, cand, "infeasible", cand.smoothing.message)
    metrics = {**lead, **cand.smoothing.info}
    fields_ = cells_fields(prep, cand.route)
    return ledger.result("infeasible", cand.smoothing.message, metrics, **fields_)


def bounded(world: World, cand: Candidate) -> bool:
    """The candidate's path is within the curvature limit (exact peak curvature)."""
    curve = cand.smoothing.curve
    return curve is not None and curve.max_curvature <= world.robot.kappa_max * (1.0 + 1e-6)
