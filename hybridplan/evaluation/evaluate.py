"""Checking a path the way a robot would use it: the independent check, then timing and
driving (TOPPRA, pure pursuit on the bicycle model) with their metrics. Each returns a value;
nothing is written into a result."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..curves import BezierCurve, Polyline
from ..world.model import World

__all__ = ["Checked", "Driven", "check", "drive"]


@dataclass(frozen=True, eq=False)
class Checked:
    """The independent check of one path.

    Attributes
    ----------
    status : {"ok", "error"}
        ``error`` when the path breaks the clearance or (PWB) a pose's heading.
    message : str
    metrics : dict
        ``path_length`` [m], ``max_curvature`` [1/m], ``kappa_limit``, ``min_clearance`` and
        ``required_clearance`` [m], the C0/C1/end-point/heading residuals, ``n_segments``,
        ``n_cells``.
    seconds : float
        Wall time of the check [s].
    """

    status: str
    message: str
    metrics: dict
    seconds: float


@dataclass(frozen=True, eq=False)
class Driven:
    """A path timed (TOPPRA) and driven (pure pursuit).

    Attributes
    ----------
    trajectory : hybridplan.timing.Trajectory
    tracking : hybridplan.tracking.pure_pursuit.Tracking
    metrics : dict
        The tracking metrics (deviation, execution time, driven curvature, footprint
        clearance, ...), ``trajectory_duration`` [s] and ``curvature_violations``.
    times : dict
        Wall time [s] of the ``timing``, ``tracking`` and ``metrics`` steps.
    """

    trajectory: Any
    tracking: Any
    metrics: dict
    times: dict = field(default_factory=dict)


def check(
    world: World, method: str, curve: BezierCurve | Polyline, n_cells: int, paper: bool = False
) -> Checked:
    """Check ``curve`` independently (clearance, continuity, end points, headings).

    Parameters
    ----------
    world : World
    method : str
        A PWB path must also leave and reach the poses along their yaw.
    curve : BezierCurve or Polyline
    n_cells : int
        Cells of the decomposition (recorded in the metrics).
    paper : bool
        The path was smoothed in the paper's safe polytopes (named in the message when the
        clearance fails).
    """
    from .metrics import smoothness_metrics
    from .verify import check_path

    t = time.perf_counter()
    chk = check_path(world, curve)
    metrics = dict(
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
        n_cells=n_cells,
        n_cusps=curve.n_cusps,
        **smoothness_metrics(curve),
    )
    if "c2" in chk:  # a curvature-continuous curve (degree 3): its joints and its bound
        metrics.update(degree=curve.degree, c2_residual=chk["c2"])
        metrics["curvature_bound"] = chk["curvature_bound"]
    if "min_footprint_clearance_planned" in chk:  # only with a footprint (round: as before)
        metrics["min_footprint_clearance_planned"] = chk["min_footprint_clearance_planned"]
    status, message = "ok", "verified path"
    # with a footprint the body along the curve decides (the disc is only the planner's means)
    disc_ok = chk["clearance_ok"] or "footprint_ok" in chk
    if not disc_ok:
        why = (
            " (the paper's safe polytopes do not guarantee it; use polytopes='eroded')"
            if paper
            else " (a bug: please report)"
        )
        status = "error"
        message = (
            f"independent check failed: clearance {chk['min_clearance']:.4f}"
            f" m < {world.clearance:.4f} m{why}"
        )
    elif not chk.get("footprint_ok", True):
        x, y, yaw = chk["footprint_worst_pose"]
        status = "error"
        message = (
            f"independent check failed: the footprint at ({x:.2f}, {y:.2f}) m, heading "
            f"{yaw:.2f} rad, is {chk['min_footprint_clearance_planned']:.4f} m from an "
            f"obstacle or the boundary, closer than the margin {world.safety_margin:.4f} m"
            + (
                " (the paper's safe polytopes do not guarantee it; use polytopes='eroded')"
                if paper
                else ""
            )
        )
    elif chk.get("c2", 0.0) > 1e-6 * (1.0 + curve.length):
        status = "error"
        message = (
            f"independent check failed: a C2 joint jumps by {chk['c2']:.3g} m (a bug: please "
            "report)"
        )
    elif method.startswith("pwb"):
        bad = [k for k in ("start", "goal") if (chk[f"{k}_heading_error"] or 0.0) > 1e-4]
        if bad:
            err = chk[bad[0] + "_heading_error"]
            status = "error"
            message = (
                f"independent check failed: the {bad[0]} heading is off by "
                f"{err:.4f} rad (a bug: please report)"
            )
    return Checked(status, message, metrics, time.perf_counter() - t)


def drive(
    world: World,
    curve: BezierCurve | Polyline,
    lookahead_distance: float | None = None,
    lookahead: str = "adaptive",
    trajectory=None,
) -> Driven:
    """Time-parameterise ``curve`` (TOPPRA, per gear segment) and drive it (pure pursuit).

    Parameters
    ----------
    world : World
    curve : BezierCurve or Polyline
    lookahead_distance : float, optional
        A fixed pure-pursuit look-ahead [m] (overrides ``lookahead``).
    lookahead : {"adaptive", "paper"}
        The look-ahead rule: regulated by the path's curvature and the speed (default), or
        the paper's 15 reference samples.
    trajectory : Trajectory, optional
        The curve's TOPPRA trajectory, when already computed (it does not depend on the
        look-ahead): reused, and ``times["timing"]`` is 0.
    """
    from ..routing.collision import FootprintChecker
    from ..timing import time_parameterize
    from ..tracking.pure_pursuit import track as pp_track
    from .metrics import tracking_metrics

    times = {}
    t = time.perf_counter()
    traj = time_parameterize(curve, world.robot) if trajectory is None else trajectory
    times["timing"] = time.perf_counter() - t
    t = time.perf_counter()
    tr = pp_track(curve, world.robot, lookahead_distance=lookahead_distance, lookahead=lookahead)
    times["tracking"] = time.perf_counter() - t
    t = time.perf_counter()
    clearances = FootprintChecker(world).clearances
    if world.robot.footprint is not None:  # the body measured by shapely too, the lower wins
        from .footprint import footprint_clearances

        fcl_clearances = clearances

        def clearances(poses):
            return np.minimum(fcl_clearances(poses), footprint_clearances(world, poses))

    metrics = tracking_metrics(curve, tr, world.robot, clearances)
    metrics["trajectory_duration"] = traj.duration
    metrics["curvature_violations"] = len(traj.curvature_violations)
    times["metrics"] = time.perf_counter() - t
    return Driven(traj, tr, metrics, times)
