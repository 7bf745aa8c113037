"""Checking a path the way a robot would use it: independent verification, then timing and
driving (TOPPRA, pure pursuit on the bicycle model) with their metrics."""

from __future__ import annotations

import time

from ..clock import Clock
from ..result import Result
from ..world.model import World

__all__ = ["finish", "drive"]


def finish(
    world: World,
    method: str,
    curve,
    dec,
    cells,
    route,
    clock: Clock,
    metrics: dict,
    track: bool,
    options: dict,
) -> Result:
    """Check ``curve`` independently (clearance, continuity, end points, headings), build the
    result (``error`` if a check fails) and, with ``track``, time and drive it."""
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

    def result(status: str, message: str, path) -> Result:
        return Result(
            status,
            message,
            method,
            path,
            cells,
            polys,
            route,
            metrics,
            options=options,
            world=world.name,
        )

    if not chk["clearance_ok"]:
        why = (
            " (the paper's safe polytopes do not guarantee it; use polytopes='eroded')"
            if options.get("polytopes") == "paper"
            else " (a bug: please report)"
        )
        return result(
            "error",
            f"independent check failed: clearance {chk['min_clearance']:.4f}"
            f" m < {world.clearance:.4f} m{why}",
            None,
        )
    if method.startswith("pwb"):  # a PWB path must leave and reach the poses along their yaw
        bad = [k for k in ("start", "goal") if (chk[f"{k}_heading_error"] or 0.0) > 1e-4]
        if bad:
            err = chk[bad[0] + "_heading_error"]
            return result(
                "error",
                f"independent check failed: the {bad[0]} heading is off by "
                f"{err:.4f} rad (a bug: please report)",
                None,
            )
    res = result("ok", "verified path", curve)
    if track:
        drive(world, res, clock)
    metrics["timings"] = clock.total()
    return res


def drive(world: World, res: Result, clock: Clock, lookahead: str = "adaptive") -> None:
    """Time-parameterise ``res.curve`` (TOPPRA) and drive it (pure pursuit with the look-ahead
    rule ``res.options["lookahead"]`` if set, else ``lookahead``: "adaptive" or "paper");
    adds the trajectory, the tracking and their metrics to ``res``."""
    from ..routing.collision import FootprintChecker
    from ..timing import time_parameterize
    from ..tracking.pure_pursuit import track as pp_track
    from .metrics import tracking_metrics

    t = time.perf_counter()
    traj = time_parameterize(res.curve, world.robot)
    t = clock.lap("timing", t)
    tr = pp_track(
        res.curve,
        world.robot,
        lookahead_distance=res.options.get("lookahead_distance"),
        lookahead=res.options.get("lookahead", lookahead),
    )
    t = clock.lap("tracking", t)
    checker = FootprintChecker(world)
    res.metrics.update(tracking_metrics(res.curve, tr, world.robot, checker.clearances))
    res.metrics["trajectory_duration"] = traj.duration
    res.metrics["curvature_violations"] = len(traj.curvature_violations)
    clock.lap("metrics", t)
    res.trajectory, res.tracking = traj, tr
