"""The result of a plan: status, curve, cells, route, metrics, timings; serialises to JSON.

:meth:`Result.to_dict` is the content of ``result.json`` (format :data:`FORMAT_VERSION`,
``docs/results.md``): everything but the dense samples of the trajectory and of the drive,
which it summarises; :mod:`hybridplan.resultfile` writes those samples to a companion file
and reads both back. :meth:`Result.from_dict` rebuilds a result from the dictionary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .curves import BezierCurve, Polyline
from .errors import HybridPlanError

__all__ = [
    "Result",
    "ResultError",
    "STATUSES",
    "FORMAT_VERSION",
    "GEOMETRY",
    "WALL_CLOCK_KEYS",
]

#: ``ok``: a verified path; ``infeasible``: no path keeps the margin (message names where);
#: ``no_route``: the route planner found none; ``error``: a stage failed (see message);
#: ``timeout``: the solve's deadline ran out (the message names the stage).
STATUSES = ("ok", "infeasible", "no_route", "error", "timeout")

#: Keys that hold wall-clock times (``metrics.timings``, each attempt's ``seconds``, the
#: ``seconds`` of the trajectory and drive summaries):
TIMING_KEYS = ("timings", "seconds")
#: Every key of ``result.json`` whose value is a wall-clock time and changes between runs of
#: the same solve: :data:`TIMING_KEYS` and the QP and nonlinear solver times in ``metrics``.
WALL_CLOCK_KEYS = (
    *TIMING_KEYS,
    "qp_build_time",
    "qp_solve_time",
    "curvature_time",
    "nl_time",
    "nl_build_time",
)

#: Version of the layout of ``result.json``: 3 keeps summaries of the trajectory, of the
#: drive and of the geometry (the cells, the route and the safe regions: their coordinates,
#: like the samples, are in the companion file); 2 held the geometry itself; the files
#: written before carried no ``format_version`` and held the samples as lists.
FORMAT_VERSION = 3

#: What :meth:`Result.to_dict` summarises by counts under ``geometry`` (its coordinates go to
#: the companion file): the cell polygons, the route's points and the safe regions.
GEOMETRY = ("cells", "route_points", "regions")

#: The keys of ``result.json`` that :meth:`Result.from_dict` requires.
REQUIRED_KEYS = ("format_version", "status", "message", "method")


class ResultError(HybridPlanError, ValueError):
    """A result file or dictionary cannot be read (the message names the file, key and value).

    Also a ``ValueError``. Raised by :func:`hybridplan.read_result` and
    :meth:`Result.from_dict`.

    Examples
    --------
    >>> from hybridplan import Result
    >>> Result.from_dict({"format_version": 1, "status": "ok"})
    Traceback (most recent call last):
        ...
    hybridplan.result.ResultError: format_version: 1 is not readable; valid: 3 (solve again ...)
    """


def _number(v: float) -> float | str | None:
    if v != v:
        return None
    if v in (math.inf, -math.inf):
        return "inf" if v > 0 else "-inf"
    # 12 significant digits: far below any physical meaning, and it hides the last-ulp
    # noise of the QP solver so that result.json is byte-identical between runs.
    return float(f"{v:.12g}")


def _jsonable(x: Any) -> Any:
    t = type(x)
    if t is float:
        return _number(x)
    if t is dict:
        return {k: _jsonable(v) for k, v in x.items()}
    if t is list or t is tuple:
        return [_jsonable(v) for v in x]
    if t is str or t is int or t is bool or x is None:
        return x
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "f":
            flat = [_number(v) for v in x.ravel().tolist()]
            return np.array(flat, dtype=object).reshape(x.shape).tolist() if x.ndim > 1 else flat
        return _jsonable(x.tolist())
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return _number(float(x))
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def _unjson(x: Any) -> Any:
    """``"inf"`` / ``"-inf"`` (how :func:`_jsonable` writes infinities) back to floats."""
    if isinstance(x, dict):
        return {k: _unjson(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_unjson(v) for v in x]
    if x == "inf" or x == "-inf":
        return float(x)
    return x


def curve_from_dict(d: dict | None) -> BezierCurve | Polyline | None:
    """The curve of ``result.json``'s ``curve`` value (``BezierCurve.to_dict`` /
    ``Polyline.to_dict``); None for None.

    Parameters
    ----------
    d : dict or None
        ``{"type": "pwb", "control_points": (M, 3, 2) [m], "directions": (M,)}`` or
        ``{"type": "pwl", "points": (N, 2) [m], "directions": (N - 1,)}``.

    Returns
    -------
    BezierCurve or Polyline or None

    Raises
    ------
    ResultError
        For an unknown type or arrays of the wrong shape (the message names them).
    """
    if d is None:
        return None
    if not isinstance(d, dict):
        raise ResultError(f"curve: expected an object or null, got {type(d).__name__}")
    kind = d.get("type")
    key = {"pwb": "control_points", "pwl": "points"}.get(kind)
    if key is None:
        raise ResultError(f"curve.type: {kind!r} is not a curve type; valid: 'pwb', 'pwl'")
    if key not in d:
        raise ResultError(f"curve: a {kind!r} curve needs the key {key!r}")
    cls = BezierCurve if kind == "pwb" else Polyline
    try:
        return cls(np.asarray(d[key], dtype=float), d.get("directions"))
    except (ValueError, TypeError) as e:
        raise ResultError(f"curve.{key}: {e}") from e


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
    trajectory : hybridplan.timing.Trajectory or None
        The timed path (None without tracking, or read without its companion file).
    tracking : hybridplan.tracking.pure_pursuit.Tracking or None
        The simulated drive (same).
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
    summaries : dict
        The ``trajectory`` / ``tracking`` / ``geometry`` summaries of a ``result.json`` read
        without the arrays (:meth:`from_dict`; :func:`hybridplan.read_result` without the
        companion file): :meth:`to_dict` writes them where the objects are missing. Empty
        otherwise.

    Examples
    --------
    >>> import hybridplan as hp
    >>> res = hp.solve(hp.load_world("worlds/sparse.yaml"), route="graph", track=False)
    >>> res.ok, res.curve.control_points.shape, [a["stage"] for a in res.attempts]
    (True, (20, 3, 2), ['route', 'smooth'])
    >>> d = res.to_dict()                    # the content of result.json
    >>> d["format_version"], d["status"], d["geometry"]["cells"] == len(res.cell_polygons)
    (3, 'ok', True)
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
    summaries: dict = field(default_factory=dict)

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
        """The content of ``result.json`` (``docs/results.md``), JSON-ready: floats rounded to
        12 significant digits, infinities as ``"inf"`` / ``"-inf"``, NaN as null. The
        trajectory and the drive appear as their summaries (``Trajectory.to_dict``,
        ``Tracking.to_dict``), the cells, the route and the safe regions as their counts
        (``geometry``, :data:`GEOMETRY`); the samples and the coordinates go to the companion
        file (:func:`hybridplan.resultfile.write_result`)."""
        return _jsonable(self.content())

    @property
    def regions(self) -> list:
        """The safe regions of the smoothing, each a ``(K, 2)`` vertex array [m] (the
        ``regions`` of :attr:`metrics`; empty when there are none)."""
        return list(self.metrics.get("regions") or [])

    def geometry_counts(self) -> dict[str, int]:
        """The counts of :data:`GEOMETRY` (those of a file read without its companion when
        the geometry itself is missing)."""
        have = {
            "cells": len(self.cell_polygons),
            "route_points": 0 if self.route is None else len(self.route),
            "regions": len(self.regions),
        }
        if not any(have.values()) and "geometry" in self.summaries:
            return dict(self.summaries["geometry"])
        return have

    def content(self) -> dict:
        """:meth:`to_dict` before the rounding: the arrays as arrays (what
        :func:`hybridplan.resultfile.dumps` writes fastest; the same JSON text)."""
        from . import __version__

        d: dict[str, Any] = {
            "format_version": FORMAT_VERSION,
            "version": __version__,
            "status": self.status,
            "message": self.message,
            "method": self.method,
            "world": self.world,
            "options": self.options,
            "curve": self.curve.to_dict() if self.curve is not None else None,
            "cell_indices": list(self.cells),
            "geometry": self.geometry_counts(),
            "metrics": {k: v for k, v in self.metrics.items() if k != "regions"},
            "attempts": self.attempts,
            "warnings": self.warnings,
        }
        for key in ("trajectory", "tracking"):
            obj = getattr(self, key)
            if obj is not None:
                d[key] = obj.to_dict()
            elif key in self.summaries:
                d[key] = self.summaries[key]
        return d

    @classmethod
    def from_dict(
        cls, d: dict, trajectory: Any = None, tracking: Any = None, geometry: Any = None
    ) -> Result:
        """The result of a ``result.json`` content (:meth:`to_dict`), with its curve as a
        :class:`~hybridplan.curves.BezierCurve` / :class:`~hybridplan.curves.Polyline`.

        ``to_dict()`` of the returned result equals ``d``. Without ``trajectory`` /
        ``tracking`` / ``geometry`` (the objects rebuilt from the companion file, as
        :func:`hybridplan.read_result` does) their summaries are kept in
        :attr:`summaries`.

        Parameters
        ----------
        d : dict
            The parsed ``result.json``, of format :data:`FORMAT_VERSION`.
        trajectory, tracking : optional
            The timed path and the drive to attach.
        geometry : tuple, optional
            ``(cell_polygons, route, regions)``: the cells' ``(K, 2)`` vertex arrays, the
            ``(N, 2)`` route (or None) and the regions' vertex arrays [m], to attach.

        Returns
        -------
        Result

        Raises
        ------
        ResultError
            When a required key is missing, the format version is not
            :data:`FORMAT_VERSION` or a value has the wrong form (the message names it).
        """
        if not isinstance(d, dict):
            raise ResultError(f"a result is a JSON object, got {type(d).__name__}")
        missing = [k for k in REQUIRED_KEYS if k not in d]
        if missing == ["format_version"] or d.get("format_version", FORMAT_VERSION) != (
            FORMAT_VERSION
        ):
            got = d.get("format_version", "none (a file written before format 2)")
            raise ResultError(
                f"format_version: {got!r} is not readable; valid: {FORMAT_VERSION} (solve again "
                "to write the current format)"
            )
        if missing:
            raise ResultError(f"missing key(s) {', '.join(map(repr, missing))}")
        if d["status"] not in STATUSES:
            raise ResultError(f"status: {d['status']!r} is not one of {', '.join(STATUSES)}")
        counts = d.get("geometry", dict.fromkeys(GEOMETRY, 0))
        if not (isinstance(counts, dict) and all(isinstance(counts.get(k), int) for k in GEOMETRY)):
            raise ResultError(f"geometry: {counts!r} is not an object of counts {GEOMETRY}")
        cells, route, regions = geometry if geometry is not None else ([], None, None)
        metrics = _unjson(d.get("metrics", {}))
        if regions:
            metrics["regions"] = regions
        objects = {"trajectory": trajectory, "tracking": tracking}
        summaries = {
            k: _unjson(d[k]) for k in ("trajectory", "tracking") if k in d and not objects[k]
        }
        if geometry is None:
            summaries["geometry"] = {k: int(counts[k]) for k in GEOMETRY}
        return cls(
            status=d["status"],
            message=d["message"],
            method=d["method"],
            curve=curve_from_dict(d.get("curve")),
            cells=[int(c) for c in d.get("cell_indices", [])],
            cell_polygons=list(cells),
            route=route,
            metrics=metrics,
            trajectory=trajectory,
            tracking=tracking,
            options=dict(d.get("options", {})),
            world=d.get("world", ""),
            attempts=list(d.get("attempts", [])),
            warnings=list(d.get("warnings", [])),
            summaries=summaries,
        )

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
