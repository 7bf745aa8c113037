"""The result of a plan: status, curve, cells, route, metrics, timings; serialises to JSON."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .curves import BezierCurve, Polyline

__all__ = ["Result", "STATUSES"]

#: ``ok``: a verified path; ``infeasible``: no path keeps the margin (message names where);
#: ``no_route``: the route planner found none; ``error``: a stage failed (see message);
#: ``timeout``: the solve's deadline ran out (the message names the stage).
STATUSES = ("ok", "infeasible", "no_route", "error", "timeout")

#: Keys that hold wall-clock times (``metrics.timings``, each attempt's ``seconds``):
TIMING_KEYS = ("timings", "seconds")


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        if not np.isfinite(v):
            return None if np.isnan(v) else ("inf" if v > 0 else "-inf")
        # 12 significant digits: far below any physical meaning, and it hides the last-ulp
        # noise of the QP solver so that result.json is byte-identical between runs.
        return float(f"{v:.12g}")
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


@dataclass(eq=False)
class Result:
    """Outcome of :func:`hybridplan.solve` / :func:`hybridplan.smooth`.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`.
    message : str
        Human-readable explanation (names the blocking place when infeasible).
    method : str
        ``pwb``, ``pwl``, ``pwb-nl`` or ``pwl-nl``.
    curve : BezierCurve or Polyline or None
        The path; None unless ``status == "ok"``.
    cells : list of int
        Indices of the cell sequence in the decomposition.
    cell_polygons : list of numpy.ndarray
        The cells of the sequence, in order.
    route : numpy.ndarray or None
        ``(N, 2)`` coarse route that chose the cells [m].
    metrics : dict
        ``path_length``, ``max_curvature``, ``min_clearance``, ``n_variables``,
        ``n_constraints``, ``timings`` and, with tracking, the tracking metrics.
    trajectory, tracking : objects with ``to_dict()``, or None
    options : dict
        The options that produced the result (:meth:`hybridplan.Options.to_dict`).
    world : str
        The world's name.
    attempts : list of dict
        What the pipeline tried, in order (:class:`hybridplan.pipeline.attempts.Attempt`):
        routes planned and cell sequences smoothed, each with its outcome, reason and time.
    warnings : list of str
        What the pipeline repaired or replaced (e.g. a user's route that crosses an obstacle,
        an OMPL route replaced by the graph route), each naming where.
    """

    status: str
    message: str
    method: str
    curve: BezierCurve | Polyline | None = None
    cells: list[int] = field(default_factory=list)
    cell_polygons: list[np.ndarray] = field(default_factory=list)
    route: np.ndarray | None = None
    metrics: dict = field(default_factory=dict)
    trajectory: Any = None
    tracking: Any = None
    options: dict = field(default_factory=dict)
    world: str = ""
    attempts: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when a verified path was found."""
        return self.status == "ok"

    def to_ompl(self, space_information, spacing: float = 0.05):
        """The curve as an ``ompl.geometric.PathGeometric`` in the caller's SE(2)-like or 2-D
        real-vector space, states about ``spacing`` [m] apart
        (:func:`hybridplan.interop.to_ompl`)."""
        from .interop.ompl_path import to_ompl

        return to_ompl(self, space_information, spacing=spacing)

    def to_dict(self) -> dict:
        """The content of ``result.json`` (schema in the README)."""
        d: dict[str, Any] = {
            "status": self.status,
            "message": self.message,
            "method": self.method,
            "world": self.world,
            "options": self.options,
            "curve": self.curve.to_dict() if self.curve is not None else None,
            "cells": [c.tolist() for c in self.cell_polygons],
            "cell_indices": list(self.cells),
            "route": self.route.tolist() if self.route is not None else [],
            "metrics": self.metrics,
            "attempts": self.attempts,
            "warnings": self.warnings,
        }
        if self.trajectory is not None:
            d["trajectory"] = self.trajectory.to_dict()
        if self.tracking is not None:
            d["tracking"] = self.tracking.to_dict()
        return _jsonable(d)

    def summary(self) -> str:
        """A few lines for the CLI."""
        m = self.metrics
        lines = [f"{self.world}: {self.method}: {self.status}: {self.message}"]
        lines += [f"  warning: {w}" for w in self.warnings]
        if self.ok:
            kmax = m.get("kappa_limit")
            within = kmax and m["max_curvature"] <= kmax * (1 + 1e-6)
            verdict = "within" if within else "EXCEEDED"
            if "min_footprint_clearance_planned" in m:  # the body decides (the disc may not)
                body = m["min_footprint_clearance_planned"]
                need = m.get("safety_margin")
                where = f"min body clearance {body:.3f} m" + (
                    f" (required margin {need:.3f} m)" if need is not None else ""
                )
            else:
                where = (
                    f"min clearance {m['min_clearance']:.3f} m "
                    f"(required {m['required_clearance']:.3f} m)"
                )
            lines.append(
                f"  length {m['path_length']:.3f} m, {m['n_segments']} segments over "
                f"{len(self.cells)} cells, {where}"
            )
            lines.append(
                f"  peak curvature {m['max_curvature']:.3f} 1/m"
                + (f" (limit {kmax:.3f} 1/m: {verdict})" if kmax else "")
                + (
                    f"; QP {m['n_variables']} variables, {m['n_constraints']} constraints"
                    if "n_variables" in m
                    else ""
                )
            )
            if m.get("n_cusps"):
                lines.append(f"  {m['n_cusps']} cusp(s): the robot reverses between them")
            if m.get("curvature_limited") is False:
                w = m.get("curvature_blocked_at")
                lines.append(
                    "  curvature restriction found no admissible path in these cells"
                    + (f" (tightest near ({w[0]:.2f}, {w[1]:.2f}) m)" if w else "")
                )
            if "execution_time" in m:
                lines.append(
                    f"  driven: {m['execution_time']:.2f} s, max deviation "
                    f"{m['max_deviation']:.3f} m, mean {m['mean_deviation']:.3f} m, steering "
                    f"saturated {100 * m['steering_saturation']:.1f}% of the time, final error "
                    f"{m['final_position_error']:.3f} m"
                    + ("" if m.get("reached_goal", True) else " (goal NOT reached: time-out)")
                )
        t = m.get("timings", {})
        if t:
            lines.append("  timings [ms]: " + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in t.items()))
        return "\n".join(lines)
